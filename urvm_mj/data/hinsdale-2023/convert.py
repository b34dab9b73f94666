"""How the files in ``trials/`` were made from the published dataset (a maintainer's tool, not run by
the package or the tests): ``python convert.py SRC_TRIALS_DIR [PLANNED_DIR]`` with SRC the dataset's
``data/hinsdale-data-2023/`` folder of hkolano/UVMS-SysID-with-EAs @ 18d9b2f (in this project's shared
copy: ``platforms/hinsdale-2023/data/trials``) and PLANNED_DIR the folder holding ``fullrange2/`` and
``otherhome/`` with the planned trajectories (``.../data/planned``; the authors'
``data/combo_traj_yaml_files_{fullrange2,otherhome}/``), read for their duration only.

Kept: every trial of SRC that has its three streams and its metadata (46: 34 numbered, 12 ``_alt_``)
and ``baseline1-3`` (arm stowed, vehicle at rest). Per stream only the columns the replay uses, under
their original names, each value written with 9 significant digits (the raw files carry 16-17; 9
keeps quaternions to 1e-9 and times to 1e-8 s):

    *_imu.csv           time_secs, x_ori, y_ori, z_ori, w_ori, x_angvel, y_angvel, z_angvel
                        (dropped: x/y/z_linacc, sample-and-hold at ~2 Hz, unused)
    *_joint_states.csv  time_secs, axis_b..e_pos, axis_b..e_vel (dropped: the jaw, axis_a_*)
    *_mocap.csv         time_secs, x/y/z_pose, x/y/z/w_ori (dropped: roll, pitch, yaw and the
                        baselines' *_ff columns, all computed offline from the quaternion)
    metadata_<ID>.yml   copied unchanged (start_time)

Rows are not touched (no resampling, no trimming). The csv files are gzipped; the replay reads
``.csv`` and ``.csv.gz`` alike.

``trials/manifest.csv`` lists every trial: its planned trajectory (``traj<NNN>`` of the numbered
trials' ``fullrange2`` set, ``alt<NNN>`` of the ``_alt_`` trials' ``otherhome`` set: ``_alt_009-1``
and ``009-1`` are different motions), the segment ``k`` of ``-k`` (the segments of one planned
trajectory are consecutive moves, each starting where the previous one ended), the planned duration,
and the authors' quality notes (the dataset description, DATASET.md section 7, from their
``simvsrealplotting.jl:26-53`` and ``iteratethroughtestdata.jl:31-54``) with the problems measured
in the data: ``quality`` is ``exclude`` (their EXCLUDE list and the trial said to use thrusters),
``oddity`` (a reason noted), ``very_good`` / ``medium_good`` (their words) or ``ok`` (nothing noted);
``mocap`` is ``faulty`` where the mocap attitude is wrong for seconds, ``dropout`` where it is missing
for seconds, else ``ok`` (the IMU, which the comparison uses, is sound in all of them).
"""
import csv
import gzip
import io
import re
import shutil
import sys
from pathlib import Path

COLUMNS = {
    "imu": ["time_secs", "x_ori", "y_ori", "z_ori", "w_ori", "x_angvel", "y_angvel", "z_angvel"],
    "joint_states": ["time_secs"] + [f"axis_{a}_pos" for a in "bcde"] + [f"axis_{a}_vel" for a in "bcde"],
    "mocap": ["time_secs", "x_pose", "y_pose", "z_pose", "x_ori", "y_ori", "z_ori", "w_ori"],
}
BASELINES = ["baseline1", "baseline2", "baseline3"]
# DATASET.md section 7: the authors' verdicts (trial -> (quality, their words))
AUTHORS = {
    "006-3": ("very_good", "very good"), "_alt_001-2": ("medium_good", "medium good"),
    "012-3": ("exclude", "on the authors' exclude list"),
    "019-1": ("exclude", "on the authors' exclude list"),
    "020-0": ("exclude", "on the authors' exclude list"),
    "_alt_009-0": ("exclude", "on the authors' exclude list"),
    "009-1": ("exclude", "on the authors' exclude list; uses thrusters during the trial"),
    "003-1": ("oddity", "hits the ground before it starts"),
    "004-1": ("oddity", "hits one joint limit, wobbles"),
    "005-1": ("oddity", "does not track the arm very well"),
    "005-2": ("oddity", "hits a joint limit and wobbles"),
    "005-3": ("oddity", "wobbles before and after (hits a joint limit)"),
    "006-1": ("oddity", "bad controller, does not reach the end position"),
    "006-2": ("oddity", "'?????'"),
    "006-4": ("oddity", "bad controller, incorrect end position"),
    "007-0": ("oddity", "bad controller, incorrect end position"),
    "012-0": ("oddity", "'should not be as good as it is' (speeds up in the middle)"),
    "012-2": ("oddity", "hits two joint limits"),
    "015-0": ("oddity", "speeds up in the middle"),
    "015-1": ("oddity", "hits joint limits"),
    "020-1": ("oddity", "hits a joint limit"),
    "_alt_002-0": ("oddity", "bad controller"),
    "_alt_002-1": ("oddity", "listed among the oddities without a reason"),
}
# DATASET.md section 7, problems measured in the data (they do not change `quality`); `mocap`: the
# trials whose mocap attitude is wrong for seconds (faulty) or missing for seconds (dropout)
MOCAP = {"007-1": "faulty", "019-0": "faulty", "019-2": "faulty", "009-1": "dropout"}
MEASURED = {
    "007-1": "mocap attitude wrong 21.1-22.8 s (up to 114 deg from the IMU), 2 quaternion sign flips",
    "019-0": "mocap mis-tracks 7.3-11.4 s (yaw jumps, pitch to -53 deg) plus a 1.8 s gap: use the IMU",
    "019-2": "mocap deviates from the IMU by 3-8 deg during 16.3-24.0 s",
    "009-1": "long mocap dropout (3.4 s)",
    "005-1": "IMU starts 1.5 s after t = 0",
}
# IMU record ends > 5 s after the planned trajectory (DATASET.md section 7)
LONG_TAIL = ("003-1", "004-0", "005-1", "005-2", "005-3", "006-2", "007-1", "012-0", "012-3", "015-1",
             "019-2", "_alt_008-1")
MANIFEST_COLUMNS = ["trial", "planned", "segment", "planned_set", "planned_duration_s", "start_time_s",
                    "quality", "mocap", "notes"]
ID = re.compile(r"^(_alt_)?(\d{3})-(\d+)$")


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


def trial_ids(src):
    ids = []
    for meta in sorted(src.glob("metadata_*.yml")):
        tid = meta.name[len("metadata_"):-len(".yml")]
        if ID.match(tid) and all((src / f"traj{tid}_{s}.csv").is_file() for s in COLUMNS):
            ids.append(tid)
    return ids


def planned_duration(planned, tid):
    alt, nnn, k = ID.match(tid).groups()
    path = planned / ("otherhome" if alt else "fullrange2") / f"traj{nnn}-{k}.yaml"
    for line in path.read_text().splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "duration":
            return float(value)
    raise ValueError(f"{path}: no duration")


def manifest_row(src, planned, tid):
    alt, nnn, k = ID.match(tid).groups()
    quality, words = AUTHORS.get(tid, ("ok", ""))
    notes = [w for w in (words, MEASURED.get(tid, "")) if w]
    if tid in LONG_TAIL:
        notes.append("IMU record ends > 5 s after the planned trajectory")
    start = (src / f"metadata_{tid}.yml").read_text().partition(":")[2].strip()
    return {"trial": tid, "planned": f"{'alt' if alt else 'traj'}{nnn}", "segment": k,
            "planned_set": "otherhome" if alt else "fullrange2",
            "planned_duration_s": f"{planned_duration(planned, tid):.4f}", "start_time_s": start,
            "quality": quality, "mocap": MOCAP.get(tid, "ok"), "notes": "; ".join(notes)}


def main(src, planned=None):
    src = Path(src)
    planned = Path(planned) if planned else src.parent / "planned"
    dst = Path(__file__).resolve().parent / "trials"
    dst.mkdir(exist_ok=True)
    ids = trial_ids(src)
    for tid in ids:
        for stream in COLUMNS:
            convert(src, dst, f"traj{tid}", stream)
        shutil.copyfile(src / f"metadata_{tid}.yml", dst / f"metadata_{tid}.yml")
    for b in BASELINES:
        for stream in ("imu", "joint_states"):
            convert(src, dst, b, stream)
    with open(dst / "manifest.csv", "w", newline="") as f:
        w = csv.DictWriter(f, MANIFEST_COLUMNS, lineterminator="\n")
        w.writeheader()
        for tid in ids:
            w.writerow(manifest_row(src, planned, tid))
    print(f"{len(ids)} trials and {len(BASELINES)} baselines written to {dst}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
