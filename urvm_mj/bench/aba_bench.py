"""ABA cost: us per ``aba`` call for n-link chains, against the dense mass-matrix solve."""
import time

import numpy as np

from ..model import URVM, Data, Model, aba, dense_forward_dynamics
from ..state import State
from .arguments import number

SIZES = (3, 6, 12, 24, 48)


def add_arguments(p):
    p.add_argument("--calls", type=number(), default=300,
                   help="calls per measurement at n = 3 (fewer for longer chains; default 300)")
    p.add_argument("--repeats", type=number(), default=5, help="best of N interleaved repeats (default 5)")
    p.add_argument("--dry", action="store_true", help="rigid chains (no fluid): the recursion alone")


def _cpu_time(fn, calls):
    # process CPU time, not wall time: the machines running this are shared, and other
    # processes' load inflates wall-clock numbers far more than it perturbs our own CPU time.
    t0 = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - t0) / calls


def _state(rng, n, h):
    return State(eta=np.concatenate((rng.normal(size=3), rng.uniform(-1, 1, 3))),
                 nu=rng.normal(scale=0.5, size=6), q=rng.uniform(-np.pi, np.pi, n), qd=rng.normal(size=n),
                 omega=rng.uniform(-100, 100, h), ua=rng.normal(size=h))


def _calls(model, data, s, tau, volt, cur):
    """(one aba call, one dense call) on the same inputs."""
    def by_aba():
        return aba(model, data, s, tau=tau, voltage=volt, current=cur)

    def by_dense():
        return dense_forward_dynamics(model, data, s, tau=tau, voltage=volt, current=cur)
    return by_aba, by_dense


def run(args):
    rng = np.random.default_rng(0)
    cur = (np.array([0.2, 0.1, 0.0]), np.array([0.05, 0.0, 0.0]))
    cases = {}
    for n in SIZES:
        desc = URVM.serial_chain(n)
        model = Model(desc.dry() if args.dry else desc)
        s = _state(rng, n, desc.n_thrusters)
        cases[n] = _calls(model, Data(model), s, rng.normal(size=n), np.full(desc.n_thrusters, 5.0), cur)
    thesis = Model(URVM.thesis().dry() if args.dry else URVM.thesis())
    thesis_call, _ = _calls(thesis, Data(thesis), _state(rng, 3, 4), np.ones(3), np.full(4, 5.0), cur)
    best = {("thesis", 0): np.inf}
    for _ in range(args.repeats):           # interleaved repeats, best of each
        best["thesis", 0] = min(best["thesis", 0], _cpu_time(thesis_call, args.calls))
        for n, (by_aba, by_dense) in cases.items():
            calls = max(1, args.calls // n * 3)
            best["aba", n] = min(best.get(("aba", n), np.inf), _cpu_time(by_aba, calls))
            best["dense", n] = min(best.get(("dense", n), np.inf), _cpu_time(by_dense, calls))
    rows = []
    for n, (by_aba, by_dense) in cases.items():
        a, b = by_aba(), by_dense()
        agree = float(max(np.max(np.abs(a.qdd - b.qdd)), np.max(np.abs(a.nu_dot - b.nu_dot))))
        rows.append({"n": n, "aba_us": 1e6 * best["aba", n], "dense_us": 1e6 * best["dense", n],
                     "dense_over_aba": best["dense", n] / best["aba", n], "max_abs_difference": agree})
    return {"fluid": not args.dry, "clock": "process CPU time, best of interleaved repeats", "rows": rows,
            "thesis_aba_us": 1e6 * best["thesis", 0],
            "aba_ratio_48_over_6": best["aba", 48] / best["aba", 6],
            "dense_ratio_48_over_6": best["dense", 48] / best["dense", 6]}


def table(report):
    lines = [f"{'n links':>7s} {'ABA us':>9s} {'dense us':>9s} {'dense/ABA':>9s} {'|ABA-dense|':>11s}"]
    for r in report["rows"]:
        lines.append(f"{r['n']:7d} {r['aba_us']:9.0f} {r['dense_us']:9.0f} {r['dense_over_aba']:9.2f} "
                     f"{r['max_abs_difference']:11.1e}")
    lines.append(f"t(48)/t(6): ABA {report['aba_ratio_48_over_6']:.2f} (linear: 8), "
                 f"dense {report['dense_ratio_48_over_6']:.2f}")
    lines.append(f"thesis URVM ({'with' if report['fluid'] else 'without'} fluid), one aba call: "
                 f"{report['thesis_aba_us']:.0f} us")
    return "\n".join(lines)
