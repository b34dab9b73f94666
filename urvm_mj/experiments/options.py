"""The experiments' shared option checks: how many plant steps a run of ``duration`` seconds takes
(a duration of 0, -1, NaN or under half a step would otherwise give an empty run and a confusing
error much later) and which thruster an index or name means (-1 would silently be the last)."""
import numbers

import numpy as np

from ..checks import step_count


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


def profile(x):
    """An input of the run as a function of t: a callable as it is, None (zero) as None, anything
    else a constant held for the whole run (``tau=[1, 0, 0]``; the Plant checks its values)."""
    if x is None or callable(x):
        return x
    value = np.array(x)     # a copy: the caller's list may change while we run

    def constant(t):
        return value
    return constant
