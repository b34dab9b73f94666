"""The experiments' shared option checks: how many plant steps a run of ``duration`` seconds takes
(a duration of 0, -1, NaN or under half a step would otherwise give an empty run and a confusing
error much later) and which thruster an index or name means (-1 would silently be the last)."""
import numbers

from ..checks import step_count
from ..scenarios import profile  # noqa: F401  (re-exported: an experiment's inputs of t)


def steps(duration, timestep, name="duration"):
    """``round(duration / timestep)`` (``checks.step_count``: refused naming ``name`` unless >= 1)."""
    return step_count(duration, timestep, name)


def thruster_index(thruster, names):
    """The index of ``thruster`` (an index 0..h-1 or one of ``names``) among the plant's thrusters."""
    names = list(names)
    if isinstance(thruster, str):
        if thruster not in names:
            raise ValueError(f"thruster {thruster!r} is not one of the plant's thrusters {names}")
        return names.index(thruster)
    whole = isinstance(thruster, numbers.Integral) and not isinstance(thruster, bool)
    if not (whole and 0 <= thruster < len(names)):
        raise ValueError(f"thruster must be an index 0..{len(names) - 1} or a name of {names}, "
                         f"got {thruster!r}")
    return int(thruster)
