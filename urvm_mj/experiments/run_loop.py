"""Stepping a Plant through a scenario and recording what the thesis plots."""
import numpy as np

from .progress import Progress, Silent
from .result import stack


def record(plant, extra=None):
    """One sample of the standard series at the plant's current state, which the caller has just
    evaluated with this step's inputs (``plant.forward(tau, voltage, wrench)``)."""
    s = plant.state
    row = {"t": s.t, "eta": s.eta, "nu": s.nu, "q": s.q, "qd": s.qd, "omega": s.omega, "ua": s.ua,
           "qpos": plant.data.qpos.copy()}
    if plant.hydro.end_effector_site_id >= 0:
        row["ee"] = plant.end_effector()
    tau, voltage, wrench = plant.inputs
    row["tau"], row["voltage"] = tau, voltage
    row["coupling_wrench"] = plant.coupling_wrench(evaluate=False)
    row["thrust"] = plant.thrust()
    if extra:
        row.update(extra)
    return row


def simulate(plant, duration, *, tau=None, voltage=None, wrench=None, record_every=10,
             progress=True, label="run"):
    """Run ``duration`` seconds; ``tau``, ``voltage``, ``wrench`` are callables of t (or None = zero),
    held for each step (zero-order hold). Returns the stacked series, sampled every ``record_every``
    steps (the first and last samples included)."""
    n = int(round(duration / plant.timestep))
    prog = Progress(label, n) if progress else Silent()
    f = lambda g, t: None if g is None else g(t)  # noqa: E731
    rows = []
    for k in range(n):
        t = plant.time
        u = (f(tau, t), f(voltage, t), f(wrench, t))
        if k % record_every == 0:
            plant.forward(*u)
            rows.append(record(plant))
        plant.step(*u)
        prog.update(k + 1)
    plant.forward(*u)
    rows.append(record(plant))
    return stack(rows)
