"""pool-replay speed: the shipped Hinsdale trials replayed by the compiled replay on N threads.

Rows (one run; times are wall clock, the trials' files read before the clock starts):
  all trials    ``pool_replay.replay_many`` of every shipped trial (or ``--trial ...``) on
                ``--threads`` threads: wall time, plant steps/s, simulated seconds per second
                (the model built once, inside the timing), and the process CPU time of all threads
                with the machine's load average: on a shared machine the wall time is the CPU time
                divided by the share of the cores this process got
  one trial     the first ``--python-seconds`` of one trial by the Python loop and by the compiled
                replay on one thread, side by side (process CPU time, best of ``--repeats``): the
                speed ratio, and the largest difference of their results (0: the same bits)
"""
import os
import time

import numpy as np

from ..experiments import pool_replay as pr
from .arguments import number


def add_arguments(p):
    p.add_argument("--trial", nargs="+", metavar="ID", default=None,
                   help="trials for the all-trials row (default: every shipped trial)")
    p.add_argument("--threads", type=number(), default=2, help="threads of the all-trials row (default 2)")
    p.add_argument("--duration", type=number(float, 0, above=True), default=None,
                   help="replay only the first SECONDS of each trial (default: whole trials)")
    p.add_argument("--python-seconds", type=number(float, 0, above=True), default=2.0,
                   help="seconds of one trial in the Python-vs-compiled row (default 2)")
    p.add_argument("--repeats", type=number(), default=3,
                   help="best of N for the Python-vs-compiled row (default 3)")


def _cpu(fn, repeats):
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def run(args):
    trials = pr.load_trials(args.trial if args.trial else ["all"])
    dt = 0.001                                       # the replay's default step
    until = np.inf if args.duration is None else args.duration
    steps = sum(int(np.sum(pr.grid(t) <= until + 1e-9)) - 1 for t in trials) * round(pr.GRID / dt)
    t0, c0 = time.perf_counter(), time.process_time()
    pr.replay_many(trials, threads=args.threads, duration=args.duration, backend="native")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    one = trials[0]
    kw = dict(duration=args.python_seconds, backend="native")
    t_py, ref = _cpu(lambda: pr.replay_python(one, **kw), args.repeats)
    t_c, got = _cpu(lambda: pr.replay(one, **kw), args.repeats)
    diff = max(float(np.max(np.abs(np.asarray(got[0][k], float) - np.asarray(v, float))))
               for k, v in ref[0].items())
    return {"all": {"trials": len(trials), "threads": args.threads, "wall_s": wall, "plant_steps": steps,
                    "steps_per_s": steps / wall, "simulated_s_per_s": steps * dt / wall,
                    "cpu_s": cpu, "cpu_count": os.cpu_count(), "load_average_1min": os.getloadavg()[0]},
            "one": {"trial": one.id, "seconds": args.python_seconds, "python_cpu_s": t_py,
                    "compiled_cpu_s": t_c, "python_over_compiled": t_py / t_c, "max_abs_difference": diff},
            "target": {"all_46_trials_2_threads_wall_s": 20.0},
            "clock": "all trials: wall clock, one run; one trial: process CPU time, best of repeats"}


def table(report):
    a, o = report["all"], report["one"]
    return "\n".join([
        f"{'pool replay':<40s} {'wall s':>8s} {'steps/s':>10s} {'sim s / s':>10s}",
        f"{a['trials']} trials, compiled, {a['threads']} thread(s){'':<10s} {a['wall_s']:8.2f} "
        f"{a['steps_per_s']:10.0f} {a['simulated_s_per_s']:10.1f}",
        f"CPU time of all threads {a['cpu_s']:.2f} s ({a['cpu_count']} CPUs, load average "
        f"{a['load_average_1min']:.1f} at the end)",
        f"target: all 46 trials on 2 threads in <= {report['target']['all_46_trials_2_threads_wall_s']:g} s",
        "",
        f"{o['trial']}, first {o['seconds']:g} s: Python loop {o['python_cpu_s']:.3f} s CPU, compiled "
        f"{o['compiled_cpu_s']:.3f} s CPU: {o['python_over_compiled']:.1f}x; largest difference "
        f"{o['max_abs_difference']:.3g}"])
