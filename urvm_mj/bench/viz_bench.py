"""Rerun logging overhead: recording mobile-base, and a live PlantLogger, as a ratio of run time."""
import tempfile
import time
from pathlib import Path

from .. import viz
from ..experiments import mobile_base
from ..plant import Plant
from ..scenarios import THESIS_TORQUES
from .arguments import number


def add_arguments(p):
    p.add_argument("--duration", type=number(float, 0, above=True), default=10.0,
                   help="simulated seconds of mobile-base (default 10, the experiment)")
    p.add_argument("--live-steps", type=number(), default=2000,
                   help="plant steps of the live-logger run (default 2000)")
    p.add_argument("--repeats", type=number(), default=2, help="best of N live runs (default 2)")
    p.add_argument("--decimation", type=number(), default=10,
                   help="log every N-th step (default 10, as the experiments)")


def run(args):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        result = mobile_base(duration=args.duration, progress=False, record_every=args.decimation)
        t_run = time.perf_counter() - t0
        t0 = time.perf_counter()
        viz.record(result, tmp / "recording.rrd", sink="save")
        t_rec = time.perf_counter() - t0
        rrd_bytes = (tmp / "recording.rrd").stat().st_size

        def live(series):
            plant = Plant(thrusters=False)
            log = viz.PlantLogger(plant, decimation=args.decimation, path=tmp / "live.rrd",
                                  series=series) if series else None
            t0 = time.perf_counter()
            for _ in range(args.live_steps):
                plant.step(tau=THESIS_TORQUES(plant.time))
                if log:
                    log.log()
            if log:
                log.close()
            return time.perf_counter() - t0, (log.timing if log else None)

        # alternate and keep the best of each: the machine is shared and noisy
        bare, full, state = [], [], []
        for _ in range(args.repeats):
            bare.append(live(None)[0])
            full.append(live("full"))
            state.append(live("state"))
        t_bare = min(bare)
        t_logged, timing = min(full, key=lambda x: x[0])
        t_state, timing_state = min(state, key=lambda x: x[0])
    samples = len(result.case("released")["t"]) + len(result.case("ideal")["t"])
    return {
        "experiment": "mobile-base", "duration_s": args.duration, "decimation": args.decimation,
        "run_s": t_run, "record_s": t_rec, "record_ratio": t_rec / t_run, "samples": samples,
        "rrd_bytes": rrd_bytes,
        "live_steps": args.live_steps, "live_bare_s": t_bare, "live_logged_s": t_logged,
        "live_ratio": (t_logged - t_bare) / t_bare,
        "live_sample_s": timing["sample_s"], "live_send_s": timing["send_s"],
        "live_send_ratio": timing["send_s"] / t_bare,
        "live_state_s": t_state, "live_state_ratio": (t_state - t_bare) / t_bare,
        "live_state_send_s": timing_state["send_s"],
    }


def table(r):
    return "\n".join([
        f"mobile-base {r['duration_s']:g} s, decimation {r['decimation']} ({r['samples']} samples, "
        f"{r['rrd_bytes'] / 1e6:.2f} MB .rrd)",
        f"  run {r['run_s']:.2f} s, recording {r['record_s']:.3f} s -> overhead "
        f"{100 * r['record_ratio']:.1f}% of the run",
        f"  live PlantLogger, {r['live_steps']} steps: bare {r['live_bare_s']:.2f} s, "
        f"logged {r['live_logged_s']:.2f} s "
        f"-> overhead {100 * r['live_ratio']:.1f}%",
        f"    of which sampling the plant (forward + coupling wrench) {r['live_sample_s']:.3f} s, "
        f"sending to Rerun {r['live_send_s']:.3f} s ({100 * r['live_send_ratio']:.1f}% of the bare run)",
        f"  live PlantLogger, series='state' (no forward evaluation): logged {r['live_state_s']:.2f} s "
        f"-> overhead {100 * r['live_state_ratio']:.1f}%",
    ])
