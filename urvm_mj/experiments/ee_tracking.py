"""ee-tracking (thesis 7.4.2-7.4.3, Appendix F): the end effector follows a path in the
world (a circle, a line or any callable t -> p) while a current pulse hits the vehicle.

Cases:

- ``decentralized``: the thesis' arrangement. The SISO sliding-mode station keeper (6.4, the
  ABA feedforward, gains E.4) holds the vehicle; a joint PD follows the joint path that the same
  task-priority IK (``urvm_mj.control.redundancy``) computes for a vehicle held at its initial pose.
- ``centralized``: ``CentralizedSMC`` (Appendix F) on vehicle and joints together, tracking the
  reference of the task-priority IK that may move the actuated vehicle DOFs too (primary: the end
  effector; then the vehicle's station; then joint centring).

Vehicles: ``thesis`` (four thrusters acting on x, y, psi: z, phi and theta are free) and
``fully-actuated`` (the thesis hull with eight thrusters, four horizontal at 45 degrees and four
vertical, BlueROV2-Heavy-like: every vehicle DOF is controlled; see ``fully_actuated_description``).
Both controllers use the same estimated description (added mass and drag 60% off, no added-mass
Coriolis, no thruster dynamics, as the thesis' comparative study), know the current, and are limited
to ``thrust_limit`` N per thruster and ``torque_limit`` N m per joint.

Metrics per case: end-effector RMS and max error |ee - p_d(t)|, vehicle excursion (max distance from
the initial position, max attitude angle from the initial attitude), thrust and joint-torque peaks,
thrust effort (integral of sum T_i^2, N^2 s) and joint energy (integral of sum |tau_j qd_j|, J).
"""
from dataclasses import replace

import numpy as np

from ..control import AxisGains, Measurement, SMCGains, StationKeeper
from ..control.centralized import CentralizedGains, CentralizedSMC
from ..control.redundancy import Circle, Line, TaskPriorityReference, path_point
from ..hydro import Pulse, as_current
from ..model import URVM, Thruster
from ..plant import Plant
from ..records import ExperimentResult, record, stack
from ..state import euler_to_rotation
from .options import steps
from .progress import Progress, Silent

NAME = "ee-tracking"
CASES = ("decentralized", "centralized")
VEHICLES = ("thesis", "fully-actuated")
Q0 = (0.3, 0.6, -1.2)          # rad: a bent arm, away from the stretched-out singularity


def fully_actuated_description(base=None):
    """``base`` (default the thesis URVM) with eight thrusters of its own Healey parameters: four
    horizontal at +-45 degrees at the hull's corners (x, y, psi) and four vertical (z, phi, theta),
    all in the plane of the CoM; Lambda (eq 4.46) then has rank 6."""
    base = URVM.thesis() if base is None else base
    params = base.thrusters[0].params
    a, b, c = 0.22, 0.15, 0.12
    k = 1.0 / np.sqrt(2.0)
    thr = [Thruster("h_front_port", (a, -b, 0.0), (k, k, 0.0), params),
           Thruster("h_front_stbd", (a, b, 0.0), (k, -k, 0.0), params),
           Thruster("h_rear_port", (-a, -b, 0.0), (k, -k, 0.0), params),
           Thruster("h_rear_stbd", (-a, b, 0.0), (k, k, 0.0), params),
           Thruster("v_front_port", (c, -c, 0.0), (0.0, 0.0, 1.0), params),
           Thruster("v_front_stbd", (c, c, 0.0), (0.0, 0.0, 1.0), params),
           Thruster("v_rear_port", (-c, -c, 0.0), (0.0, 0.0, 1.0), params),
           Thruster("v_rear_stbd", (-c, c, 0.0), (0.0, 0.0, 1.0), params)]
    return replace(base, thrusters=tuple(thr), name="urvm_8thr")


def _vehicle(vehicle):
    """(nominal description, MJCF for the Plant or None, station-keeping DOFs, allocation, gains)."""
    if vehicle == "thesis":
        return URVM.thesis(), None, ("x", "y", "psi"), "even", SMCGains.thesis()
    if vehicle == "fully-actuated":
        desc = fully_actuated_description()
        g = SMCGains.thesis()
        # z: the vehicle's heave inertia with added mass (~150 kg), roll/pitch ~3-6 kg m^2 (crba at Q0)
        g = g.with_axis("z", AxisGains(120.0, 180.0)).with_axis("phi", AxisGains(2.5, 4.0)) \
             .with_axis("theta", AxisGains(4.5, 7.0))
        return desc, desc.to_mjcf(), ("x", "y", "z", "phi", "theta", "psi"), "pinv", g
    raise ValueError(f"vehicle must be one of {VEHICLES}, got {vehicle!r}")


def default_path(kind, ee0, radius=0.05, period=3.0, length=0.1, duration=3.0):
    """A circle of ``radius`` (horizontal, through the initial end-effector position ee0) or a line
    of ``length`` along world x from ee0."""
    ee0 = np.asarray(ee0, dtype=float)
    if kind == "circle":
        return Circle(center=tuple(ee0 - radius * np.array((1.0, 0.0, 0.0))), radius=radius, period=period)
    if kind == "line":
        return Line(start=tuple(ee0), end=tuple(ee0 + np.array((length, 0.0, 0.0))), duration=duration)
    raise ValueError(f"path must be 'circle', 'line' or a callable t -> p, got {kind!r}")


def _angle(R0, R):
    c = (np.trace(R0.T @ R) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def run_case(plant, duration, step, path, *, record_every=10, progress=True, label="run"):
    """Step ``plant`` under ``step(plant) -> (tau, voltage, extra)``; returns the stacked series with
    ee_desired (= ee_ideal, drawn by the viewer) and ee_error."""
    n = steps(duration, plant.timestep)
    prog = Progress(label, n) if progress else Silent()
    rows = []
    for k in range(n + 1):
        tau, volts, extra = step(plant)
        if k % record_every == 0 or k == n:
            plant.forward(tau, volts)
            p_d, _ = path_point(path, plant.time)
            ee = plant.end_effector()
            rows.append(record(plant, {"ee_desired": p_d, "ee_ideal": p_d,
                                       "ee_error": np.array([np.linalg.norm(ee - p_d)]), **extra}))
        if k < n:
            plant.step(tau=tau, voltage=volts)
            prog.update(k + 1)
    return stack(rows)


def decentralized_step(keeper, ik, kp, kd, torque_limit, current_known):
    """The thesis' way: the station keeper on the thrusters, a joint PD on the IK's fixed-vehicle path."""
    def step(plant):
        known = plant.current if current_known else None
        m0 = Measurement.from_plant(plant, current=known)
        ref = ik(plant.time, m0)
        tau = kp * (ref.q - m0.q) + kd * (ref.qd - m0.qd)
        if torque_limit is not None:
            tau = np.clip(tau, -torque_limit, torque_limit)
        volts = keeper(Measurement.from_plant(plant, tau=tau, current=known))
        L = keeper.last
        return tau, volts, {"thrust_cmd": L["thrust_cmd"], "q_ref": ref.q}
    return step


def centralized_step(ctl, current_known):
    def step(plant):
        known = plant.current if current_known else None
        cmd = ctl(Measurement.from_plant(plant, current=known))
        L = ctl.last
        return cmd.tau, cmd.voltage, {"thrust_cmd": cmd.thrust, "q_ref": L["reference"].q, "s": L["s"],
                                      "boundary_layer": L["boundary_layer"]}
    return step


def case_metrics(c, name):
    err = c["ee_error"][:, 0]
    t = c["t"]
    R0 = euler_to_rotation(c["eta"][0, 3:])
    dt = np.diff(t)
    trap = lambda y: float(np.sum(0.5 * (y[1:] + y[:-1]) * dt))   # noqa: E731
    return {f"ee_error_rms_{name}_m": float(np.sqrt(np.mean(err ** 2))),
            f"ee_error_max_{name}_m": float(err.max()),
            f"vehicle_excursion_{name}_m": float(np.max(np.linalg.norm(c["eta"][:, :3] - c["eta"][0, :3],
                                                                       axis=1))),
            f"vehicle_attitude_excursion_{name}_rad": max(_angle(R0, euler_to_rotation(e[3:]))
                                                          for e in c["eta"]),
            f"thrust_peak_{name}_N": float(np.max(np.abs(c["thrust"]))),
            f"joint_torque_peak_{name}_Nm": float(np.max(np.abs(c["tau"]))),
            f"thrust_effort_{name}_N2s": trap(np.sum(c["thrust"] ** 2, axis=1)),
            f"joint_energy_{name}_J": trap(np.sum(np.abs(c["tau"] * c["qd"]), axis=1))}


def simulate(*, path="circle", vehicle="thesis", cases=CASES, duration=3.0, q0=Q0, radius=0.05,
             velocity=(0.5, 0.3, 0.0), pulse_start=1.0, pulse=0.8, ramp=0.1, current=None,
             estimate_scale=1.6, desc=None, thrust_limit=30.0, torque_limit=10.0, kp=20.0, kd=4.0,
             gains=None, ik_gains=None, vehicle_feedback=True, vehicle_task="station", period=0.001,
             current_known=True, integrator="rk4", timestep=0.001, record_every=10, progress=True):
    """path: "circle", "line" or a callable t -> p (or (p, p_dot)); vehicle: "thesis" or
    "fully-actuated"; current: overrides the pulse (``velocity`` m/s from ``pulse_start`` for ``pulse``
    s, C1 ramps of ``ramp`` s). desc: the controllers' description (default: the vehicle's nominal one,
    ``estimated(estimate_scale)``). kp, kd: the decentralized joint PD (N m/rad, N m s/rad).
    gains: CentralizedGains; ik_gains: redundancy.IKGains; vehicle_feedback, vehicle_task: of the
    centralized case's IK (``TaskPriorityReference``: the end-effector task closed through the
    measured vehicle pose; "station" or "attitude" as its second task)."""
    for c in cases:
        if c not in CASES:
            raise ValueError(f"ee-tracking: unknown case {c!r}; cases are {CASES}")
    nominal, mjcf, sk_dofs, allocation, sk_gains = _vehicle(vehicle)
    cur = as_current(Pulse(tuple(velocity), duration=pulse, start=pulse_start, ramp=ramp)
                     if current is None else current)
    est = nominal.estimated(scale=estimate_scale, added_mass_coriolis=False, thrusters=False) \
        if desc is None else desc
    kw = dict(integrator=integrator, timestep=timestep, current=cur)

    def plant():
        p = Plant(mjcf, **kw)
        p.set_state(q=np.asarray(q0, dtype=float))
        return p
    p0 = plant()
    ee0 = p0.end_effector()
    path_fn = default_path(path, ee0, radius=radius, duration=duration) if isinstance(path, str) else path
    if not callable(path_fn):
        raise ValueError(f"path must be 'circle', 'line' or a callable t -> p, got {path!r}")
    out = {}
    if "decentralized" in cases:
        keeper = StationKeeper(est, gains=sk_gains, dofs=sk_dofs, period=period, allocation=allocation,
                               thrust_limit=thrust_limit)
        ik = TaskPriorityReference(est, path_fn, dofs=(), gains=ik_gains, follow_free=False)
        out["decentralized"] = run_case(p0, duration, decentralized_step(keeper, ik, kp, kd, torque_limit,
                                                                          current_known), path_fn,
                                        record_every=record_every, progress=progress, label="decentralized")
    if "centralized" in cases:
        ik = TaskPriorityReference(est, path_fn, dofs=sk_dofs, gains=ik_gains, vehicle_task=vehicle_task,
                                   vehicle_feedback=vehicle_feedback)
        ctl = CentralizedSMC(est, gains=gains if gains is not None else CentralizedGains(), dofs=sk_dofs,
                             reference=ik, period=period, thrust_limit=thrust_limit,
                             torque_limit=torque_limit)
        out["centralized"] = run_case(plant(), duration, centralized_step(ctl, current_known), path_fn,
                                      record_every=record_every, progress=progress, label="centralized")
    t = next(iter(out.values()))["t"]
    out["desired"] = {"t": t, "ee": np.array([path_point(path_fn, ti)[0] for ti in t])}
    metrics = {"duration_s": duration, "vehicle": vehicle,
               "path": path if isinstance(path, str) else "callable",
               "controlled_vehicle_dofs": list(sk_dofs), "thrust_limit_N": thrust_limit,
               "torque_limit_Nm": torque_limit, "current_velocity_m_s": list(velocity),
               "ik_vehicle_feedback": bool(vehicle_feedback)}
    for name in CASES:
        if name in out:
            metrics.update(case_metrics(out[name], name))
    if all(c in out for c in CASES):
        metrics["ee_error_rms_ratio_centralized_over_decentralized"] = (
            metrics["ee_error_rms_centralized_m"] / metrics["ee_error_rms_decentralized_m"])
    info = {"vehicle": vehicle, "dofs": list(sk_dofs), "current": repr(cur)}
    return ExperimentResult(NAME, out, metrics, model=p0.model, ideal_case="desired", info=info)


# -- figures ---------------------------------------------------------------------------------------
def figures(result, folder, plt):
    cases = [c for c in CASES if c in result.cases]
    d = result.case("desired")
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    ax.plot(d["ee"][:, 0], d["ee"][:, 1], "k--", lw=1, label="desired")
    for c in cases:
        ax.plot(result.case(c)["ee"][:, 0], result.case(c)["ee"][:, 1], label=c)
    ax.set_xlabel("X (m)"); ax.set_ylabel("Y (m)"); ax.axis("equal"); ax.invert_yaxis(); ax.legend(fontsize=8)
    ax.set_title("end-effector path on the X-Y plane")
    fig.tight_layout(); fig.savefig(folder / "ee_path.png", dpi=110); plt.close(fig)
    fig, ax = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    for c in cases:
        r = result.case(c)
        ax[0].plot(r["t"], 1000 * r["ee_error"][:, 0], label=c)
        ax[1].plot(r["t"], np.linalg.norm(r["eta"][:, :3] - r["eta"][0, :3], axis=1), label=c)
        ax[2].plot(r["t"], np.max(np.abs(r["thrust"]), axis=1), label=c)
        ax[3].plot(r["t"], np.max(np.abs(r["tau"]), axis=1), label=c)
    labels = ("|ee - p_d| (mm)", "vehicle excursion (m)", "max |thrust| (N)", "max |tau| (N m)")
    for a, lab in zip(ax, labels):
        a.set_ylabel(lab); a.legend(fontsize=8)
    ax[0].set_title(f"ee-tracking, {result.info.get('vehicle', '')} vehicle"); ax[-1].set_xlabel("t (s)")
    fig.tight_layout(); fig.savefig(folder / "ee_error_effort.png", dpi=110); plt.close(fig)
