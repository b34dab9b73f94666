"""Stepping a Plant through a scenario and recording what the thesis plots."""

from ..records import record, stack
from .options import profile, steps
from .progress import Progress, Silent


def simulate(plant, duration, *, tau=None, voltage=None, wrench=None, record_every=10,
             progress=True, label="run"):
    """Run ``duration`` seconds; ``tau``, ``voltage``, ``wrench`` are callables of t, constants or None
    (zero), held for each step (zero-order hold). Returns the stacked series, sampled every ``record_every``
    steps (the first and last samples included)."""
    n = steps(duration, plant.timestep)
    tau, voltage, wrench = profile(tau), profile(voltage), profile(wrench)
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
