"""station-keeping (thesis 6.4, Fig 6.12-6.24): the pilot drives the arm; the vehicle is welded
(``fixed``, the ideal path), released without control (``released``, no thrusters, 5.3.3), or
released with the sliding-mode station keeper (``controlled``) driving the thrusters.

``simulate(tau=..., current=..., duration=...)`` runs any pilot profile and current: the
controller's model is ``URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False,
thrusters=False)`` (drag and added mass 60% off, no added-mass Coriolis, no thruster dynamics).
"""
import numpy as np

from ..control import SMCGains, StationKeeper, dof_index
from ..hydro import as_current
from ..loop import closed_loop
from ..model import URVM
from ..plant import Plant
from ..records import ExperimentResult, unwrapped
from ..scenarios import THESIS_TORQUES
from .options import steps
from .progress import Progress

NAME = "station-keeping"


def estimated_description(scale=1.6):
    return URVM.thesis().estimated(scale=scale, added_mass_coriolis=False, thrusters=False)


def run_case(plant, duration, tau, *, keeper=None, current_known=True, record_every=10, progress=True,
             label="run", loop=None):
    """Step ``plant`` for ``duration`` s under the pilot's ``tau(t)``; with a ``keeper``, its voltages
    (it sees ``Measurement.from_plant`` only). Returns the stacked series; control runs add s,
    boundary_layer, wrench_cmd, wrench_delivered, thrust_cmd, ua_est; every run adds error_body; and
    the total variation of the commanded wrench accumulated at every step (``tv_step``) and at the
    recorded samples (``tv_sampled``), for the chattering measure.

    loop: ``urvm_mj.loop.closed_loop``'s backend: None (the compiled loop, no Python per step, when it
    can take the run; else the Python loop), "native" or "python"."""
    prog = Progress(label, steps(duration, plant.timestep)) if progress else None
    return closed_loop(plant, duration, tau, keeper=keeper, current_known=current_known,
                       record_every=record_every, series="full", progress=prog, backend=loop)


def _after_reaching(t, s, boundary_layer):
    """(time after which |s| <= Phi for good, max |s|/Phi after it) for one DOF."""
    r = np.abs(s) / boundary_layer
    out = np.nonzero(r > 1.0)[0]
    t_r = float(t[0]) if out.size == 0 else (float(t[out[-1] + 1]) if out[-1] + 1 < len(t) else None)
    tail = r[t >= t_r] if t_r is not None else r[-1:]
    return t_r, float(np.max(tail))


def control_metrics(ctrl, free, ideal, dofs):
    """Headline numbers of a controlled run against the released one and the ideal path."""
    m = {}
    # the excursion of an angle is that of the continuous heading: a released vehicle that turns a
    # full circle has a wrapped error of at most pi, but it turned 2 pi (records.unwrapped)
    err_c = unwrapped("error_body", ctrl["error_body"])
    err_r = None if free is None else unwrapped("error_body", free["error_body"])
    for j, d in enumerate(dofs):
        col = dof_index(d)
        e_c = float(np.max(np.abs(err_c[:, col])))
        m[f"max_abs_error_{d}_controlled"] = e_c
        if free is not None:
            e_r = float(np.max(np.abs(err_r[:, col])))
            m[f"max_abs_error_{d}_released"] = e_r
            m[f"error_ratio_{d}_released_over_controlled"] = e_r / e_c if e_c > 0 else float("inf")
        t_r, tail = _after_reaching(ctrl["t"], ctrl["s"][:, j], ctrl["boundary_layer"][:, j])
        m[f"reaching_time_{d}_s"] = t_r
        m[f"max_abs_s_over_phi_{d}_after_reaching"] = tail
        m[f"max_abs_s_over_phi_{d}"] = float(np.max(np.abs(ctrl["s"][:, j]) / ctrl["boundary_layer"][:, j]))
        tv1, tv2 = ctrl["tv_step"][col], ctrl["tv_sampled"][col]
        m[f"wrench_tv_{d}_every_step"] = float(tv1)
        m[f"wrench_tv_ratio_{d}_every_step_over_sampled"] = float(tv1 / tv2) if tv2 > 0 else 1.0
    if ideal is not None:
        dev_c = np.linalg.norm(ctrl["ee"] - ideal["ee"], axis=1)
        m["ee_deviation_rms_controlled_m"] = float(np.sqrt(np.mean(dev_c ** 2)))
        m["ee_deviation_max_controlled_m"] = float(dev_c.max())
        if free is not None:
            dev_r = np.linalg.norm(free["ee"] - ideal["ee"], axis=1)
            m["ee_deviation_rms_released_m"] = float(np.sqrt(np.mean(dev_r ** 2)))
            m["ee_deviation_rms_ratio_released_over_controlled"] = float(np.sqrt(np.mean(dev_r ** 2)) /
                                                                         np.sqrt(np.mean(dev_c ** 2)))
    residual = ctrl["coupling_wrench"] + ctrl["wrench_delivered"]
    for d in dofs:
        col = dof_index(d)
        m[f"max_abs_coupling_{d}"] = float(np.max(np.abs(ctrl["coupling_wrench"][:, col])))
        # at t = 0 the thrust starts at 0
        m[f"max_abs_coupling_plus_thrust_{d}"] = float(np.max(np.abs(residual[:, col])))
        m[f"rms_coupling_plus_thrust_{d}"] = float(np.sqrt(np.mean(residual[:, col] ** 2)))
    return m


def simulate(tau=THESIS_TORQUES, current=None, duration=10.0, *, mjcf=None, gains=None,
             dofs=("x", "y", "psi"),
             model="aba", period=0.001, allocation="even", voltage_limit=None, thrust_limit=None,
             current_known=True, estimate_scale=1.6, desc=None, cases=("fixed", "released", "controlled"),
             inertia="gains", integrator="rk4", timestep=0.001, record_every=10,
             progress=True, loop=None):
    """The pilot's torque profile ``tau(t)`` (N m per joint), the ``current`` (None, a world 3-vector,
    a ``urvm_mj.hydro`` Current or fn(t) -> (v_f, a_f)) and the ``duration`` (s) define the scenario.

    desc: the controller's description (default: the thesis URVM, estimated with ``estimate_scale``).
    current_known: whether the controller's Measurement carries the current.
    loop: None (the compiled closed loop when it can take the run), "native" or "python" (see
    ``urvm_mj.loop.closed_loop``; a pilot that must run per step needs "python").
    """
    current = as_current(current)
    desc = estimated_description(estimate_scale) if desc is None else desc
    gains = SMCGains.thesis() if gains is None else gains
    out = {}
    kw = dict(integrator=integrator, timestep=timestep, current=current)
    if "fixed" in cases:
        p = Plant(mjcf, fixed_base=True, thrusters=False, **kw)
        out["fixed"] = run_case(p, duration, tau, record_every=record_every, progress=progress, label="fixed",
                                loop=loop)
    if "released" in cases:
        p = Plant(mjcf, thrusters=False, **kw)
        out["released"] = run_case(p, duration, tau, record_every=record_every, progress=progress,
                                   label="released", loop=loop)
    keeper = None
    if "controlled" in cases:
        plant = Plant(mjcf, **kw)
        keeper = StationKeeper(desc, gains=gains, dofs=dofs, model=model, period=period,
                               allocation=allocation,
                               voltage_limit=voltage_limit, thrust_limit=thrust_limit, inertia=inertia)
        out["controlled"] = run_case(plant, duration, tau, keeper=keeper, current_known=current_known,
                                     record_every=record_every, progress=progress, label="controlled",
                                     loop=loop)
    ideal = out.get("fixed")
    if ideal is not None:
        for c in out.values():
            c["ee_ideal"] = ideal["ee"]
    metrics = {"duration_s": duration, "controller_period_s": period, "model": model,
               "allocation": allocation, "inertia": inertia}
    if "controlled" in out:
        metrics.update(control_metrics(out["controlled"], out.get("released"), ideal, dofs))
    elif "released" in out:
        for d in dofs:
            err = unwrapped("error_body", out["released"]["error_body"])[:, dof_index(d)]
            metrics[f"max_abs_error_{d}_released"] = float(np.max(np.abs(err)))
    info = {"dofs": list(dofs), "model": model, "gains": repr(gains)}
    free = plant if keeper is not None else Plant(mjcf, timestep=timestep)   # a free vehicle, for replay
    return ExperimentResult(NAME, out, metrics, model=free.model,
                            ideal_case="fixed" if "fixed" in out else None, info=info)


# -- figures ---------------------------------------------------------------------------------
def _save(fig, folder, name, plt):
    fig.tight_layout()
    fig.savefig(folder / name, dpi=110)
    plt.close(fig)


def figures(result, folder, plt):
    cases = result.cases
    dofs = result.info.get("dofs", ["x", "y", "psi"])
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for n, lab in (("fixed", "URV fixed, control off (ideal)"), ("released", "URV released, control off"),
                   ("controlled", "URV released, control on")):
        if n in cases:
            ax.plot(cases[n]["ee"][:, 0], cases[n]["ee"][:, 1], "--" if n == "controlled" else "-", label=lab)
    ax.set_xlabel("X (m)"); ax.set_ylabel("Y (m)"); ax.axis("equal"); ax.invert_yaxis(); ax.legend(fontsize=8)
    ax.set_title("Fig 6.12 end-effector path on the X-Y plane")
    _save(fig, folder, "fig6_12_ee_path.png", plt)
    if "controlled" not in cases:
        return
    c = cases["controlled"]
    t = c["t"]
    units = {"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad"}
    fig, ax = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    for a, n in zip(ax, ("released", "controlled")):
        if n in cases:
            err = unwrapped("error_body", cases[n]["error_body"])
            for d in dofs:
                a.plot(cases[n]["t"], err[:, dof_index(d)], label=f"{d} ({units[d]})")
            a.set_title(f"Fig 6.13 vehicle error in the body frame, {n}"); a.legend(fontsize=8)
    ax[1].set_xlabel("t (s)")
    _save(fig, folder, "fig6_13_vehicle_error.png", plt)
    fig, ax = plt.subplots(len(dofs), 1, figsize=(7, 2.4 * len(dofs)), sharex=True)
    for j, (a, d) in enumerate(zip(np.atleast_1d(ax), dofs)):
        a.plot(t, c["s"][:, j], label="s")
        a.plot(t, c["boundary_layer"][:, j], "k--", lw=0.8, label="+-Phi")
        a.plot(t, -c["boundary_layer"][:, j], "k--", lw=0.8)
        a.set_ylabel(f"s_{d}"); a.legend(fontsize=8)
    np.atleast_1d(ax)[0].set_title("Fig 6.14 sliding variables and boundary layers")
    np.atleast_1d(ax)[-1].set_xlabel("t (s)")
    _save(fig, folder, "fig6_14_s_phi.png", plt)
    fig, ax = plt.subplots(len(dofs), 1, figsize=(7, 2.4 * len(dofs)), sharex=True)
    for a, d in zip(np.atleast_1d(ax), dofs):
        col = dof_index(d)
        a.plot(t, c["wrench_cmd"][:, col], label="commanded")
        a.plot(t, c["wrench_delivered"][:, col], "--", label="delivered (thrusters)")
        a.set_ylabel(("X (N)", "Y (N)", "Z (N)", "K (N m)", "M (N m)", "N (N m)")[col]); a.legend(fontsize=8)
    np.atleast_1d(ax)[0].set_title("Fig 6.15 thruster forces and moment at the vehicle CoM")
    np.atleast_1d(ax)[-1].set_xlabel("t (s)")
    _save(fig, folder, "fig6_15_wrench.png", plt)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(t, c["q"]); ax[0].set_ylabel("q (rad)"); ax[0].legend(["q1", "q2", "q3"], fontsize=8)
    ax[1].plot(t, c["qd"]); ax[1].set_ylabel("qd (rad/s)"); ax[1].set_xlabel("t (s)")
    ax[0].set_title("Fig 6.16 manipulator joints (controlled)")
    _save(fig, folder, "fig6_16_joints.png", plt)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(t, c["nu"][:, :3]); ax[0].legend(["u", "v", "w"], fontsize=8); ax[0].set_ylabel("m/s")
    ax[1].plot(t, c["nu"][:, 3:]); ax[1].legend(["p", "q", "r"], fontsize=8); ax[1].set_ylabel("rad/s")
    ax[0].set_title("Fig 6.17 vehicle velocities (controlled)"); ax[1].set_xlabel("t (s)")
    _save(fig, folder, "fig6_17_velocities.png", plt)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(t, c["ua"]); ax[0].plot(t, c["ua_est"], "--", lw=0.8)
    ax[0].set_ylabel("u_a (m/s), -- observer")
    ax[1].plot(t, c["omega"]); ax[1].set_ylabel("Omega (rad/s)"); ax[1].set_xlabel("t (s)")
    ax[0].set_title("Fig 6.18 thruster states")
    _save(fig, folder, "fig6_18_thrusters.png", plt)
    for d, figs in (("x", "6_19-6_20"), ("y", "6_21-6_22"), ("psi", "6_23-6_24")):
        if d not in dofs:
            continue
        col = dof_index(d)
        fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        ax[0].plot(t, c["coupling_wrench"][:, col], label="coupling (arm on vehicle)")
        ax[0].plot(t, -c["wrench_delivered"][:, col], "--", label="- thruster compensation")
        ax[0].legend(fontsize=8)
        ax[1].plot(t, c["coupling_wrench"][:, col] + c["wrench_delivered"][:, col])
        ax[1].set_ylabel("difference"); ax[1].set_xlabel("t (s)")
        ax[0].set_title(f"Fig {figs.replace('_', '.')} coupling vs compensation, {d}")
        _save(fig, folder, f"fig{figs}_coupling_{d}.png", plt)
