"""thruster-step (thesis Fig 4.5-4.8): Healey thruster, 10 V step from rest, vehicle held still;
and steady thrust against advance speed (thrust falls as the propeller advances)."""
import numpy as np

from ..plant import Plant
from ..records import ExperimentResult
from .options import steps, thruster_index
from .progress import Progress, Silent

NAME = "thruster-step"


def _one_thruster_run(plant, k, volts, duration, progress_label=None, name="duration"):
    n = steps(duration, plant.timestep, name)
    v = np.zeros(plant.n_thrusters)
    v[k] = volts
    rows = {"t": [], "omega": [], "ua": [], "thrust": [], "voltage": []}
    prog = Progress(progress_label, n) if progress_label else Silent()
    for i in range(n + 1):
        plant.forward(voltage=v)
        s = plant.state
        rows["t"].append(s.t)
        rows["omega"].append(s.omega[k])
        rows["ua"].append(s.ua[k])
        rows["thrust"].append(plant.thrust()[k])
        rows["voltage"].append(volts)
        if i < n:
            plant.step(voltage=v)
            prog.update(i + 1)
    return {key: np.array(val) for key, val in rows.items()}


ADVANCE_SPEEDS = tuple(np.linspace(0.0, 2.0, 11))   # m/s, Fig 4.8


def simulate(*, mjcf=None, volts=10.0, duration=1.0, thruster=0, advance_speeds=ADVANCE_SPEEDS,
             settle=2.0, integrator="rk4", timestep=0.001, progress=True):
    """Step response of thruster ``thruster`` and its steady thrust at each advance speed.

    The vehicle is welded (fixed_base) so u0 comes from the water alone: advancing at speed U
    relative to still water is the same as a current of -U along the thruster axis.
    """
    plant = Plant(mjcf, fixed_base=True, integrator=integrator, timestep=timestep)
    k = thruster_index(thruster, plant.thruster_names)
    step = _one_thruster_run(plant, k, volts, duration, f"{NAME} step" if progress else None)
    Lam = plant.thruster_map()
    axis_world = Lam[:3, k]   # the welded vehicle's body frame is the world frame
    sweep = {"advance_speed": np.asarray(advance_speeds, dtype=float), "thrust": [], "omega": [], "ua": []}
    for U in sweep["advance_speed"]:
        plant.reset()
        plant.set_current(-U * axis_world)
        run = _one_thruster_run(plant, k, volts, settle, name="settle")
        for key in ("thrust", "omega", "ua"):
            sweep[key].append(run[key][-1])
    sweep = {key: np.asarray(val) for key, val in sweep.items()}
    sweep["t"] = np.zeros(len(sweep["advance_speed"]))  # not a time series; kept for the common layout
    i_peak = int(np.argmax(step["thrust"]))
    metrics = {
        "thruster": plant.thruster_names[k],
        "voltage_V": volts,
        "steady_omega_rad_s": float(step["omega"][-1]),
        "steady_ua_m_s": float(step["ua"][-1]),
        "steady_thrust_N": float(step["thrust"][-1]),
        "peak_thrust_N": float(step["thrust"][i_peak]),
        "peak_time_s": float(step["t"][i_peak]),
        "overshoot_percent": float(100 * (step["thrust"][i_peak] / step["thrust"][-1] - 1)),
        "thrust_at_advance_speeds_N": sweep["thrust"].tolist(),
        "thrust_decreases_with_advance": bool(np.all(np.diff(sweep["thrust"]) < 0)),
    }
    return ExperimentResult(NAME, {"step": step, "advance": sweep}, metrics, model=plant.model)


def figures(result, folder, plt):
    s = result.case("step")
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ax[0].plot(s["t"], s["omega"]); ax[0].set_ylabel("Omega (rad/s)")
    ax[0].set_title("Fig 4.5 propeller rate")
    ax[1].plot(s["t"], s["thrust"]); ax[1].set_ylabel("thrust (N)"); ax[1].set_title("Fig 4.6 thrust")
    ax[2].plot(s["t"], s["ua"]); ax[2].set_ylabel("u_a (m/s)"); ax[2].set_title("Fig 4.7 axial inflow")
    ax[2].set_xlabel("t (s)")
    fig.tight_layout(); fig.savefig(folder / "fig4_5-4_7_step.png", dpi=110); plt.close(fig)
    a = result.case("advance")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(a["advance_speed"], a["thrust"], "o-", label="thrust (N)")
    ax.plot(a["advance_speed"], a["ua"], "s--", label="u_a (m/s)")
    ax.set_xlabel("advance speed relative to water (m/s)"); ax.legend()
    ax.set_title("Fig 4.8 thrust vs advance")
    fig.tight_layout(); fig.savefig(folder / "fig4_8_advance.png", dpi=110); plt.close(fig)
