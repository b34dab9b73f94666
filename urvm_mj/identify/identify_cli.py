"""``urvm-mj identify``: fit a vehicle's parameters to its logged trials (docs/identify.md). Exit codes: 0
written, 2 bad input or --out unusable (nothing replayed, nothing written)."""
import argparse
import json
import sys
from pathlib import Path

from ..experiments import pool_replay as pr
from ..experiments.output import ExperimentOutput, OutputError
from . import bags, defaults, report
from .fit import identify
from .params import ModelSource, ParameterError
from .residuals import load_resting

EPILOG = """\
trials: --trials DIR is either
  * a folder of the dataset's CSV files (traj<ID>_{imu,joint_states,mocap}.csv[.gz], metadata_<ID>.yml,
    optional manifest.csv with columns trial, planned, quality; optional baseline<N>_{imu,joint_states}
    resting recordings), default the shipped Hinsdale 2023 trials; or
  * a folder of ROS 2 bags (rosbag2 folders as `ros2 bag record` writes them: metadata.yaml + MCAP or
    sqlite3 storage; the trial ID is the folder's name) with a topics.yaml beside them, e.g.
        imu: /bluerov2/imu            # sensor_msgs/Imu (orientation, angular_velocity)
        joint_states: /alpha/joint_states   # sensor_msgs/JointState
        pose: /mocap/bluerov2/pose    # geometry_msgs/PoseStamped (or PoseWithCovarianceStamped, Odometry)
        joints: [axis_e, axis_d, axis_c, axis_b]   # JointState names, in the model's joint order
        joint_offsets: [3.07, 0.0, 0.0, 2.879]     # q = position - offset
        frame: z_up                   # the bags' world/body convention: z_up (ENU/FLU) or z_down
        stamp: header                 # header.stamp, or receive (the bag's time)
        t0: 1700000000.0              # the trials' t = 0 in s (default: each bag's first message)
    (urvm_mj.identify.bags; needs the identify extra: pip install "urvm-mj[identify]").

defaults: parameters vehicle:buoyancy_center:x, vehicle:buoyancy_center:y, vehicle:buoyancy_center:z;
validation = the _alt_ trials, training = the other trials of good quality, split by planned trajectory
(repeats of one trajectory never on both sides); the resting recordings of the folder.
outputs: DIR/identify/{identified.xml, fit.json, residuals.png, uncertainty.png}
"""


def add_parser(sub):
    p = sub.add_parser("identify", help="fit a vehicle's parameters to logged trials into DIR/identify/",
                       formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG,
                       description="System identification with uncertainty: fit the named MJCF parameters to "
                                   "the training trials, check the fit on validation trials it never saw.")
    p.add_argument("--mjcf", default=pr.MJCF_NAME, metavar="PATH_OR_SHIPPED_NAME",
                   help=f"the annotated model (default {pr.MJCF_NAME})")
    p.add_argument("--trials", metavar="DIR", help="trial folder (CSV, or ROS 2 bags + topics.yaml; below); "
                                                   "default: the shipped Hinsdale 2023 trials")
    p.add_argument("--train", nargs="+", action="extend", metavar="ID", help="training trial IDs")
    p.add_argument("--validate", nargs="+", action="extend", metavar="ID", help="validation trial IDs")
    p.add_argument("--params", nargs="+", action="extend", metavar="NAME",
                   help="parameters to fit (e.g. vehicle:buoyancy_center:x, joint:shoulder:damping, "
                        "imu:pitch, time_offset); --params list prints the model's names")
    p.add_argument("--channels", nargs="+", default=None, metavar="C",
                   help="residual channels of roll, pitch, x, y, z (default roll pitch)")
    p.add_argument("--no-resting", action="store_true", help="ignore the resting recordings")
    p.add_argument("--bootstrap", type=int, default=200, metavar="B", help="trial bootstrap resamples (200)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (0)")
    p.add_argument("--max-nfev", type=int, default=5, metavar="N", help="solver evaluations per round (5)")
    p.add_argument("--threads", type=int, metavar="K", help="replay threads (default: the cores)")
    p.add_argument("--out", metavar="DIR", help="output folder (results in DIR/identify/)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing non-empty DIR/identify/")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p


def _fail(msg):
    print(f"urvm-mj identify: {msg}", file=sys.stderr)
    return 2


def main(args):
    try:
        import scipy.optimize  # noqa: F401  (the identify extra, checked before anything runs)
    except ImportError:
        return _fail('needs scipy: pip install "urvm-mj[identify]"')
    try:
        source = ModelSource(args.mjcf)
    except (OSError, ValueError) as e:
        return _fail(f"--mjcf: {e}")
    if args.params == ["list"]:
        print("\n".join(source.names()))
        return 0
    if args.out is None:
        return _fail("--out DIR is required")
    folder = Path(args.trials) if args.trials else defaults.shipped_folder()
    if not folder.is_dir():
        return _fail(f"--trials {folder}: not a folder")
    try:
        if bags.is_bag_folder(folder):
            found = bags.load_folder(folder)
            train_ids, val_ids = defaults.split_ids(list(found), args.train, args.validate)
            train, validate = [found[i] for i in train_ids], [found[i] for i in val_ids]
            resting = []
        else:
            train_ids, val_ids = defaults.split(folder, args.train, args.validate)
            train = [pr.load_trial(folder / i) for i in train_ids]
            validate = [pr.load_trial(folder / i) for i in val_ids]
            resting = [] if args.no_resting else load_resting(folder)
        source.select(defaults.PARAMS if args.params is None else args.params, trials=train_ids)
    except (OSError, ValueError, ParameterError) as e:
        return _fail(str(e))
    except ImportError as e:
        return _fail(f'reading ROS 2 bags needs rosbags and pyyaml: pip install "urvm-mj[identify]" ({e})')
    try:
        out = ExperimentOutput(args.out, "identify", overwrite=args.overwrite)
    except OutputError as e:
        return _fail(str(e))
    say = None if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    kw = dict(params=args.params, resting=resting, threads=args.threads, bootstrap=args.bootstrap,
              seed=args.seed, max_nfev=args.max_nfev, progress=say)
    if args.channels:
        kw["channels"] = args.channels
    try:
        with out:
            fit = identify(source.path, train, validate, **kw)
            (out.path / "identified.xml").write_text(fit.identified_xml, encoding="utf-8")
            out.save_json("fit.json", report.as_json(fit))
            report.figures(fit, out.path)
    except OutputError as e:
        return _fail(str(e))
    except ValueError as e:
        return _fail(str(e))
    print(f"identify: results in {out.final}")
    fitted = {p.name: [float(v), float(s)] for p, v, s in zip(fit.params, fit.values, fit.sigma)
              if p.name in fit.fitted}
    print(json.dumps({"fitted": fitted, "held_at_prior": fit.flagged, **fit.summary(),
                      "wall_s": round(fit.wall_s, 1)}, indent=2))
    return 0
