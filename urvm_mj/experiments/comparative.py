"""comparative (thesis 6.5, Fig 6.25-6.26): the station keeper with the articulated-body model
(``aba``) against the Newton-Euler comparator (``newton-euler``, see
``urvm_mj.control.newton_euler``), both with the comparative gains of E.4, the same estimated
description (drag and added mass 60% off, no added-mass Coriolis), the thesis pilot torques and
a current of 1 m/s along world X and Y for the first 0.2 s (assumption A11).

The pulse switches on and off with C1 ramps (``ramp``, default 0.05 s: the fluid acceleration
peaks at 1.5 / ramp = 30 m/s^2 and is finite; an ideal step has no representable fluid
acceleration, and the impulse it would carry is the load the thesis wants the models to
predict). Both controllers know the current (Measurement.current). The thrusters are limited to
``thrust_limit`` N each (default 20 N, about the steady thrust at 30 V), since the pulse asks for
more than any thruster gives.

Metric: the area under the end-effector absolute error |ee - ee_ideal| (ideal: welded vehicle,
still water, the thesis' 5.3.2 path) for each controller, and their ratio.
"""
import copy

import numpy as np

from ..control import SMCGains, StationKeeper, dof_index
from ..hydro import Pulse
from ..plant import Plant
from ..records import ExperimentResult, unwrapped  # unwrapped: angles drawn continuous
from ..scenarios import THESIS_TORQUES
from .station_keeping import estimated_description, run_case

NAME = "comparative"


def _trapz(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def simulate(*, tau=THESIS_TORQUES, duration=10.0, velocity=(1.0, 1.0, 0.0), pulse=0.2, ramp=0.05,
             current=None, mjcf=None, gains=None, dofs=("x", "y", "psi"), period=0.001, allocation="even",
             thrust_limit=20.0, voltage_limit=None, current_known=True, estimate_scale=1.6, desc=None,
             inertia="gains", integrator="rk4", timestep=0.001, record_every=10,
             progress=True, loop=None):
    """current: overrides the pulse (any urvm_mj.hydro Current or fn(t) -> (v_f, a_f)).
    loop: the closed loop's backend (None: compiled when it can; "native"; "python")."""
    cur = Pulse(tuple(velocity), duration=pulse, ramp=ramp) if current is None else current
    desc = estimated_description(estimate_scale) if desc is None else desc
    gains = SMCGains.comparative() if gains is None else gains
    kw = dict(integrator=integrator, timestep=timestep)
    out = {"fixed": run_case(Plant(mjcf, fixed_base=True, thrusters=False, **kw), duration, tau,
                             record_every=record_every, progress=progress, label="fixed (ideal)", loop=loop)}
    # the two controlled runs start from one compiled plant: a copy is an exact, independent Plant
    # (the same bits as compiling the MJCF again) without a second compilation
    template = Plant(mjcf, current=cur, **kw)
    for model in ("aba", "newton-euler"):
        keeper = StationKeeper(desc, gains=gains, dofs=dofs, model=model, period=period,
                               allocation=allocation,
                               thrust_limit=thrust_limit, voltage_limit=voltage_limit, inertia=inertia)
        plant = copy.copy(template) if model == "aba" else template
        out[model] = run_case(plant, duration, tau, keeper=keeper,
                              current_known=current_known, record_every=record_every, progress=progress,
                              label=model, loop=loop)
    ideal = out["fixed"]
    metrics = {"duration_s": duration, "current_velocity_m_s": list(velocity), "pulse_s": pulse,
               "ramp_s": ramp,
               "thrust_limit_N": thrust_limit, "inertia": inertia}
    for name in ("aba", "newton-euler"):
        c = out[name]
        c["ee_ideal"] = ideal["ee"]
        err = np.linalg.norm(c["ee"] - ideal["ee"], axis=1)
        c["ee_error"] = err
        metrics[f"ee_error_area_{name}_m_s"] = _trapz(err, c["t"])
        metrics[f"ee_error_max_{name}_m"] = float(err.max())
        metrics[f"ee_error_final_{name}_m"] = float(err[-1])
        for d in dofs:
            e = c["error_body"][:, dof_index(d)]
            metrics[f"max_abs_error_{d}_{name}"] = float(np.max(np.abs(e)))
            metrics[f"error_area_{d}_{name}"] = _trapz(np.abs(e), c["t"])
    ideal["ee_ideal"] = ideal["ee"]
    a, n = metrics["ee_error_area_aba_m_s"], metrics["ee_error_area_newton-euler_m_s"]
    metrics["ee_error_area_ratio_aba_over_newton_euler"] = a / n
    metrics["ee_error_area_improvement_percent"] = 100.0 * (1.0 - a / n)
    info = {"dofs": list(dofs), "gains": repr(gains), "current": repr(cur)}
    return ExperimentResult(NAME, out, metrics, model=template.model,   # a free vehicle, for replay
                            ideal_case="fixed",
                            info=info)


def figures(result, folder, plt):
    m = result.metrics
    fig, ax = plt.subplots(figsize=(7, 4))
    for name in ("aba", "newton-euler"):
        c = result.case(name)
        ax.plot(c["t"], c["ee_error"], label=f"{name} (area {m[f'ee_error_area_{name}_m_s']:.4g} m s)")
    ax.set_xlabel("t (s)"); ax.set_ylabel("|ee - ee_ideal| (m)"); ax.legend()
    ax.set_title(f"Fig 6.25 end-effector absolute error, current {m['current_velocity_m_s']} m/s "
                 f"for {m['pulse_s']} s")
    fig.tight_layout(); fig.savefig(folder / "fig6_25_ee_error.png", dpi=110); plt.close(fig)
    dofs = result.info.get("dofs", ["x", "y", "psi"])
    fig, ax = plt.subplots(len(dofs), 1, figsize=(7, 2.4 * len(dofs)), sharex=True)
    for a, d in zip(np.atleast_1d(ax), dofs):
        for name in ("aba", "newton-euler"):
            c = result.case(name)
            a.plot(c["t"], unwrapped("error_body", c["error_body"])[:, dof_index(d)], label=name)
        a.set_ylabel(d); a.legend(fontsize=8)
    np.atleast_1d(ax)[0].set_title("Fig 6.26 vehicle position and orientation errors (body frame)")
    np.atleast_1d(ax)[-1].set_xlabel("t (s)")
    fig.tight_layout(); fig.savefig(folder / "fig6_26_vehicle_error.png", dpi=110); plt.close(fig)
