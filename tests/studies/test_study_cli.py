"""``urvm-mj study list | run | replay``: outputs, errors and a replay that reproduces its row."""
import json

import numpy as np
import pytest

from urvm_mj.cli import main
from urvm_mj.studies import read_table


def test_list_names_every_study(capsys):
    assert main(["study", "list"]) == 0
    out = capsys.readouterr().out
    for name, size in (("coupling", 1000), ("feedforward", 25), ("robustness", 200)):
        assert name in out and f"{size} samples" in out


@pytest.mark.parametrize("argv, message", [
    (["run", "nope", "--out", "{tmp}"], "unknown study 'nope'; studies: coupling, feedforward, robustness"),
    (["run", "coupling", "--out", "{tmp}", "--samples", "0"], "--samples must be a whole number >= 1"),
    (["run", "feedforward", "--out", "{tmp}", "--samples", "30"], "more than its grid's 25 points"),
    (["run", "coupling", "--out", "{tmp}", "--resume", "--overwrite"], "exclude each other"),
    (["replay", "{tmp}/none", "s000000", "--out", "{tmp}"], "is not a study folder"),
])
def test_bad_commands_exit_2_with_the_reason(tmp_path, capsys, argv, message):
    assert main(["study", *[a.replace("{tmp}", str(tmp_path)) for a in argv]]) == 2
    assert message in capsys.readouterr().err


def test_run_writes_the_folder_and_replay_reproduces_a_row(tmp_path, capsys):
    out = tmp_path / "runs"
    argv = ["study", "run", "coupling", "--out", str(out), "--samples", "3", "--duration", "1", "--quiet"]
    assert main(argv) == 0
    folder = out / "coupling"
    assert {p.name for p in folder.iterdir()} >= {"study.json", "results.parquet", "metrics.json",
                                                  "coupling_ratio_by_axis.png"}
    summ = json.loads((folder / "metrics.json").read_text())
    assert summ["rows"] == 3 and summ["complete"] and sum(summ["status"].values()) == 3
    assert main(argv) == 2 and "already holds a study run" in capsys.readouterr().err
    rows = read_table(folder).to_pylist()
    assert main(["study", "replay", str(folder), "s000000", "--out", str(tmp_path / "replay")]) == 0
    assert "identical to the stored row" in capsys.readouterr().out
    dest = tmp_path / "replay" / "coupling-s000000"
    assert {p.name for p in dest.iterdir()} == {"fixed.npz", "aba.npz", "ne.npz", "metrics.json",
                                                "vehicle_error.png", "recording.rrd"}
    rep = json.loads((dest / "metrics.json").read_text())
    assert rep["identical"] and rep["replayed"]["ee_error_area_ratio"] == rows[0]["ee_error_area_ratio"]
    with np.load(dest / "aba.npz") as z:
        assert z["t"][-1] == pytest.approx(1.0) and z["eta"].shape[1] == 6
    assert main(["study", "replay", str(folder), "s000007", "--out", str(tmp_path / "r2")]) == 2
    assert "has no row 's000007'" in capsys.readouterr().err
