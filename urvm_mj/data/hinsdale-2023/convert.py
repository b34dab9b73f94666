"""How the files in ``trials/`` were made from the published dataset (a maintainer's tool, not run by
the package or the tests): ``python convert.py SRC_TRIALS_DIR`` with SRC the dataset's
``data/hinsdale-data-2023/`` folder of hkolano/UVMS-SysID-with-EAs @ 18d9b2f.

Kept: the 12 ``_alt_`` trials and ``baseline1-3`` (arm stowed, vehicle at rest). Per stream only the
columns the replay uses, under their original names, each value written with 9 significant digits
(the raw files carry 16-17; 9 keeps quaternions to 1e-9 and times to 1e-8 s):

    *_imu.csv           time_secs, x_ori, y_ori, z_ori, w_ori, x_angvel, y_angvel, z_angvel
                        (dropped: x/y/z_linacc, sample-and-hold at ~2 Hz, unused)
    *_joint_states.csv  time_secs, axis_b..e_pos, axis_b..e_vel (dropped: the jaw, axis_a_*)
    *_mocap.csv         time_secs, x/y/z_pose, x/y/z/w_ori (dropped: roll, pitch, yaw and the
                        baselines' *_ff columns, all computed offline from the quaternion)
    metadata_<ID>.yml   copied unchanged (start_time)

Rows are not touched (no resampling, no trimming). The csv files are gzipped (1.8 MB instead of
5.7 MB); the replay reads ``.csv`` and ``.csv.gz`` alike.
"""
import csv
import gzip
import io
import shutil
import sys
from pathlib import Path

COLUMNS = {
    "imu": ["time_secs", "x_ori", "y_ori", "z_ori", "w_ori", "x_angvel", "y_angvel", "z_angvel"],
    "joint_states": ["time_secs"] + [f"axis_{a}_pos" for a in "bcde"] + [f"axis_{a}_vel" for a in "bcde"],
    "mocap": ["time_secs", "x_pose", "y_pose", "z_pose", "x_ori", "y_ori", "z_ori", "w_ori"],
}
ALT = ["_alt_001-0", "_alt_001-1", "_alt_001-2", "_alt_002-0", "_alt_002-1", "_alt_008-1", "_alt_008-2",
       "_alt_009-0", "_alt_009-1", "_alt_011-0", "_alt_011-1", "_alt_011-2"]
BASELINES = ["baseline1", "baseline2", "baseline3"]


def convert(src, dst, stem, stream):
    with open(src / f"{stem}_{stream}.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # gzip with mtime 0: the same source gives byte-identical files
    with open(dst / f"{stem}_{stream}.csv.gz", "wb") as raw, \
            gzip.GzipFile(fileobj=raw, mode="wb", mtime=0, filename="") as gz, \
            io.TextIOWrapper(gz, newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS[stream])
        for r in rows:
            w.writerow([r[c] if r[c] == "" else f"{float(r[c]):.9g}" for c in COLUMNS[stream]])


def main(src):
    src, dst = Path(src), Path(__file__).resolve().parent / "trials"
    dst.mkdir(exist_ok=True)
    for tid in ALT:
        for stream in COLUMNS:
            convert(src, dst, f"traj{tid}", stream)
        shutil.copyfile(src / f"metadata_{tid}.yml", dst / f"metadata_{tid}.yml")
    for b in BASELINES:
        for stream in ("imu", "joint_states"):
            convert(src, dst, b, stream)


if __name__ == "__main__":
    main(sys.argv[1])
