"""Benchmarks (``urvm-mj bench NAME``). Each module has ``add_arguments(parser)`` and
``run(args) -> dict`` (the JSON report) and ``table(report) -> str`` (the printed table).
Speeds are reported as ratios measured in one run: these machines are shared and noisy."""
from . import aba_bench, control_bench, plant_bench, replay_bench, viz_bench
from .arguments import number

BENCHES = {
    "plant": plant_bench,
    "aba": aba_bench,
    "viz": viz_bench,
    "control": control_bench,
    "replay": replay_bench,
}

__all__ = ["BENCHES", "number"]
