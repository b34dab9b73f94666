"""Writing an experiment's folder so that nothing half-written ever appears under its name.

Everything is written into a hidden staging folder next to ``DIR/NAME`` and moved into place
with one rename when the run has finished; an interrupted run leaves at most the staging folder,
which the next run removes. An existing non-empty ``DIR/NAME`` is refused unless overwrite=True.
"""
import json
import os
import shutil
from pathlib import Path

import numpy as np


class OutputExists(FileExistsError):
    pass


class ExperimentOutput:
    def __init__(self, root, name, overwrite=False):
        self.root = Path(root)
        self.final = self.root / name
        if self.final.exists() and (not self.final.is_dir() or any(self.final.iterdir())) and not overwrite:
            raise OutputExists(f"{self.final} exists and is not empty; pass --overwrite (overwrite=True) "
                               f"to replace it, or choose another --out")
        self.stage = self.root / f".{name}.partial"

    def __enter__(self):
        self.root.mkdir(parents=True, exist_ok=True)
        if self.stage.exists():
            shutil.rmtree(self.stage)
        self.stage.mkdir()
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            shutil.rmtree(self.stage, ignore_errors=True)
            return False
        if self.final.exists():
            old = self.root / f".{self.final.name}.old"
            shutil.rmtree(old, ignore_errors=True)
            os.replace(self.final, old)
            os.replace(self.stage, self.final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(self.stage, self.final)
        return False

    @property
    def path(self):
        """Where files go while the run is in progress (moved to ``final`` on success)."""
        return self.stage

    def save_case(self, case, arrays):
        tmp = self.stage / f".{case}.npz.tmp"
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, self.stage / f"{case}.npz")

    def save_json(self, name, obj):
        tmp = self.stage / f".{name}.tmp"
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_jsonable) + "\n")
        os.replace(tmp, self.stage / name)


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x)}")
