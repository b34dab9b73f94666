"""Benchmarks (``urvm-mj bench NAME``). Each module has ``add_arguments(parser)`` and
``run(args) -> dict`` (the JSON report) and ``table(report) -> str`` (the printed table).
Speeds are reported as ratios measured in one run: these machines are shared and noisy."""
BENCHES = {
    "plant": "urvm_mj.bench.plant",
    "aba": "urvm_mj.bench.aba",
    "viz": "urvm_mj.bench.viz",
}
