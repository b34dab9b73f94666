"""Run a registered experiment into ``DIR/NAME/``: one .npz per case, metrics.json, PNG figures
and a Rerun recording (``recording.rrd``)."""
import sys
from pathlib import Path

from .output import ExperimentOutput
from .registry import get


def _pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        return plt
    except ImportError:
        return None


def run_experiment(name, out, *, overwrite=False, rerun="save", realtime=False, progress=True, **kwargs):
    """Simulate experiment ``name`` and write its folder; returns (folder, ExperimentResult).

    rerun: "save" (only DIR/NAME/recording.rrd), "spawn" (also a local viewer), "serve" (also a
    gRPC + web viewer), "none" (no recording).
    """
    entry = get(name)
    output = ExperimentOutput(out, name, overwrite=overwrite)   # refuse early, before simulating
    simulate, figures = entry.load()
    if progress:
        print(f"{name}: {entry.title}", file=sys.stderr, flush=True)
    result = simulate(progress=progress, **kwargs)
    with output:
        for case, arrays in result.cases.items():
            output.save_case(case, arrays)
        output.save_json("metrics.json", result.metrics)
        plt = _pyplot()
        if plt is not None:
            figures(result, output.path, plt)
        elif progress:
            print("  (matplotlib not installed: no PNG figures; pip install 'urvm-mj[plot]')", file=sys.stderr)
        if rerun != "none":
            from .. import viz
            viz.record(result, output.path / "recording.rrd", sink=rerun, realtime=realtime)
    return Path(output.final), result
