"""A scenario study (``urvm_mj.studies``): a few samples of the registered ``coupling`` study
(ABA vs Newton-Euler feedforward over arm scale, current, pulse, thrust limit, ...; sample 0 is
the thesis' 6.5), run on this machine's threads into a resumable parquet table plus a
metrics.json summary, then read back. ``urvm-mj study list`` names the other studies.

    python examples/study.py [--duration SECONDS] [--samples N] [--study NAME] [--out DIR] [--overwrite]
"""
import argparse
import math

from urvm_mj.studies import read_table, run_study


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds of every run")
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--study", default="coupling", help="a registered study (urvm-mj study list)")
    ap.add_argument("--out", default="runs", help="results go to OUT/STUDY/ (default: runs)")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing OUT/STUDY/")
    args = ap.parse_args(argv)

    folder, summary = run_study(args.study, args.out, samples=args.samples, workers=2, duration=args.duration,
                                overwrite=args.overwrite)
    rows = read_table(folder).to_pylist()       # one row per sample: id, parameters, metrics, status
    print(f"{len(rows)} samples in {folder} (complete: {summary['complete']}):")
    for r in rows:
        ratio = r.get("ee_error_area_ratio")
        ok = ratio is not None and not math.isnan(ratio)
        what = f"EE error area ABA / N-E {ratio:.4f}" if ok else r["message"][:90]
        print(f"  {r['id']}: {r['status']}, {what}")


if __name__ == "__main__":
    main()
