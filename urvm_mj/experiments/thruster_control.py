"""thruster-control (thesis 6.3, Fig 6.7-6.9): model-based velocity control of one Healey thruster,
a 7 N thrust command from rest, vehicle held still: thrust, Omega, u_a and the observer's u_a^e.

The controller's thruster parameters come from the description (``URVM.thesis()``), its inputs
from ``Measurement.from_plant`` (propeller rates only); the plant's u_a is recorded for the plot.
"""
import numpy as np

from ..loop import Drive, closed_loop
from ..model import URVM
from ..plant import Plant
from ..records import ExperimentResult
from .options import steps, thruster_index
from .progress import Progress

NAME = "thruster-control"


def settling_time(t, y, target, rel=0.01):
    """First time after which |y - target| <= rel |target| for good (None if never)."""
    out = np.abs(y - target) > rel * abs(target)
    if not out.any():
        return float(t[0])
    last = int(np.nonzero(out)[0][-1])
    return None if last == len(t) - 1 else float(t[last + 1])


def simulate(*, mjcf=None, desc=None, thrust=7.0, thruster=0, duration=1.0, voltage_limit=None, k_fb=-1.0,
             period=None, discrete_gain=True, integrator="rk4", timestep=0.001, record_every=5,
             progress=True, loop=None):
    """Step the thrust demand of thruster ``thruster`` to ``thrust`` N at t = 0 (others 0 N).

    period: controller period (default: the plant timestep), zero-order hold in between.
    loop: the closed loop's backend (None: compiled when it can; "native"; "python").
    """
    desc = URVM.thesis() if desc is None else desc
    plant = Plant(mjcf, fixed_base=True, integrator=integrator, timestep=timestep)
    period = plant.timestep if period is None else float(period)
    hold = int(round(period / plant.timestep))
    if hold < 1 or abs(hold * plant.timestep - period) > 1e-12:
        raise ValueError(f"period {period} s must be a whole number of plant steps ({plant.timestep} s)")
    k = thruster_index(thruster, desc.thruster_names)
    cmd = np.zeros(len(desc.thrusters))
    cmd[k] = thrust
    drive = Drive(desc, cmd, kind="thrust", hold=hold, voltage_limit=voltage_limit, k_fb=k_fb, period=period,
                  discrete_gain=discrete_gain)
    ctl = drive.driver.thrusters
    n = steps(duration, plant.timestep)
    prog = Progress(NAME, n) if progress else None
    c = closed_loop(plant, duration, None, drive=drive, record_every=record_every, progress=prog,
                    backend=loop)
    t, T = c["t"], c["thrust"][:, k]
    ts = settling_time(t, T, thrust)
    after = t >= (ts if ts is not None else t[-1])
    metrics = {
        "thruster": desc.thruster_names[k],
        "thrust_cmd_N": thrust,
        "controller_period_s": period,
        "feedback_gain_applied": float(ctl.feedback_gain[k]),
        "voltage_limit_V": voltage_limit,
        "settling_time_1pct_s": ts,
        "max_abs_thrust_error_after_settling_N": float(np.max(np.abs(T[after] - thrust))),
        "final_thrust_N": float(T[-1]),
        "final_omega_rad_s": float(c["omega"][-1, k]),
        "max_voltage_V": float(np.max(np.abs(c["voltage"][:, k]))),
        "final_ua_m_s": float(c["ua"][-1, k]),
        "final_ua_est_m_s": float(c["ua_est"][-1, k]),
        "max_abs_ua_observer_error_m_s": float(np.max(np.abs(c["ua"][:, k] - c["ua_est"][:, k]))),
        "max_abs_thrust_other_thrusters_N": float(np.max(np.abs(np.delete(c["thrust"], k, axis=1)))),
    }
    return ExperimentResult(NAME, {"control": c}, metrics, model=plant.model, info={"thruster": k})


def figures(result, folder, plt):
    c = result.case("control")
    k = result.info.get("thruster", 0)
    t = c["t"]
    panels = (("fig6_7_thrust", "Fig 6.7 thrust history", "thrust (N)",
               ("thrust", "delivered"), ("thrust_cmd", "commanded")),
              ("fig6_8_omega", "Fig 6.8 controlled propeller rate", "rad/s",
               ("omega", "Omega"), ("omega_d", "Omega_d")),
              ("fig6_9_ua", "Fig 6.9 axial inflow and its estimate", "m/s",
               ("ua", "u_a (plant)"), ("ua_est", "u_a^e (observer)")))
    for name, title, unit, (key, label), (ref, ref_label) in panels:
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(t, c[key][:, k], label=label)
        ax.plot(t, c[ref][:, k], "--", label=ref_label)
        ax.set_xlabel("t (s)"); ax.set_ylabel(unit); ax.legend(); ax.set_title(title)
        fig.tight_layout(); fig.savefig(folder / f"{name}.png", dpi=110); plt.close(fig)
