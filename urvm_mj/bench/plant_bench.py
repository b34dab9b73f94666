"""Plant speed: steps/s and real-time factor, dry MuJoCo vs the full layer, Euler and RK4.

Rows per integrator, measured interleaved in one run (best of N repeats):
  python   Plant.step(n=N) with the Python layer (numpy callbacks)
  native   Plant.step(n=N) with the urvm.hydro plugin (the N steps run in C, checked for divergence)
  engine   mj_step on the native plant's model called from a Python loop, like the dry row:
           the plugin's own cost against the same loop on the dry model
  x dry    ratio to mj_step on the dry model (same MJCF, no fluid, no thrusters, Python loop), same run;
           dry, native and engine alternate (best of max(repeats, 15)) so their ratios see the same load
and the multi-threaded mujoco.rollout throughput (steps/s over all threads) of the native model beside
that of the dry model (same MJCF, integrator, timestep, controls and threads), the two alternating
(best of repeats) so that their ratio sees the same load. ``ratios`` gathers the ratios the plugin is
held to (``targets``): engine/dry and native/dry per integrator, full rollout/dry rollout.
"""
import os
import time

import mujoco
import numpy as np
from mujoco import rollout

from ..experiments.station_keeping import simulate
from ..plant import Plant, backends
from .arguments import number

FAST_REPEATS = 15   # best of at least this many for the rows that take milliseconds
TARGETS = {"engine_over_dry_at_most": 1.25, "rollout_over_dry_at_least": 0.9}


def add_arguments(p):
    p.add_argument("--steps", type=number(), default=2000, help="steps per configuration (default 2000)")
    p.add_argument("--repeats", type=number(), default=3, help="best of N repeats (default 3)")
    p.add_argument("--threads", type=number(), default=2, help="rollout threads (default 2)")
    p.add_argument("--batch", type=number(), default=64, help="rollout cases (default 64)")
    p.add_argument("--closed-loop", type=number(float, 0), default=0.0, metavar="SECONDS",
                   help="also time SECONDS of closed-loop station keeping per backend (real-time factor)")


def _interleaved(fns, steps, repeats):
    best = {k: np.inf for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn(steps)
            best[k] = min(best[k], time.perf_counter() - t0)
    return {k: v / steps for k, v in best.items()}


def _raw(m, d, volt):
    def run(n):
        mujoco.mj_resetData(m, d)
        d.ctrl[:] = volt
        for _ in range(n):
            mujoco.mj_step(m, d)
    return run


def run(args):
    rows, rollouts = [], []
    native_ok, why = backends.native_available()
    for integ in ("euler", "rk4"):
        tau = np.array([2.5, 0.0, 0.0])
        plants = {"python": Plant(integrator=integ, backend="python")}
        if native_ok:
            plants["native"] = Plant(integrator=integ, backend="native")
        ref = plants["python"]
        volt = np.zeros(ref.model.nu)
        volt[ref.thruster_actuator_ids] = 5.0

        fns = {}
        for name, plant in plants.items():
            def full(n, plant=plant, tau=tau, v=volt[plant.thruster_actuator_ids]):
                plant.reset()
                plant.step(tau=tau, voltage=v, n=n)
            fns[name] = full
        dry_model = mujoco.MjModel.from_xml_path(ref.source)
        dry_model.opt.integrator = ref.model.opt.integrator
        dry_model.opt.timestep = ref.timestep
        fns["dry"] = _raw(dry_model, mujoco.MjData(dry_model), volt)
        if native_ok:
            m = plants["native"].model
            fns["engine"] = _raw(m, mujoco.MjData(m), volt)
        # the fast rows (dry, native, engine) alternate among themselves, many times, so that their
        # ratios see the same machine load; the slow python row is timed apart
        slow = {k: fns.pop(k) for k in ("python",)}
        t = _interleaved(fns, args.steps, max(args.repeats, FAST_REPEATS))
        t.update(_interleaved(slow, args.steps, args.repeats))
        dt = ref.timestep
        for name in ("python", "native", "engine"):
            if name not in t:
                continue
            rows.append({"integrator": integ, "backend": name, "us_per_step": 1e6 * t[name],
                         "steps_per_s": 1 / t[name], "realtime_factor": dt / t[name],
                         "dry_us_per_step": 1e6 * t["dry"], "ratio_to_dry": t[name] / t["dry"]})
        if native_ok:
            rollouts.append(_rollouts(plants["native"].model, dry_model, volt, args))
    report = {"timestep_s": 0.001, "rows": rows, "rollout": rollouts, "ratios": _ratios(rows, rollouts),
              "targets": TARGETS}
    if not native_ok:
        report["native_unavailable"] = why
    if args.closed_loop > 0:
        report["closed_loop"] = _closed_loop(args.closed_loop, native_ok)
    return report


def _rollout_run(m, volt, args):
    """A function running mujoco.rollout of ``args.batch`` copies of m's initial state for
    max(1, args.steps // 4) steps on ``args.threads`` datas, and that step count."""
    if args.batch < 1 or args.threads < 1:    # mujoco.rollout crashes the process on zero cases
        raise ValueError(f"rollout needs --batch >= 1 and --threads >= 1, got {args.batch} and "
                         f"{args.threads}")
    d0 = mujoco.MjData(m)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    init = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d0, init, spec)
    init = np.tile(init, (args.batch, 1))
    ctrl = np.tile(volt, (args.batch, 1, 1))
    datas = [mujoco.MjData(m) for _ in range(args.threads)]
    nstep = max(1, args.steps // 4)

    def run():
        rollout.rollout(m, datas, init, ctrl, nstep=nstep)
    return run, nstep


def _best_of(fns, repeats):
    """Best wall time of each function over ``repeats`` rounds, the functions alternating."""
    best = {k: np.inf for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def _rollout(m, volt, args):
    run, nstep = _rollout_run(m, volt, args)
    best = _best_of({"m": run}, args.repeats)["m"]
    integ = "rk4" if m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 else "euler"
    return {"integrator": integ, "threads": args.threads, "cases": args.batch, "steps": nstep,
            "steps_per_s": args.batch * nstep / best}


def _rollouts(m, dry, volt, args):
    """The rollout row of m with the dry model's rollout beside it (same controls, alternating)."""
    run, nstep = _rollout_run(m, volt, args)
    run_dry, _ = _rollout_run(dry, volt, args)
    best = _best_of({"full": run, "dry": run_dry}, args.repeats)
    integ = "rk4" if m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 else "euler"
    full, dry_rate = args.batch * nstep / best["full"], args.batch * nstep / best["dry"]
    return {"integrator": integ, "threads": args.threads, "cases": args.batch, "steps": nstep,
            "steps_per_s": full, "dry_steps_per_s": dry_rate, "full_over_dry": full / dry_rate}


def _ratios(rows, rollouts):
    """Per integrator: engine and native step time over the dry step, full over dry rollout steps/s."""
    out = {}
    for r in rows:
        if r["backend"] in ("engine", "native"):
            out.setdefault(r["integrator"], {})[f"{r['backend']}_over_dry"] = r["ratio_to_dry"]
    for r in rollouts:
        out.setdefault(r["integrator"], {})["rollout_over_dry"] = r["full_over_dry"]
    return out


def _closed_loop(seconds, native_ok):
    out = []
    for backend in (("native", "python") if native_ok else ("python",)):
        old = os.environ.get(backends.ENV)
        os.environ[backends.ENV] = backend
        try:
            t0 = time.perf_counter()
            simulate(duration=seconds, cases=("controlled",), record_every=100, progress=False)
            wall = time.perf_counter() - t0
        finally:
            if old is None:
                os.environ.pop(backends.ENV, None)
            else:
                os.environ[backends.ENV] = old
        out.append({"backend": backend, "sim_s": seconds, "wall_s": wall, "realtime_factor": seconds / wall})
    return out


def table(report):
    lines = [f"{'integrator':10s} {'backend':8s} {'us/step':>9s} {'steps/s':>9s} {'RTF':>7s} "
             f"{'dry us/step':>11s} {'x dry':>7s}"]
    for r in report["rows"]:
        lines.append(f"{r['integrator']:10s} {r['backend']:8s} {r['us_per_step']:9.1f} "
                     f"{r['steps_per_s']:9.0f} {r['realtime_factor']:7.2f} {r['dry_us_per_step']:11.1f} "
                     f"{r['ratio_to_dry']:7.2f}")
    for r in report.get("rollout", []):
        lines.append(f"rollout {r['integrator']}: {r['cases']} cases x {r['steps']} steps on "
                     f"{r['threads']} threads: {r['steps_per_s']:.0f} steps/s, "
                     f"dry {r['dry_steps_per_s']:.0f} steps/s, full/dry {r['full_over_dry']:.2f}")
    t = report.get("targets", TARGETS)
    for integ, q in report.get("ratios", {}).items():
        parts = [f"{k.replace('_over_dry', '')}/dry {v:.3f}" for k, v in q.items()]
        lines.append(f"ratios {integ}: " + ", ".join(parts) + f"  (targets: engine/dry <= "
                     f"{t['engine_over_dry_at_most']}, rollout/dry >= {t['rollout_over_dry_at_least']})")
    for r in report.get("closed_loop", []):
        lines.append(f"station keeping ({r['backend']}): {r['sim_s']:g} s simulated in {r['wall_s']:.1f} s "
                     f"wall, real-time factor {r['realtime_factor']:.2f}")
    if "native_unavailable" in report:
        lines.append(f"native backend unavailable: {report['native_unavailable']}")
    return "\n".join(lines)
