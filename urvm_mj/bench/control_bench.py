"""Controller speed: one StationKeeper update (Python vs compiled) and closed-loop steps/s.

Latency (wall clock per update, median and p99) over the measurements of one recorded closed loop
(thesis URVM, estimated model, ABA SMC, even allocation, 1 kHz), every call an update:
  python      StationKeeper(backend="python") called from Python
  native      StationKeeper(backend="native") called from Python (ctypes call, the ``last`` dict)
  native C    the compiled update alone, timed inside C (what a loop with no Python per step pays)
Closed loop (steps/s, process CPU time, best of interleaved repeats, one run), per integrator, ABA
and Newton-Euler: the plant alone (``Plant.step(n=...)``: its C step loop, constant inputs), the
compiled closed loop (``urvm_mj.loop.closed_loop``, nothing recorded: plant + Measurement + compiled
keeper at 1 kHz, no Python per step) and, for reference, a Python loop (``Measurement.from_plant`` +
native keeper + ``Plant.step`` per step).
Batch (wall clock, best of at least 7 repeats alternating 1 and 2 threads): ``loop.run_many`` of K
station-keeping scenarios (different currents) on 1 and 2 threads, building included.
Experiments (steps/s, process CPU time, best of interleaved repeats with the plant alone): the whole
of ``experiments.station_keeping(cases=("controlled",))`` and ``experiments.comparative`` (its three
runs) as a user calls them -- building the plants and keepers, the loops, the full series
(``loop.series``) and the metrics; no figures, no recording -- beside the plant alone
(``Plant.step(n=...)``, RK4, constant inputs) and their ratio.
"""
import time

import numpy as np

from ..control import Measurement, SMCGains, StationKeeper
from ..control import compiled_keeper as cn
from ..experiments import comparative, station_keeping
from ..experiments.options import profile
from ..hydro import Pulse
from ..loop import Scenario, closed_loop, run_many
from ..model import URVM
from ..plant import Plant
from ..scenarios import THESIS_TORQUES
from . import env_bench
from .arguments import number


def add_arguments(p):
    p.add_argument("--updates", type=number(minimum=10), default=10000,
                   help="controller updates per latency row (default 10000)")
    p.add_argument("--python-updates", type=number(minimum=10), default=None,
                   help="updates for the Python latency row (default: --updates)")
    p.add_argument("--steps", type=number(), default=1000,
                   help="steps per repeat of the Python loop (default 1000)")
    p.add_argument("--loop-steps", type=number(), default=5000,
                   help="steps per repeat of the plant alone and the compiled loop (default 5000)")
    p.add_argument("--batch", type=number(), default=4, help="scenarios in the batch rows (default 4)")
    p.add_argument("--batch-seconds", type=number(float, minimum=0.01), default=5.0,
                   help="simulated seconds per batch scenario (default 5)")
    p.add_argument("--repeats", type=number(), default=5, help="best of N interleaved repeats (default 5)")
    p.add_argument("--experiment-seconds", type=number(float, minimum=0.01), default=5.0,
                   help="simulated seconds per run of the experiment rows (default 5)")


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
    alone, compiled, py = (Plant(integrator=integrator) for _ in range(3))
    keepers = [StationKeeper(_desc(), model=model, gains=gains, backend="native") for _ in range(2)]
    tau0, v0 = tau(0.0), np.zeros(4)

    def plant_alone(n):
        alone.step(tau=tau0, voltage=v0, n=n)

    def compiled_loop(n):
        closed_loop(compiled, n * compiled.timestep, THESIS_TORQUES, keeper=keepers[0], series=None,
                    backend="native")

    def python_loop(n):
        keeper = keepers[1]
        for _ in range(n):
            t = py.time
            tk = tau(t)
            py.step(tau=tk, voltage=keeper(Measurement.from_plant(py, tau=tk)))
    return plant_alone, compiled_loop, python_loop


def _batch(args):
    scs = [Scenario(duration=args.batch_seconds, series=None, backend="native",
                    current=Pulse((0.2 + 0.1 * i, 0.1, 0.0), duration=0.5, ramp=0.05))
           for i in range(args.batch)]
    run_many(scs[:1], threads=1)      # compile the template plant outside the timing
    best = {}
    for r in range(max(7, args.repeats)):          # alternating order: a noisy spell hits both rows
        for th in ((1, 2) if r % 2 == 0 else (2, 1)):
            t0 = time.perf_counter()
            outs = run_many(scs, threads=th)
            best[th] = min(best.get(th, np.inf), time.perf_counter() - t0)
            bad = [o.message for o in outs if not o.ok]
            if bad:
                raise SystemExit(f"bench control: a batch scenario failed: {bad[0]}")
    steps = args.batch * round(args.batch_seconds / 0.001)
    return {"scenarios": args.batch, "seconds_each": args.batch_seconds,
            "threads_1_steps_s": steps / best[1], "threads_2_steps_s": steps / best[2],
            "two_over_one": best[1] / best[2]}


def _experiments(args):
    """End-to-end steps/s of station_keeping (controlled case) and comparative beside the plant alone."""
    seconds = args.experiment_seconds
    n = round(seconds / 0.001)
    alone = Plant(integrator="rk4")
    tau0, v0 = profile(THESIS_TORQUES)(0.0), np.zeros(alone.n_thrusters)
    runs = {"plant": (lambda: alone.step(tau=tau0, voltage=v0, n=n), n),
            "station_keeping": (lambda: station_keeping(duration=seconds, cases=("controlled",),
                                                        progress=False), n),
            "comparative": (lambda: comparative(duration=seconds, progress=False), 3 * n)}
    station_keeping(duration=0.01, cases=("controlled",), progress=False)   # imports and first calls
    best = dict.fromkeys(runs, np.inf)
    for _ in range(args.repeats):
        for key, (fn, steps) in runs.items():
            t0 = time.process_time()
            fn()
            best[key] = min(best[key], (time.process_time() - t0) / steps)
    plant = 1.0 / best["plant"]
    return {name: {"seconds": seconds, "steps": runs[name][1], "plant_alone_steps_s": plant,
                   "experiment_steps_s": 1.0 / best[name], "experiment_over_plant": 1.0 / best[name] / plant}
            for name in ("station_keeping", "comparative")}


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
        alone, compiled, py = _loops(integ, model, gains)
        best = {"plant": np.inf, "loop": np.inf, "python": np.inf}
        for _ in range(args.repeats):
            for key, fn, n in (("plant", alone, args.loop_steps), ("loop", compiled, args.loop_steps),
                               ("python", py, args.steps)):
                t0 = time.process_time()
                fn(n)
                best[key] = min(best[key], (time.process_time() - t0) / n)
        sps = {k: 1.0 / v for k, v in best.items()}
        loops[f"{model} {integ}"] = {"plant_alone_steps_s": sps["plant"], "closed_loop_steps_s": sps["loop"],
                                     "loop_over_plant": sps["loop"] / sps["plant"],
                                     "closed_loop_real_time_factor": sps["loop"] * 0.001,
                                     "python_loop_steps_s": sps["python"],
                                     "python_loop_over_plant": sps["python"] / sps["plant"]}
    ratio = lat["python"]["median_us"] / lat["native C"]["median_us"]
    report = {"latency": lat, "python_over_native_c_median": ratio, "closed_loop": loops,
              "batch": _batch(args), "experiments": _experiments(args),
              "steps_per_repeat": args.steps, "loop_steps_per_repeat": args.loop_steps,
              "repeats": args.repeats,
              "targets": {"native_c_median_us": 3.0, "native_c_p99_us": 10.0, "loop_over_plant_rk4": 0.75,
                          "loop_over_plant_euler": 0.5, "loop_over_plant_newton_euler_rk4": 0.6,
                          "batch_two_over_one": 1.8, "experiment_over_plant": 0.6},
              "clock": "latency: wall clock per update; closed loop and experiments: process CPU time, "
                       "best of interleaved repeats; batch: wall clock, best of repeats"}
    report["env"] = env_bench.env_rows(args)   # the environment rows (urvm_mj/bench/env_bench.py)
    return report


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
                 f"{'x real time':>11s} {'python loop/plant':>18s}")
    for k, r in report["closed_loop"].items():
        lines.append(f"{k:<18s} {r['plant_alone_steps_s']:11.0f} {r['closed_loop_steps_s']:10.0f} "
                     f"{r['loop_over_plant']:10.2f} {r['closed_loop_real_time_factor']:11.1f} "
                     f"{r['python_loop_over_plant']:18.2f}")
    lines.append(f"targets: loop/plant >= {t['loop_over_plant_rk4']:g} (ABA RK4), "
                 f">= {t['loop_over_plant_euler']:g} (ABA Euler), "
                 f">= {t['loop_over_plant_newton_euler_rk4']:g} (N-E RK4)")
    lines.append("(loop = the compiled closed loop, urvm_mj.loop.closed_loop; python loop = "
                 "Measurement.from_plant + native keeper + Plant.step per 1 ms step)")
    b = report["batch"]
    lines.append("")
    lines.append(f"batch run_many ({b['scenarios']} x {b['seconds_each']:g} s): 1 thread "
                 f"{b['threads_1_steps_s']:.0f} steps/s, 2 threads {b['threads_2_steps_s']:.0f} steps/s, "
                 f"2/1 = {b['two_over_one']:.2f} (target >= {t['batch_two_over_one']:g})")
    if "experiments" in report:
        lines.append("")
        lines.append(f"{'experiment (end to end)':<24s} {'plant st/s':>11s} {'exp st/s':>10s} "
                     f"{'exp/plant':>10s}")
        for k, r in report["experiments"].items():
            lines.append(f"{k:<24s} {r['plant_alone_steps_s']:11.0f} {r['experiment_steps_s']:10.0f} "
                         f"{r['experiment_over_plant']:10.2f}")
        lines.append(f"target: exp/plant >= {t['experiment_over_plant']:g} (build, loop, full series, "
                     f"metrics; no figures, no recording; {r['seconds']:g} s per run)")
    if "env" in report:
        lines.append("")
        lines.extend(env_bench.table_rows(report["env"]))
    return "\n".join(lines)
