"""The local engine: the same table whatever the workers and chunking; failures are rows."""
import math

import numpy as np
import pytest
from study_helpers import assert_same_table, cells, quick

from urvm_mj.loop import Scenario
from urvm_mj.studies import Grid, Space, Study, read_table, run_study
from urvm_mj.studies.library import COMPARATIVE_METRICS, comparative_metrics, comparative_scenarios


def test_one_and_two_workers_give_the_same_table(tmp_path):
    s = quick()
    a, _ = run_study(s, tmp_path / "a", samples=6, workers=1, chunk=2, progress=False)
    b, summ = run_study(s, tmp_path / "b", samples=6, workers=2, chunk=5, progress=False)
    assert_same_table(a, b)
    c = cells(a)
    assert c["id"] == [f"s{i:06d}" for i in range(6)] and summ["rows"] == 6 and summ["complete"]
    assert "ok" in c["status"]          # the thesis point (sample 0) runs to the end
    assert c["status"][0] == "ok" and summ["summary"]["thesis_point"]["id"] == "s000000"


HARD = {"current": 1.0, "pulse": 0.9, "thrust_limit": 50.0}   # diverges at a 20 ms period by 0.6 s


def _failing_scenarios(params, seed, duration):
    if params["mode"] == "build":
        raise RuntimeError("no scenario for this sample")
    return comparative_scenarios({"period": params["period"], **HARD}, seed, duration)


def _failing_metrics(params, outcomes):
    if params["mode"] == "metrics":
        raise ZeroDivisionError("metric blew up")
    return comparative_metrics({"period": params["period"], **HARD}, outcomes)


def test_a_diverging_or_raising_sample_is_a_row(tmp_path):
    # the comparative gains at a 20 ms control period under a 0.9 s, 1 m/s pulse diverge within 0.6 s
    space = Space(Grid("period", (0.001, 0.02)), Grid("mode", ("run", "build", "metrics")))
    study = Study("failures", "rows for failures", space, _failing_scenarios, _failing_metrics,
                  COMPARATIVE_METRICS, duration=1.0)
    folder, summ = run_study(study, tmp_path, workers=2, progress=False)
    rows = {(r["period"], r["mode"]): r for r in read_table(folder).to_pylist()}
    assert len(rows) == 6 and summ["complete"]
    ok = rows[(0.001, "run")]
    assert ok["status"] == "ok" and ok["message"] == "" and math.isfinite(ok["ee_error_area_ratio"])
    div = rows[(0.02, "run")]
    assert div["status"] == "diverged" and "diverged" in div["message"] and div["message"].startswith("aba:")
    assert all(math.isnan(div[m]) for m in COMPARATIVE_METRICS)
    for p in (0.001, 0.02):
        b = rows[(p, "build")]
        assert b["status"] == "error"
        assert b["message"] == "scenario: RuntimeError: no scenario for this sample"
    m = rows[(0.001, "metrics")]
    assert m["status"] == "error" and m["message"] == "metrics: ZeroDivisionError: metric blew up"
    assert rows[(0.02, "metrics")]["status"] == "diverged"    # the run failed before the metrics
    assert summ["status"] == {"diverged": 2, "error": 3, "ok": 1}


def test_bad_options_are_refused_before_running(tmp_path):
    from urvm_mj.studies import StudyError
    with pytest.raises(StudyError, match="unknown study 'nope'; studies: coupling"):
        run_study("nope", tmp_path)
    with pytest.raises(StudyError, match="--samples must be a whole number >= 1"):
        run_study("coupling", tmp_path, samples=0)
    with pytest.raises(StudyError, match="more than its grid's 25 points"):
        run_study("feedforward", tmp_path, samples=26)
    with pytest.raises(StudyError, match="--seed"):
        run_study("coupling", tmp_path, seed=-1)
    with pytest.raises(StudyError, match="--duration"):
        run_study("coupling", tmp_path, duration=0.0)
    with pytest.raises(StudyError, match="--workers"):
        run_study("coupling", tmp_path, workers=0)
    assert not (tmp_path / "coupling").exists()


def _odd_builders(params, seed, duration):
    kind = params["kind"]
    if kind == "list":
        return [Scenario(duration=duration)]
    if kind == "empty":
        return {}
    if kind == "not_a_scenario":
        return {"run": {"duration": duration}}
    return {"run": Scenario(duration=duration, initial={"eta": np.zeros(6)})}     # unhashable: not cached


def test_whatever_a_scenarios_function_returns_is_a_row(tmp_path):
    study = Study("odd", "odd builders", Space(Grid("kind", ("list", "empty", "not_a_scenario", "array"))),
                  _odd_builders, lambda p, o: {"x": float(o["run"].series["t"][-1])}, ("x",), duration=0.02)
    folder, summ = run_study(study, tmp_path, workers=2, progress=False)
    rows = {r["kind"]: r for r in read_table(folder).to_pylist()}
    assert summ["complete"] and summ["status"] == {"error": 3, "ok": 1}
    assert "must return a non-empty dict {case: Scenario}, got list" in rows["list"]["message"]
    assert "got dict {}" in rows["empty"]["message"]
    assert "'run': dict" in rows["not_a_scenario"]["message"]
    assert rows["array"]["x"] == pytest.approx(0.02)
