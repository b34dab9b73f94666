"""What an experiment returns: named cases of time series, headline metrics, the model it ran on."""
from dataclasses import dataclass, field
from typing import Optional

import mujoco
import numpy as np


@dataclass
class ExperimentResult:
    """``cases[name]`` maps series names to arrays whose first axis is time (``t``).

    Every case carries at least ``t`` and, for runs of a Plant, ``qpos`` (MuJoCo's generalized
    positions, so viewers can replay the bodies) plus the thesis' series (eta, nu, q, qd, ee, ...).
    ``ideal_case`` names the case that is the pilot's intended path (drawn beside the others).
    """
    name: str
    cases: dict
    metrics: dict
    model: Optional[mujoco.MjModel] = None
    ideal_case: Optional[str] = None
    info: dict = field(default_factory=dict)

    def case(self, name):
        if name not in self.cases:
            raise KeyError(f"experiment {self.name!r} has no case {name!r}; cases: {sorted(self.cases)}")
        return self.cases[name]


def stack(rows):
    """List of dicts of arrays -> dict of stacked arrays (time first)."""
    keys = rows[0].keys()
    return {k: np.array([r[k] for r in rows]) for k in keys}
