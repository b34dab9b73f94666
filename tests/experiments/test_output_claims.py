"""Claiming an experiment's folder and checking every option before simulating (durations, the
``rerun`` option): a second run into the same DIR/NAME, an --out that is a file or cannot be
written, a bad option are refused before anything is simulated; nothing a run wrote is lost."""
import json
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from urvm_mj.cli import main
from urvm_mj.experiments import run_experiment
from urvm_mj.experiments.output import ExperimentOutput, OutputBusy, OutputError, OutputExists

# the real CLI on a shortened experiment (the registry looks the function up when it runs); waits for
# a start file so that two of these claim the folder at the same moment
CLI = textwrap.dedent("""
    import functools, os, sys, time
    import urvm_mj.experiments.arm_coupling as ac
    ac.fixed_base = functools.partial(ac.fixed_base, duration=float(sys.argv[3]))
    from urvm_mj.cli import main
    while not os.path.exists(sys.argv[2]):
        time.sleep(0.005)
    sys.exit(main(["experiment", "fixed-base", "--out", sys.argv[1], "--quiet"] + sys.argv[4:]))
""")


def _complete(folder):
    names = {p.name for p in folder.iterdir()}
    assert {"fixed.npz", "metrics.json", "recording.rrd", "fig5_2_ee_path.png"} <= names, names
    with np.load(folder / "fixed.npz") as z:
        assert len(z["t"]) > 10
    json.loads((folder / "metrics.json").read_text())


@pytest.mark.parametrize("extra", [[], ["--overwrite"]])
def test_two_runs_into_one_folder_never_lose_data(tmp_path, extra):
    go = tmp_path / "go"
    runs = [subprocess.Popen([sys.executable, "-c", CLI, str(tmp_path / "out"), str(go), "1.0", *extra],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    time.sleep(1.0)
    go.touch()
    res = [(p.wait(timeout=120), *p.communicate()) for p in runs]
    codes = sorted(r[0] for r in res)
    assert codes == [0, 2], res
    loser = next(r for r in res if r[0] == 2)
    # they start together: the second finds the folder claimed (or, if the first was already done,
    # finds it full: without --overwrite that is refused too)
    busy = "another run is writing" in loser[2]
    assert busy or ("exists and is not empty" in loser[2] and not extra), loser[2]
    _complete(tmp_path / "out" / "fixed-base")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["fixed-base"]   # no lock, no staging left


def test_a_claimed_folder_is_refused_before_simulating(tmp_path, monkeypatch):
    import urvm_mj.experiments.arm_coupling as ac
    ran = []
    monkeypatch.setattr(ac, "fixed_base", lambda **k: ran.append(1))
    with ExperimentOutput(tmp_path, "fixed-base") as first:
        first.save_case("mine", {"t": np.arange(3.0)})
        with pytest.raises(OutputBusy, match=r"another run is writing .*fixed-base \(process \d+"):
            run_experiment("fixed-base", tmp_path, rerun="none", progress=False)
        assert ran == []
        assert (first.path / "mine.npz").exists()            # the second run did not touch our staging
    assert (tmp_path / "fixed-base" / "mine.npz").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fixed-base"]


def test_a_stale_staging_folder_is_still_cleaned_up(tmp_path):
    stale = tmp_path / ".demo.partial"
    stale.mkdir()
    (stale / "half.npz").write_bytes(b"x")
    with ExperimentOutput(tmp_path, "demo") as out:
        out.save_case("a", {"t": np.arange(2.0)})
    assert sorted(p.name for p in (tmp_path / "demo").iterdir()) == ["a.npz"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo"]


def _no_simulation(monkeypatch):
    import urvm_mj.experiments.arm_coupling as ac

    def boom(**k):
        raise AssertionError("simulated although the output cannot be written")
    monkeypatch.setattr(ac, "fixed_base", boom)


def test_out_is_a_file_refused_before_the_run(tmp_path, monkeypatch, capsys):
    _no_simulation(monkeypatch)
    f = tmp_path / "results.txt"
    f.write_text("mine")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        run_experiment("fixed-base", f, rerun="none", progress=False)
    assert main(["experiment", "fixed-base", "--out", str(f), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"--out {f} is a file, not a folder" in err and "Traceback" not in err
    assert f.read_text() == "mine"


@pytest.mark.parametrize("sub", ["results.txt/sub", "/proc/urvm-mj-cannot-write-here"])
def test_unwritable_out_refused_before_the_run(tmp_path, monkeypatch, capsys, sub):
    _no_simulation(monkeypatch)
    (tmp_path / "results.txt").write_text("mine")
    out = tmp_path / sub
    with pytest.raises(OutputError, match=r"(cannot write results under --out|is a file, not a folder)"):
        run_experiment("fixed-base", out, rerun="none", progress=False)
    assert main(["experiment", "fixed-base", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "choose" in err


def test_rerun_option_checked_before_simulating(tmp_path, monkeypatch):
    _no_simulation(monkeypatch)
    with pytest.raises(ValueError, match="rerun must be one of save, spawn, serve, none, got 'bogus'"):
        run_experiment("fixed-base", tmp_path, rerun="bogus", progress=False)
    assert list(tmp_path.iterdir()) == []


def test_existing_output_still_refused_and_kept(tmp_path):
    (tmp_path / "fixed-base").mkdir()
    (tmp_path / "fixed-base" / "keep.txt").write_text("mine")
    with pytest.raises(OutputExists, match="--overwrite"):
        with ExperimentOutput(tmp_path, "fixed-base", overwrite=False):
            pass
    assert (tmp_path / "fixed-base" / "keep.txt").read_text() == "mine"


def test_a_failing_recording_costs_the_rrd_not_the_run(tmp_path, monkeypatch, capsys):
    """Beyond an unreachable viewer (a warning in viz.sinks): any error while recording keeps the
    simulated results, and the CLI says so with its own exit code."""
    from urvm_mj import viz
    from urvm_mj.experiments.runner import RecordingFailed

    def broken(result, path, **kw):
        path.write_bytes(b"half")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(viz, "record", broken)
    with pytest.raises(RecordingFailed, match="No space left on device.*are in") as e:
        run_experiment("fixed-base", tmp_path / "a", progress=False, duration=0.05)
    folder = tmp_path / "a" / "fixed-base"
    assert e.value.folder == folder and "fixed" in e.value.result.cases
    names = {p.name for p in folder.iterdir()}
    assert {"fixed.npz", "metrics.json", "fig5_2_ee_path.png"} <= names and "recording.rrd" not in names
    import urvm_mj.experiments.arm_coupling as ac
    monkeypatch.setattr(ac, "fixed_base", lambda fb=ac.fixed_base, **k: fb(**{**k, "duration": 0.05}))
    assert main(["experiment", "fixed-base", "--out", str(tmp_path / "b"), "--quiet"]) == 3
    assert "the Rerun recording failed" in capsys.readouterr().err
    assert (tmp_path / "b" / "fixed-base" / "fixed.npz").exists()
