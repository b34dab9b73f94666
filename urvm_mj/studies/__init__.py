"""Scenario studies: a named space of scenarios, a scenario -> metrics function, run on this
machine (``local``: threads of the compiled closed loop) or a Ray cluster (``ray``), into a resumable
parquet table, a metrics.json summary and figures. ``urvm-mj study list | run | replay``.

    from urvm_mj.studies import run_study, replay, STUDIES
    folder, summary = run_study("coupling", "runs", samples=20, workers=2)
"""
from .library import STUDIES
from .results import read_table
from .run import StudyInterrupted, get, replay, run_study
from .spaces import Choice, Grid, LogUniform, Normal, Space, Uniform, sample_id, sample_seed
from .study import Study, StudyError, evaluate

__all__ = ["Choice", "Grid", "LogUniform", "Normal", "STUDIES", "Space", "Study", "StudyError",
           "StudyInterrupted", "Uniform", "evaluate", "get", "read_table", "replay", "run_study", "sample_id",
           "sample_seed"]
