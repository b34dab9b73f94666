"""Plant speed: steps/s and real-time factor, dry MuJoCo vs the full layer, Euler and RK4."""
import time

import mujoco
import numpy as np

from ..plant import Plant


def add_arguments(p):
    p.add_argument("--steps", type=int, default=2000, help="steps per configuration (default 2000)")
    p.add_argument("--repeats", type=int, default=3, help="best of N repeats (default 3)")


def _time(fn, steps, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(steps)
        best = min(best, time.perf_counter() - t0)
    return best / steps


def run(args):
    rows = []
    for integ in ("euler", "rk4"):
        plant = Plant(integrator=integ)
        tau = np.array([2.5, 0.0, 0.0])
        volt = np.full(plant.n_thrusters, 5.0)

        def full(n):
            plant.step(tau=tau, voltage=volt, n=n)

        dry_model = mujoco.MjModel.from_xml_path(plant.source) if plant.source.endswith(".xml") else None
        dry_model.opt.integrator = plant.model.opt.integrator
        dry_data = mujoco.MjData(dry_model)
        # the dry model's user actuators still call the (global) callbacks, which ignore unknown models

        def dry(n):
            for _ in range(n):
                mujoco.mj_step(dry_model, dry_data)

        t_full = _time(full, args.steps, args.repeats)
        t_dry = _time(dry, args.steps, args.repeats)
        dt = plant.timestep
        rows.append({"integrator": integ, "backend": "python", "us_per_step": 1e6 * t_full,
                     "steps_per_s": 1 / t_full, "realtime_factor": dt / t_full,
                     "dry_us_per_step": 1e6 * t_dry, "ratio_to_dry": t_full / t_dry})
    return {"timestep_s": 0.001, "rows": rows}


def table(report):
    lines = [f"{'integrator':10s} {'backend':8s} {'us/step':>9s} {'steps/s':>9s} {'RTF':>7s} "
             f"{'dry us/step':>11s} {'x dry':>7s}"]
    for r in report["rows"]:
        lines.append(f"{r['integrator']:10s} {r['backend']:8s} {r['us_per_step']:9.1f} {r['steps_per_s']:9.0f} "
                     f"{r['realtime_factor']:7.2f} {r['dry_us_per_step']:11.1f} {r['ratio_to_dry']:7.1f}")
    return "\n".join(lines)
