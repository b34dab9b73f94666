"""A study's folder: what is in it is checked when it is claimed, before a sample runs, and every
refusal names the file (foreign or damaged parts, study.json, read-only folders); a run that fails
before its first part leaves nothing; replays claim their folder as experiments do."""
import contextlib
import json
import shutil
import subprocess

import pytest
from study_helpers import cells
from tiny_study import is_nan, nothing_runs, registered, tiny

from urvm_mj.cli import main
from urvm_mj.studies import StudyError, read_table, replay, run_study
from urvm_mj.studies import engines as engines_module


def _study_folder(tmp_path, name="a", **kw):
    folder, _ = run_study(tiny(**kw), tmp_path / name, chunk=1, progress=False)
    return folder


def _resume(tmp_path, name="a", **kw):
    return run_study(tiny(**kw), tmp_path / name, chunk=1, resume=True, progress=False)


def test_a_study_with_bad_points_completes_with_those_rows_marked_and_resumes(tmp_path):
    study = tiny(points=("ok", "bad_value", "unbuildable"), scales=(1.6,))
    folder, summ = run_study(study, tmp_path, chunk=3, progress=False)
    rows = {r["point"]: r for r in read_table(folder).to_pylist()}
    assert summ["complete"] and summ["status"] == {"error": 2, "ok": 1}
    assert rows["ok"]["status"] == "ok" and not is_nan(rows["ok"]["x_max"])
    bad = rows["bad_value"]
    assert bad["status"] == "error" and is_nan(bad["x_max"])
    assert bad["message"] == "scenario: ValueError: Scenario.voltage_limit (V) must be > 0, got -1.0"
    unbuilt = rows["unbuildable"]
    assert unbuilt["status"] == "error"
    assert unbuilt["message"].startswith("run: ValueError: set_state: eta must have 6 entries")
    # a resume after losing the part runs them again into the same rows
    whole = cells(folder)
    for p in (folder / "results.parquet").glob("part-*"):
        p.unlink()
    (folder / "metrics.json").unlink()
    again, summ = run_study(study, tmp_path, chunk=1, resume=True, progress=False)
    assert summ["complete"]
    assert len(list((again / "results.parquet").glob("part-*"))) == 3 and cells(again) == whole


def test_a_foreign_part_is_refused_naming_it_before_anything_runs(tmp_path, monkeypatch):
    import pyarrow as pa
    import pyarrow.parquet as pq
    folder = _study_folder(tmp_path)
    foreign = folder / "results.parquet" / "part-000100-000101-2.parquet"      # another study's rows
    pq.write_table(pa.table({"id": ["s000100", "s000101"], "index": [100, 101], "arm_scale": [1.0, 2.0]}),
                   foreign)
    nothing_runs(monkeypatch)
    with pytest.raises(StudyError, match=rf"{foreign}: its columns are not study 'tiny'"):
        read_table(folder, tiny())
    (folder / "metrics.json").unlink()
    with pytest.raises(StudyError) as e:
        _resume(tmp_path)
    assert str(foreign) in str(e.value) and "is not a part of this study" in str(e.value)


def test_a_part_with_another_column_type_is_refused_naming_it(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    folder = _study_folder(tmp_path)
    part = next((folder / "results.parquet").glob("part-*"))
    t = pq.read_table(part)
    text = pa.array([str(v) for v in t["x_max"].to_pylist()])
    t = t.set_column(t.column_names.index("x_max"), "x_max", text)
    pq.write_table(t, part)
    with pytest.raises(StudyError, match=r"x_max: string instead of double"):
        read_table(folder, tiny())
    with pytest.raises(StudyError, match=rf"{part}"):
        read_table(folder)       # without the study: unlike the first part


@pytest.mark.parametrize("text", ['{"format": 1, "study": "feedf', "[1, 2]", '{"study": "tiny"}', "\xff\xfe"])
def test_a_damaged_study_json_is_refused_naming_it(tmp_path, monkeypatch, capsys, text):
    folder = _study_folder(tmp_path)
    (folder / "study.json").write_bytes(text.encode("latin-1"))
    nothing_runs(monkeypatch)
    with pytest.raises(StudyError, match=rf"{folder / 'study.json'}.*run the study again with --overwrite"):
        _resume(tmp_path)
    assert main(["study", "replay", str(folder), "s000000", "--out", str(tmp_path / "x")]) == 2
    assert f"{folder / 'study.json'}" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_rows_beyond_the_samples_are_named_before_anything_runs(tmp_path, monkeypatch):
    folder = _study_folder(tmp_path)
    big = _study_folder(tmp_path, "big", scales=(1.2, 1.6, 2.0, 2.4))
    extra = folder / "results.parquet" / "part-000003-000003-1.parquet"
    shutil.copy(big / "results.parquet" / extra.name, extra)
    nothing_runs(monkeypatch)
    with pytest.raises(StudyError, match=rf"{extra} holds samples beyond the 3 of this run: indices \[3\]"):
        _resume(tmp_path)


def test_rows_of_another_seed_or_held_twice_are_named(tmp_path, monkeypatch):
    folder = _study_folder(tmp_path)
    seeded, _ = run_study(tiny(), tmp_path / "seeded", seed=5, chunk=1, progress=False)
    parts = folder / "results.parquet"
    mine = parts / "part-000001-000001-1.parquet"
    mine.unlink()
    shutil.copy(seeded / "results.parquet" / mine.name, mine)
    nothing_runs(monkeypatch)
    with pytest.raises(StudyError, match=rf"{mine} holds rows of another study seed \(samples \[1\]\)"):
        _resume(tmp_path)
    mine.unlink()
    twice = parts / "part-000000-000000-1.parquet"
    shutil.copy(twice, parts / "part-000000-000000-1b.parquet")
    with pytest.raises(StudyError, match=r"sample 0 is held twice, by .*part-000000-000000-1.parquet and "
                                         r".*part-000000-000000-1b.parquet"):
        _resume(tmp_path)


@contextlib.contextmanager
def read_only(path):
    """``path`` (a folder) made read-only for this process (root too: chattr +i), else the test skipped."""
    made = subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode == 0
    if not made:
        path.chmod(0o555)
    try:
        probe = path / ".probe"
        try:
            probe.touch()
            probe.unlink()
            pytest.skip(f"cannot make {path} read-only here (no chattr, and root ignores the mode)")
        except OSError:
            pass
        yield
    finally:
        if made:
            subprocess.run(["chattr", "-i", str(path)], check=True)
        else:
            path.chmod(0o755)


@pytest.mark.parametrize("which", ["DIR/NAME", "results.parquet"])
def test_a_read_only_folder_is_refused_before_anything_runs(tmp_path, monkeypatch, capsys, which):
    folder = _study_folder(tmp_path)
    (folder / "results.parquet" / "part-000002-000002-1.parquet").unlink()
    (folder / "metrics.json").unlink()
    target = folder if which == "DIR/NAME" else folder / "results.parquet"
    with read_only(target):
        nothing_runs(monkeypatch)
        with pytest.raises(StudyError, match=rf"cannot write in {target}: "):
            _resume(tmp_path)
        argv = ["study", "run", "tiny", "--out", str(tmp_path / "a"), "--resume"]
        registered(monkeypatch)
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"cannot write in {target}" in err and "Traceback" not in err
    assert read_table(folder).column("index").to_pylist() == [0, 1]


def test_a_run_that_fails_before_its_first_part_leaves_no_folder(tmp_path, monkeypatch):
    def broken(*a, **k):
        raise RuntimeError("engine down")
    monkeypatch.setattr("urvm_mj.studies.run.run_local", broken)
    with pytest.raises(RuntimeError, match="engine down"):
        run_study(tiny(), tmp_path / "deep" / "out", progress=False)
    assert not (tmp_path / "deep").exists()
    # a folder that was there is left as it was, with what it held
    monkeypatch.undo()
    folder = _study_folder(tmp_path, "kept")
    (folder / "results.parquet" / "part-000002-000002-1.parquet").unlink()
    monkeypatch.setattr("urvm_mj.studies.run.run_local", broken)
    with pytest.raises(RuntimeError):
        _resume(tmp_path, "kept")
    assert read_table(folder).column("index").to_pylist() == [0, 1]


def test_the_engine_is_not_reached_when_the_folder_refuses(tmp_path, monkeypatch):
    _study_folder(tmp_path)
    monkeypatch.setattr(engines_module, "evaluate", lambda *a, **k: pytest.fail("ran"))
    with pytest.raises(StudyError, match="already holds a study run"):
        run_study(tiny(), tmp_path / "a", progress=False)


def test_replay_refuses_an_existing_folder_without_overwrite_and_replaces_it_with(tmp_path, monkeypatch):
    registered(monkeypatch)
    folder = _study_folder(tmp_path)
    dest, _, identical = replay(folder, "s000001", tmp_path / "r")
    assert identical and dest == tmp_path / "r" / "tiny-s000001"
    (dest / "mine.txt").write_text("a note of mine")
    with pytest.raises(StudyError, match=rf"{dest} exists and is not empty; pass --overwrite"):
        replay(folder, "s000001", tmp_path / "r")
    assert (dest / "mine.txt").exists()
    dest, _, identical = replay(folder, "s000001", tmp_path / "r", overwrite=True)
    assert identical and not (dest / "mine.txt").exists() and (dest / "run.npz").exists()
    assert json.loads((dest / "metrics.json").read_text())["identical"]
    assert [p.name for p in (tmp_path / "r").iterdir()] == ["tiny-s000001"]      # no staging left


def test_replay_into_an_unwritable_place_is_refused_before_it_runs(tmp_path, monkeypatch, capsys):
    registered(monkeypatch)
    folder = _study_folder(tmp_path)
    a_file = tmp_path / "file"
    a_file.write_text("")
    ran = []
    monkeypatch.setattr("urvm_mj.loop.run", lambda *a, **k: ran.append(1))
    for out, words in (("/proc/nope", "cannot write results under --out /proc/nope"),
                       (str(a_file), f"--out {a_file} is a file, not a folder")):
        assert main(["study", "replay", str(folder), "s000000", "--out", out, "--rerun", "none"]) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err
    assert not ran
