"""Controller speed: one StationKeeper update (Python vs compiled) and closed-loop steps/s.

Latency (wall clock per update, median and p99) over the measurements of one recorded closed loop
(thesis URVM, estimated model, ABA SMC, even allocation, 1 kHz), every call an update:
  python      StationKeeper(backend="python") called from Python
  native      StationKeeper(backend="native") called from Python (ctypes call, the ``last`` dict)
  native C    the compiled update alone, timed inside C (what a loop with no Python per step pays)
Closed loop (steps/s, process CPU time, best of interleaved repeats, one run): the plant alone
(``Plant.step`` with constant inputs) against the Python loop of ``run_case``
(``Measurement.from_plant`` + native keeper + ``Plant.step``) per integrator, ABA and Newton-Euler.
"""
import time

import numpy as np

from ..control import Measurement, SMCGains, StationKeeper
from ..control import native as cn
from ..experiments.options import profile
from ..model import URVM
from ..plant import Plant
from ..scenarios import THESIS_TORQUES
from . import number


def add_arguments(p):
    p.add_argument("--updates", type=number(minimum=10), default=10000,
                   help="controller updates per latency row (default 10000)")
    p.add_argument("--python-updates", type=number(minimum=10), default=None,
                   help="updates for the Python latency row (default: --updates)")
    p.add_argument("--steps", type=number(), default=1000, help="closed-loop steps per repeat (default 1000)")
    p.add_argument("--repeats", type=number(), default=5, help="best of N interleaved repeats (default 5)")


def _desc():
    return URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)


def _record(count):
    """The measurements of a closed loop of ``count`` steps (native keeper, RK4 plant, 1 ms)."""
    keeper = StationKeeper(_desc(), backend="native")
    plant = Plant(integrator="rk4")
    tau = profile(THESIS_TORQUES)
    out = []
    for _ in range(count):
        t = plant.time
        m = Measurement.from_plant(plant, tau=tau(t))
        out.append(m)
        plant.step(tau=tau(t), voltage=keeper(m))
    return out


def _latency(keeper, ms):
    ns = np.empty(len(ms))
    clock = time.perf_counter_ns
    for i, m in enumerate(ms):
        a = clock()
        keeper(m)
        ns[i] = clock() - a
    return ns


def _stats(ns):
    return {"median_us": float(np.median(ns)) / 1e3, "p99_us": float(np.percentile(ns, 99)) / 1e3,
            "updates": int(ns.size)}


def _loops(integrator, model, gains):
    tau = profile(THESIS_TORQUES)
    alone = Plant(integrator=integrator)
    loop = Plant(integrator=integrator)
    keeper = StationKeeper(_desc(), model=model, gains=gains, backend="native")
    tau0, v0 = tau(0.0), np.zeros(4)

    def plant_alone(n):
        for _ in range(n):
            alone.step(tau=tau0, voltage=v0)

    def closed_loop(n):
        for _ in range(n):
            t = loop.time
            tk = tau(t)
            loop.step(tau=tk, voltage=keeper(Measurement.from_plant(loop, tau=tk)))
    return plant_alone, closed_loop


def run(args):
    ok, why = cn.available()
    if not ok:
        raise SystemExit(f"bench control: the compiled controller is unavailable: {why}")
    ms = _record(args.updates)
    native = StationKeeper(_desc(), backend="native")
    lat = {"native C": _stats(cn.update_latency(native, ms)), "native": _stats(_latency(native, ms))}
    ne = StationKeeper(_desc(), model="newton-euler", gains=SMCGains.comparative(), backend="native")
    lat["native C newton-euler"] = _stats(cn.update_latency(ne, ms))
    n_py = args.python_updates or args.updates
    lat["python"] = _stats(_latency(StationKeeper(_desc(), backend="python"), ms[:n_py]))
    loops = {}
    for integ, model, gains in (("rk4", "aba", SMCGains.thesis()), ("euler", "aba", SMCGains.thesis()),
                                ("rk4", "newton-euler", SMCGains.comparative())):
        alone, closed = _loops(integ, model, gains)
        best = {"plant": np.inf, "loop": np.inf}
        for _ in range(args.repeats):
            for key, fn in (("plant", alone), ("loop", closed)):
                t0 = time.process_time()
                fn(args.steps)
                best[key] = min(best[key], time.process_time() - t0)
        sps = {k: args.steps / v for k, v in best.items()}
        loops[f"{model} {integ}"] = {"plant_alone_steps_s": sps["plant"], "closed_loop_steps_s": sps["loop"],
                                     "loop_over_plant": sps["loop"] / sps["plant"],
                                     "closed_loop_real_time_factor": sps["loop"] * 0.001}
    ratio = lat["python"]["median_us"] / lat["native C"]["median_us"]
    return {"latency": lat, "python_over_native_c_median": ratio, "closed_loop": loops,
            "steps_per_repeat": args.steps, "repeats": args.repeats,
            "targets": {"native_c_median_us": 3.0, "native_c_p99_us": 10.0},
            "clock": "latency: wall clock per update; closed loop: process CPU time, best of interleaved "
                     "repeats"}


def table(report):
    lines = [f"{'controller update':<22s} {'median us':>10s} {'p99 us':>9s} {'updates':>8s}"]
    for k, r in report["latency"].items():
        lines.append(f"{k:<22s} {r['median_us']:10.2f} {r['p99_us']:9.2f} {r['updates']:8d}")
    t = report["targets"]
    lines.append(f"targets (native C): median <= {t['native_c_median_us']:g} us, "
                 f"p99 <= {t['native_c_p99_us']:g} us; "
                 f"python / native C (median) = {report['python_over_native_c_median']:.0f}x")
    lines.append("")
    lines.append(f"{'closed loop':<18s} {'plant st/s':>11s} {'loop st/s':>10s} {'loop/plant':>10s} "
                 f"{'x real time':>11s}")
    for k, r in report["closed_loop"].items():
        lines.append(f"{k:<18s} {r['plant_alone_steps_s']:11.0f} {r['closed_loop_steps_s']:10.0f} "
                     f"{r['loop_over_plant']:10.2f} {r['closed_loop_real_time_factor']:11.1f}")
    lines.append("(closed loop = a Python loop: Measurement.from_plant + native keeper + Plant.step "
                 "per 1 ms step)")
    return "\n".join(lines)
