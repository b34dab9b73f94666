"""Fuzz: pool-replay trial files damaged the ways files get damaged (cut short, overwritten with
random bytes, a cell replaced by a bad number, a column missing), plain or gzipped, the metadata too.

The contract: ``load_trial`` either refuses the trial with a ValueError / FileNotFoundError whose
message names the damaged file, or the trial replays to finite results (fuzz_helpers.py: nothing on
stderr, no warning). The base trial is the first TRIAL_SECONDS of a shipped one, so an example costs
a few tens of milliseconds.
"""
import gzip
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fuzz_helpers import Quiet
from hypothesis import given
from hypothesis import strategies as st

from urvm_mj.experiments import pool_replay as pr

pytestmark = pytest.mark.fuzz

TRIAL = "_alt_008-1"
TRIAL_SECONDS = 1.0
STREAMS = ("imu", "joint_states", "mocap")
BAD_CELLS = ("abc", "nan", "-inf", "1e400", "1e300", "-1e300", "", " ", "0x1p3", "1,5", "--1", "1e-400",
             "0", "7", "-3.5", "inf", "NaN", "\x00", "é")


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """{file name: text} of the shortened trial (rows with time_secs < TRIAL_SECONDS)."""
    files = {}
    for stream in STREAMS:
        lines = gzip.decompress((pr.DATA / f"traj{TRIAL}_{stream}.csv.gz").read_bytes()).decode().splitlines()
        keep = [ln for ln in lines[1:] if float(ln.split(",")[0]) < TRIAL_SECONDS]
        files[f"traj{TRIAL}_{stream}.csv"] = "\n".join([lines[0]] + keep) + "\n"
    files[f"metadata_{TRIAL}.yml"] = (pr.DATA / f"metadata_{TRIAL}.yml").read_text()
    return files


@st.composite
def damage(draw):
    target = draw(st.sampled_from(STREAMS + ("metadata",)))
    gz = target != "metadata" and draw(st.booleans())
    kind = draw(st.sampled_from(("truncate", "random", "cell", "drop_column") if target != "metadata"
                                else ("truncate", "random", "value")))
    at = draw(st.floats(0.0, 1.0))
    row = draw(st.integers(0, 10_000))
    column = draw(st.integers(0, 20))
    junk = draw(st.binary(min_size=1, max_size=64))
    cell = draw(st.sampled_from(BAD_CELLS) | st.text(max_size=8))
    return target, gz, kind, at, row, column, junk, cell


def _damaged(text, kind, row, column, cell):
    """The text with one cell replaced or one column dropped (for cell / drop_column damage)."""
    lines = text.split("\n")
    if kind == "cell":
        i = 1 + row % max(1, len(lines) - 2)
        cells = lines[i].split(",")
        cells[column % len(cells)] = cell
        lines[i] = ",".join(cells)
    elif kind == "drop_column":
        j = column % len(lines[0].split(","))
        lines = [",".join(c for k, c in enumerate(ln.split(",")) if k != j) if ln else ln for ln in lines]
    return "\n".join(lines)


@given(damage())
def test_damaged_trial_files_are_refused_naming_the_file_or_replay(base, capfd, case):
    target, gz, kind, at, row, column, junk, cell = case
    folder = Path(tempfile.mkdtemp(prefix="fuzz-trial-"))
    name = f"metadata_{TRIAL}.yml" if target == "metadata" else f"traj{TRIAL}_{target}.csv"
    for fname, text in base.items():
        if fname != name:
            (folder / fname).write_text(text)
    text = base[name]
    if kind == "value":
        text = f"start_time: {cell}\n"
    elif kind in ("cell", "drop_column"):
        text = _damaged(text, kind, row, column, cell)
    data = text.encode("utf-8")
    if gz:
        data, name = gzip.compress(data, mtime=0), name + ".gz"
    cut = int(at * len(data))
    if kind == "truncate":
        data = data[:cut]
    elif kind == "random":
        data = data[:cut] + junk + data[cut + len(junk):]
    damaged = folder / name
    damaged.write_bytes(data)
    with Quiet(capfd):
        try:
            trial = pr.load_trial(str(folder / TRIAL))
        except (ValueError, FileNotFoundError) as e:
            assert name in str(e), f"the error does not name {name}: {e}"
            return
        sim, ghost, metrics = pr.replay(trial, duration=0.1)
    for k in ("eta", "nu", "q", "qd", "tau", "rpy_measured"):
        assert np.all(np.isfinite(sim[k])), k
    assert all(np.all(np.isfinite(v)) for v in ghost.values())
    assert np.isfinite(metrics["pitch_rmse_deg"]) and np.isfinite(metrics["roll_rmse_deg"])
