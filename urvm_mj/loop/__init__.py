"""The closed loop at plant speed: ``closed_loop`` (one run; compiled, no Python per step, when it can
take it), ``Scenario`` / ``run`` / ``run_many`` (self-contained runs, batched across threads with the
GIL released: the same bits whatever the thread count)."""
from .closed_loop import closed_loop, compiled_reason, raise_failure, step_times
from .drive import Drive
from .reference import reference_loop
from .scenario import Outcome, Scenario, run, run_many

__all__ = ["Drive", "closed_loop", "compiled_reason", "raise_failure", "step_times", "reference_loop",
           "Outcome", "Scenario", "run", "run_many"]
