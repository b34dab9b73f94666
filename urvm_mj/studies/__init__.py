"""Scenario studies (issue 12): a named space of scenarios, a scenario -> metrics function, run on this
machine (``local``: threads of the compiled closed loop) or a Ray cluster (``ray``), into a resumable
parquet table, a metrics.json summary and figures. ``urvm-mj study list | run | replay``.

    from urvm_mj.studies import run_study, replay, STUDIES
    folder, summary = run_study("coupling", "runs", samples=20, workers=2)

The names load on first use, so that the command line's parser does not import the simulator.
"""
import importlib

_WHERE = {
    "STUDIES": "library", "read_table": "results", "StudyInterrupted": "run", "get": "run", "replay": "run",
    "run_study": "run", "Choice": "spaces", "Grid": "spaces", "LogUniform": "spaces", "Normal": "spaces",
    "Space": "spaces", "Uniform": "spaces", "sample_id": "spaces", "sample_seed": "spaces", "Study": "study",
    "StudyError": "study", "evaluate": "study",
}
__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
