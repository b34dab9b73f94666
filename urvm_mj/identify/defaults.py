"""What ``urvm-mj identify`` fits when not told (docs/identify.md, "Defaults"): the parameters worth
fitting for the Hinsdale trials and the split of the trials by planned trajectory."""
import csv
from pathlib import Path

from ..experiments import pool_replay as pr

# What the shipped model gets wrong on the Hinsdale trials is the hydrostatics: a trim error (a bias
# per trial and a resting pitch 0.5 deg off) and the size of the attitude swings the arm causes (the
# restoring stiffness, B times the vertical distance between the centres of mass and buoyancy). The
# buoyancy centre's x, y set the pitch and roll trim and its z the stiffness (the centre of mass only
# enters through its difference with it, so it is not fitted as well). The added-mass and drag sets
# hardly change the replay (docs/platform.md, "Which added-mass and drag set"); the IMU mount, fitted
# with these, is not determined by the data (docs/identify.md, "Results").
PARAMS = ("vehicle:buoyancy_center:x", "vehicle:buoyancy_center:y", "vehicle:buoyancy_center:z")
# Trials the authors or the dataset notes mark as not fit for use (manifest ``quality``).
GOOD_QUALITY = ("ok", "very_good", "medium_good")
MANIFEST = "manifest.csv"


def manifest(folder):
    """{trial id: row} of ``folder/manifest.csv`` (trial, planned, quality, ...); {} when absent."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return {}
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if rows and not {"trial", "planned"} <= set(rows[0]):
        raise ValueError(f"{path}: needs columns trial and planned, has {list(rows[0])}")
    return {r["trial"]: r for r in rows}


def planned_trajectory(trial_id, rows=None):
    """The planned trajectory a trial repeats: the manifest's ``planned`` column, else the ID without its
    repeat suffix (``_alt_008-1`` -> ``_alt_008``; the ``_alt_`` and numbered sets are different plans)."""
    if rows and trial_id in rows:
        return rows[trial_id]["planned"]
    return trial_id.rsplit("-", 1)[0]


def trial_ids(folder):
    return sorted(f.name[len("metadata_"):-len(".yml")] for f in Path(folder).glob("metadata_*.yml"))


def split(folder, train=None, validate=None):
    """(train IDs, validation IDs) of the trials in ``folder``. Defaults: validation = the ``_alt_``
    trials (the published validation set of docs/platform.md), train = the other trials of good
    quality (manifest); a trial given on one side only takes the folder's good trials of *other*
    planned trajectories for the other side. Refused: an ID not in the folder, or two repeats of one
    planned trajectory on both sides."""
    folder = Path(folder)
    return split_ids(trial_ids(folder), train, validate, rows=manifest(folder), where=str(folder))


def split_ids(ids, train=None, validate=None, *, rows=None, where="the trial folder"):
    """``split`` of a list of trial IDs (``rows``: the manifest, if any)."""
    rows = rows or {}
    for side, given in (("--train", train), ("--validate", validate)):
        missing = [i for i in (given or []) if i not in ids]
        if missing:
            raise ValueError(f"{side}: no trial {missing} in {where} (has {', '.join(ids) or 'none'})")
    good = [i for i in ids if rows.get(i, {}).get("quality", "ok") in GOOD_QUALITY]
    if train is None and validate is None:
        validate = [i for i in ids if i.startswith("_alt_")]
        train = [i for i in good if not i.startswith("_alt_")]
        if not train or not validate:       # a folder of one's own: every other planned trajectory
            plans = sorted({planned_trajectory(i, rows) for i in good})
            held = set(plans[1::2])
            validate = [i for i in good if planned_trajectory(i, rows) in held]
            train = [i for i in good if planned_trajectory(i, rows) not in held]
    elif train is None:
        plans = {planned_trajectory(i, rows) for i in validate}
        train = [i for i in good if planned_trajectory(i, rows) not in plans]
    elif validate is None:
        plans = {planned_trajectory(i, rows) for i in train}
        validate = [i for i in good if planned_trajectory(i, rows) not in plans]
    plans = lambda side: {planned_trajectory(i, rows) for i in side}  # noqa: E731
    both = sorted(plans(train) & plans(validate))
    if both:
        raise ValueError(f"planned trajectories {both} have repeats on both sides of the split (train "
                         f"{sorted(train)}, validate {sorted(validate)}): a fit must be judged on "
                         f"trajectories it never saw")
    if not train:
        raise ValueError(f"no training trial in {where}")
    return list(train), list(validate)


def shipped_folder():
    return pr.DATA
