"""The ``urvm-mj`` command: ``urvm-mj experiment NAME --out DIR``, ``urvm-mj study ...`` and
``urvm-mj bench NAME``."""
import argparse
import json
import sys

from . import __version__, viz
from .bench import BENCHES, run_bench
from .experiments import pool_replay, registry
from .experiments.output import OutputError
from .experiments.runner import RecordingFailed, run_experiment
from .identify import identify_cli
from .studies import study_cli


def _experiment_parser(sub):
    lines = "\n".join(f"  {e.name:18s} {e.title}" for e in registry.EXPERIMENTS.values())
    p = sub.add_parser("experiment", help="run a thesis experiment into DIR/NAME/",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Run a thesis experiment; writes DIR/NAME/{CASE.npz, metrics.json, "
                                   "*.png, recording.rrd}.\n\nexperiments:\n" + lines,
                       epilog="exit codes: 0 results written (a Rerun viewer that cannot be reached is only "
                              "a warning); 2 bad option or --out unusable (exists, busy with another run, "
                              "not writable), nothing simulated; 3 results written but recording.rrd failed")
    p.add_argument("name", metavar="NAME", help="experiment name (listed above)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (results go to DIR/NAME/)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing non-empty DIR/NAME/")
    p.add_argument("--rerun", choices=["save", "spawn", "serve", "none"], default="save",
                   help="Rerun sink: save DIR/NAME/recording.rrd (default), also spawn a viewer, "
                        "also serve gRPC + web viewer, or no recording")
    p.add_argument("--realtime", action="store_true", help="pace the live Rerun stream to real time")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--trial", nargs="+", action="extend", metavar="DIR/ID",
                   help="pool-replay only: trial(s) to replay, DIR/ID (DIR holds traj<ID>_*.csv) or "
                        "a shipped ID, or 'all' (every shipped trial); default: the 12 shipped _alt_ trials")
    p.add_argument("--mjcf", metavar="PATH_OR_SHIPPED_NAME",
                   help="pool-replay only: the model to replay (an MJCF file or a shipped name such as "
                        "bluerov2-alpha5.xml, the default)")
    return p


def _bench_parser(sub):
    p = sub.add_parser("bench", help="benchmarks: " + ", ".join(BENCHES))
    bsub = p.add_subparsers(dest="bench", metavar="NAME", required=True)
    for name, m in BENCHES.items():
        bp = bsub.add_parser(name, help=(m.__doc__ or "").strip().splitlines()[0])
        bp.add_argument("--json", action="store_true", help="print the report as JSON only")
        m.add_arguments(bp)
    return p


def main(argv=None):
    ap = argparse.ArgumentParser(prog="urvm-mj", description=__doc__)
    ap.add_argument("--version", action="version", version=f"urvm-mj {__version__}")
    sub = ap.add_subparsers(dest="cmd", metavar="COMMAND", required=True)
    _experiment_parser(sub)
    study_cli.add_parser(sub)
    identify_cli.add_parser(sub)
    _bench_parser(sub)
    args = ap.parse_args(argv)
    if args.cmd == "experiment":
        if args.name not in registry.EXPERIMENTS:
            print(f"urvm-mj experiment: unknown experiment {args.name!r}; experiments: "
                  f"{', '.join(registry.names())}", file=sys.stderr)
            return 2
        extra = {}
        for opt, value in (("--trial", args.trial), ("--mjcf", args.mjcf)):
            if value is None:
                continue
            if args.name != "pool-replay":
                print(f"urvm-mj experiment: {opt} is an option of pool-replay, not of {args.name}",
                      file=sys.stderr)
                return 2
            try:   # every trial read and the model built (or refused) before the output folder is claimed
                if opt == "--trial":
                    pool_replay.load_trials(value)
                else:
                    pool_replay.check_model(value)
            except (OSError, ValueError) as e:
                print(f"urvm-mj experiment: {opt}: {e}", file=sys.stderr)
                return 2
            extra[opt[2:]] = value
        try:
            folder, result = run_experiment(args.name, args.out, overwrite=args.overwrite, rerun=args.rerun,
                                            realtime=args.realtime, progress=not args.quiet, **extra)
        except OutputError as e:     # exists, busy (another run), not a folder, not writable
            print(f"urvm-mj experiment: {e}", file=sys.stderr)
            return 2
        except RecordingFailed as e:
            print(f"urvm-mj experiment: {e}", file=sys.stderr)
            return 3
        print(f"{args.name}: results in {folder}")
        print(json.dumps(result.metrics, indent=2, sort_keys=True))
        return 0
    if args.cmd == "identify":
        return identify_cli.main(args)
    if args.cmd == "study":
        def record(result, path):
            viz.record(result, path, sink="save")
        return study_cli.main(args, record=record)
    if args.cmd == "bench":
        m = BENCHES[args.bench]
        report = run_bench(m, args)
        print(json.dumps(report, indent=2) if args.json else m.table(report))
        return 0
    return 1


if __name__ == "__main__":
    sys.exit(main())
