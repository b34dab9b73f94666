"""Run a registered experiment into ``DIR/NAME/``: one .npz per case, metrics.json, PNG figures
and a Rerun recording (``recording.rrd``)."""
import sys
from pathlib import Path

from .. import viz
from ..plotting import pyplot as _pyplot
from .output import ExperimentOutput
from .registry import get

RERUN = ("save", "spawn", "serve", "none")


class RecordingFailed(RuntimeError):
    """The Rerun recording could not be written; everything else of the run is in ``folder``
    (``result`` is the simulated ExperimentResult). The CLI exits with code 3 for it."""

    def __init__(self, folder, result, error):
        self.folder, self.result, self.error = folder, result, error
        super().__init__(f"the Rerun recording failed ({type(error).__name__}: {error}); the other results "
                         f"(.npz, metrics.json, figures) are in {folder}")

    def __reduce__(self):   # picklable, so a process pool can hand it back (as SimulationDiverged)
        return (type(self), (self.folder, self.result, self.error))


def run_experiment(name, out, *, overwrite=False, rerun="save", realtime=False, progress=True, **kwargs):
    """Simulate experiment ``name`` and write its folder; returns (folder, ExperimentResult).

    rerun: "save" (only DIR/NAME/recording.rrd), "spawn" (also a local viewer), "serve" (also a
    gRPC + web viewer), "none" (no recording).
    """
    entry = get(name)
    if rerun not in RERUN:      # every option is checked before anything is simulated
        raise ValueError(f"rerun must be one of {', '.join(RERUN)}, got {rerun!r}")
    output = ExperimentOutput(out, name, overwrite=overwrite)
    simulate, figures = entry.load()
    with output:   # claims DIR/NAME (unwritable, busy or existing: refused here, before simulating)
        if progress:
            print(f"{name}: {entry.title}", file=sys.stderr, flush=True)
        result = simulate(progress=progress, **kwargs)
        for case, arrays in result.cases.items():
            output.save_case(case, arrays)
        output.save_json("metrics.json", result.metrics)
        plt = _pyplot()
        if plt is not None:
            figures(result, output.path, plt)
        elif progress:
            print("  (matplotlib not installed: no PNG figures; pip install 'urvm-mj[plot]')",
                  file=sys.stderr)
        failed = None
        if rerun != "none":
            rrd = output.path / "recording.rrd"
            try:     # a viewer that cannot be reached is only a warning (viz.sinks); anything else
                viz.record(result, rrd, sink=rerun, realtime=realtime)   # costs the .rrd, not the run
            except Exception as e:
                rrd.unlink(missing_ok=True)
                failed = e
    if failed is not None:
        raise RecordingFailed(Path(output.final), result, failed) from failed
    return Path(output.final), result
