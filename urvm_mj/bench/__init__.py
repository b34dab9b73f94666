"""Benchmarks (``urvm-mj bench NAME``). Each module has ``add_arguments(parser)`` and
``run(args) -> dict`` (the JSON report) and ``table(report) -> str`` (the printed table).
Speeds are reported as ratios measured in one run: these machines are shared and noisy."""
import warnings

from ..plant import MJCFOptionOverridden
from . import aba_bench, control_bench, plant_bench, replay_bench, viz_bench
from .arguments import number

BENCHES = {
    "plant": plant_bench,
    "aba": aba_bench,
    "viz": viz_bench,
    "control": control_bench,
    "replay": replay_bench,
}



def run_bench(module, args):
    """``module.run(args)``, the JSON report. The benches build plants with each integrator on purpose
    (both are timed), so the MJCF's own <option integrator> being overridden is not worth a warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MJCFOptionOverridden)
        return module.run(args)


__all__ = ["BENCHES", "number", "run_bench"]
