"""``urvm-mj study list | run | replay``: the subcommand's parser and its actions (exit codes 0 done,
1 a file could not be written during the run, 2 bad option / unknown study / folder in the way or
unwritable / damaged file / Ray unreachable, 3 replayed metrics differ, 130 interrupted)."""
import argparse
import json
import sys

from . import run
from .study import StudyError


def add_parser(sub):
    p = sub.add_parser("study", help="scenario studies: list, run NAME --out DIR, replay DIR/NAME ID",
                       description="Scenario studies (docs/studies.md): many closed-loop runs over a space "
                                   "of scenarios, on this machine or a Ray cluster, into "
                                   "DIR/NAME/results.parquet")
    ssub = p.add_subparsers(dest="study_cmd", metavar="ACTION", required=True)
    ssub.add_parser("list", help="the studies and their default sizes")
    r = ssub.add_parser("run", help="run a study into DIR/NAME/",
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        epilog="results: DIR/NAME/{study.json, results.parquet/part-*.parquet, metrics.json, "
                               "*.png}")
    r.add_argument("name", metavar="NAME")
    r.add_argument("--out", required=True, metavar="DIR")
    r.add_argument("--samples", type=int, metavar="N", help="sample count (default: the study's)")
    r.add_argument("--seed", type=int, default=0, metavar="S", help="study seed (default 0)")
    r.add_argument("--workers", type=int, metavar="K",
                   help="threads (local) or CPUs of --ray auto (default: the cores)")
    r.add_argument("--ray", nargs="?", const="auto", metavar="ADDRESS",
                   help="run on Ray: alone, a local Ray started for this run; ADDRESS (host:port) joins a "
                        "cluster")
    r.add_argument("--resume", action="store_true", help="finish an interrupted run in DIR/NAME")
    r.add_argument("--overwrite", action="store_true", help="replace an existing DIR/NAME")
    r.add_argument("--duration", type=float, metavar="SEC", help="override every run's duration (s)")
    r.add_argument("--chunk", type=int, metavar="C", help="samples per part / Ray task")
    r.add_argument("--quiet", action="store_true", help="no progress")
    rp = ssub.add_parser("replay", help="run one sample again with its full outputs into DIR2/NAME-ID/")
    rp.add_argument("folder", metavar="DIR/NAME")
    rp.add_argument("id", metavar="ID", help="sample id, e.g. s000042")
    rp.add_argument("--out", required=True, metavar="DIR2")
    rp.add_argument("--rerun", choices=["save", "none"], default="save",
                    help="also write recording.rrd (default) or not")
    rp.add_argument("--overwrite", action="store_true", help="replace an existing DIR2/NAME-ID")
    return p


def main(args, record=None):
    """Run the parsed ``args``; record(result, path) writes a Rerun recording (the CLI passes viz's)."""
    try:
        if args.study_cmd == "list":
            for s in run.registry().values():
                size = s.space.size
                print(f"  {s.name:12s} {size if size is not None else s.samples:5d} samples  {s.title}")
            return 0
        if args.study_cmd == "run":
            folder, summ = run.run_study(args.name, args.out, samples=args.samples, seed=args.seed,
                                         workers=args.workers, ray=args.ray, resume=args.resume,
                                         overwrite=args.overwrite, duration=args.duration, chunk=args.chunk,
                                         progress=not args.quiet)
            print(f"{args.name}: results in {folder} (summary: metrics.json)")
            head = {k: summ[k] for k in ("rows", "status", "wall_s_total")}
            head.update({k: v for k, v in summ.get("summary", {}).items() if not isinstance(v, dict)})
            print(json.dumps(head, indent=2, allow_nan=True))
            return 0
        dest, result, identical = run.replay(args.folder, args.id, args.out, overwrite=args.overwrite,
                                             record=record if args.rerun == "save" else None)
        print(f"{args.id}: replayed into {dest}; metrics {'identical to' if identical else 'DIFFER from'} "
              f"the stored row")
        return 0 if identical else 3
    except run.StudyInterrupted as e:
        print(f"urvm-mj study: {e}", file=sys.stderr)
        return 130
    except (StudyError, ValueError) as e:
        print(f"urvm-mj study: {e}", file=sys.stderr)
        return 2
    except OSError as e:      # a file that failed while the run wrote it (disk full, removed folder)
        print(f"urvm-mj study: {e}", file=sys.stderr)
        return 1
