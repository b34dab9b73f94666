"""What a run records and how it is laid out: the format the experiments write and ``urvm_mj.viz``
reads, in one place so that neither depends on the other.

A run is a dict of series (name -> array whose first axis is time ``t``), stacked from one sample
dict per recorded instant (``record`` / ``state_record``, then ``stack``). An ``ExperimentResult``
names several runs (cases) with headline metrics and the MuJoCo model they ran on.
"""
from dataclasses import dataclass, field
from typing import Optional

import mujoco
import numpy as np


def _state(plant):
    s = plant.state
    return {"t": s.t, "eta": s.eta, "nu": s.nu, "q": s.q, "qd": s.qd, "omega": s.omega, "ua": s.ua,
            "qpos": plant.data.qpos.copy()}


def state_record(plant, extra=None):
    """The state series alone (t, eta, nu, q, qd, omega, ua, qpos) and the inputs (tau, voltage):
    nothing is evaluated, so it costs no forward pass."""
    row = _state(plant)
    row["tau"], row["voltage"] = plant.inputs[0], plant.inputs[1]
    if extra:
        row.update(extra)
    return row


def record(plant, extra=None):
    """One sample of the standard series at the plant's current state, which the caller has just
    evaluated with this step's inputs (``plant.forward(tau, voltage, wrench)``): the state series,
    ``ee`` (when the model has an end-effector site), tau, voltage, coupling_wrench, thrust."""
    row = _state(plant)
    if plant.hydro.end_effector_site_id >= 0:
        row["ee"] = plant.end_effector()
    tau, voltage, _ = plant.inputs
    row["tau"], row["voltage"] = tau, voltage
    row["coupling_wrench"] = plant.coupling_wrench(evaluate=False)
    row["thrust"] = plant.thrust()
    if extra:
        row.update(extra)
    return row


def stack(rows):
    """List of sample dicts -> dict of stacked arrays (time first)."""
    keys = rows[0].keys()
    return {k: np.array([r[k] for r in rows]) for k in keys}


# The Euler-angle columns of the pose series. They are recorded wrapped, as they are defined (eta's
# angles from MuJoCo's quaternion, in (-pi, pi]; error_body's wrapped to [-pi, pi) so that the
# controller turns the short way round), and drawn continuous (figures, Rerun), where the angle
# turned is the point: a heading through +-pi would otherwise be drawn as a jump of 2 pi.
ANGLE_COLUMNS = {"eta": slice(3, 6), "error_body": slice(3, 6)}


class Unwrap:
    """Makes the angle columns (``ANGLE_COLUMNS``) of series continuous (``np.unwrap`` along time),
    carrying on across consecutive slices of one run (a live or paced recording): call it with each
    slice of series ``name`` in order. Other series, and samples without a wrap, pass unchanged."""

    def __init__(self):
        self._last = {}    # name -> (last raw angles, last drawn angles)

    def __call__(self, name, a):
        cols = ANGLE_COLUMNS.get(name)
        a = np.asarray(a)
        if cols is None or a.ndim != 2 or a.shape[1] != 6 or len(a) == 0:
            return a
        ang = a[:, cols].astype(float)
        last = self._last.get(name)
        if last is None:
            cont = np.unwrap(ang, axis=0)
        else:
            raw, drawn = last
            cont = np.unwrap(np.vstack([raw, ang]), axis=0)[1:] + (drawn - raw)
        self._last[name] = (ang[-1].copy(), cont[-1].copy())
        out = a.astype(float)
        out[:, cols] = cont
        return out


def unwrapped(name, a):
    """Series ``name`` (time first) of one whole run with its angle columns continuous (see ``Unwrap``)."""
    return Unwrap()(name, a)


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
