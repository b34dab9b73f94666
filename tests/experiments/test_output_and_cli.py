"""The experiment folder contract: one .npz per case, metrics.json, figures; no overwrite without
asking; an interrupted run leaves nothing half-written under the experiment's name."""
import json
import subprocess
import sys

import numpy as np
import pytest

from urvm_mj.cli import main
from urvm_mj.experiments import run_experiment
from urvm_mj.experiments.output import ExperimentOutput, OutputExists


def test_run_writes_cases_metrics_and_figures(tmp_path):
    folder, result = run_experiment("fixed-base", tmp_path, rerun="none", progress=False, duration=0.05,
                                    record_every=5)
    assert folder == tmp_path / "fixed-base"
    with np.load(folder / "fixed.npz") as z:
        for key in ("t", "eta", "nu", "q", "qd", "ee", "omega", "ua", "thrust", "voltage", "coupling_wrench"):
            assert key in z.files
        np.testing.assert_array_equal(z["q"], result.case("fixed")["q"])
    assert json.loads((folder / "metrics.json").read_text()) == json.loads(json.dumps(result.metrics))
    assert (folder / "fig5_2_ee_path.png").stat().st_size > 1000
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())


def test_existing_results_are_not_overwritten(tmp_path):
    run_experiment("fixed-base", tmp_path, rerun="none", progress=False, duration=0.02)
    before = (tmp_path / "fixed-base" / "fixed.npz").read_bytes()
    with pytest.raises(OutputExists, match="--overwrite"):
        run_experiment("fixed-base", tmp_path, rerun="none", progress=False, duration=0.04)
    assert (tmp_path / "fixed-base" / "fixed.npz").read_bytes() == before
    run_experiment("fixed-base", tmp_path, overwrite=True, rerun="none", progress=False, duration=0.04)
    assert (tmp_path / "fixed-base" / "fixed.npz").read_bytes() != before


def test_interrupted_run_leaves_no_partial_case(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with ExperimentOutput(tmp_path, "demo") as out:
            out.save_case("a", {"t": np.arange(3)})
            raise KeyboardInterrupt
    assert not (tmp_path / "demo").exists()
    assert list(tmp_path.iterdir()) == []


def test_same_inputs_bit_identical_results(tmp_path):
    _, a = run_experiment("mobile-base", tmp_path / "a", rerun="none", progress=False, duration=0.05)
    _, b = run_experiment("mobile-base", tmp_path / "b", rerun="none", progress=False, duration=0.05)
    for case in a.cases:
        for k in a.cases[case]:
            np.testing.assert_array_equal(a.cases[case][k], b.cases[case][k])


def test_cli_unknown_experiment_lists_names(capsys):
    assert main(["experiment", "no-such", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert "no-such" in err and "mobile-base" in err and "fixed-base" in err


def test_cli_help_lists_experiments(tmp_path):
    out = subprocess.run([sys.executable, "-m", "urvm_mj.cli", "experiment", "--help"], cwd=tmp_path,
                         capture_output=True, text=True, check=True).stdout
    for name in ("thruster-step", "fixed-base", "mobile-base"):
        assert name in out


def test_cli_refuses_existing_output(tmp_path, capsys):
    (tmp_path / "fixed-base").mkdir()
    (tmp_path / "fixed-base" / "keep.txt").write_text("mine")
    assert main(["experiment", "fixed-base", "--out", str(tmp_path), "--quiet", "--rerun", "none"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (tmp_path / "fixed-base" / "keep.txt").read_text() == "mine"


def test_cli_version_is_the_installed_distribution(capsys):
    from importlib.metadata import version
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"urvm-mj {version('urvm-mj')}"
