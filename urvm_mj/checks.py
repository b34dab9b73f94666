"""Input validation shared by every public entry point: one place that decides what a valid
number, vector or count is, so that every error names the field and the value in the same words.
"""
import math
import numbers

import numpy as np

# Beyond this magnitude a state, or a control MuJoCo integrates, counts as diverged (m, rad, m/s,
# rad/s, V): MuJoCo itself treats |ctrl| > 1e10 as unstable. The native plugin's C step loop uses
# the same number (URVM_STATE_BOUND, checked against this one by the tests).
STATE_BOUND = 1e10


def vector(x, n, name, *, positive=False, nonneg=False, default_zero=True):
    """``x`` as a float array of exactly ``n`` entries (any shape with n elements), finite.

    ``None`` gives zeros when ``default_zero``. Strings, complex numbers, dicts and other
    non-real input are refused with a message naming ``name`` (numpy would otherwise coerce
    or fail with its own words)."""
    if x is None:
        if default_zero:
            return np.zeros(n)
        raise ValueError(f"{name} is required ({n} numbers)")
    if isinstance(x, (str, bytes, dict)):
        raise ValueError(f"{name} must be {n} real numbers, got {type(x).__name__} {x!r}")
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be {n} real numbers, got {x!r} ({e})") from None
    if raw.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be {n} real numbers, got {raw.dtype} values {_show(raw)}")
    a = raw.astype(float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got {a.size}: {_show(raw)}")
    # entry by entry on a Python list: no overflow warning (a . a warns at 1e300) and, for the
    # short vectors of the API, faster than a numpy ufunc call
    if not all(map(math.isfinite, a.tolist())):
        raise ValueError(f"{name} is not finite: {a.tolist()}")
    if positive and np.any(a <= 0):
        raise ValueError(f"{name} must be > 0, got {a.tolist()}")
    if nonneg and np.any(a < 0):
        raise ValueError(f"{name} must be >= 0, got {a.tolist()}")
    return a


def scalar(x, name, *, positive=False, nonneg=False):
    """A finite real number (bools and strings refused)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {type(x).__name__} {x!r}")
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if positive and v <= 0:
        raise ValueError(f"{name} must be > 0, got {v}")
    if nonneg and v < 0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def count(x, name, *, minimum=0):
    """A whole number >= ``minimum`` (2.7, '10', True and NaN refused)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Integral):
        raise ValueError(f"{name} must be a whole number >= {minimum}, got {type(x).__name__} {x!r}")
    v = int(x)
    if v < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {v}")
    return v


def _show(a):
    try:
        return np.asarray(a).tolist()
    except Exception:  # pragma: no cover - repr of an object numpy cannot list
        return repr(a)


def step_count(duration, timestep, name="duration"):
    """``round(duration / timestep)``, refused with a message naming ``name`` unless it is >= 1."""
    d = scalar(duration, name, positive=True)
    n = int(round(d / timestep))
    if n < 1:
        raise ValueError(f"{name} = {d:g} s is less than one plant step ({timestep:g} s): nothing to "
                         f"simulate; give {name} >= {timestep:g} s")
    return n


# the most steps one run may be asked for: far beyond any run's wall time, within a C int64 counter
MAX_STEPS = 1 << 62


def run_steps(duration, timestep, name="duration"):
    """``step_count`` of a run, also refused (a ValueError naming ``name``, not an OverflowError)
    when it is more steps than ``MAX_STEPS`` (e.g. a duration of 1e308 s)."""
    d = scalar(duration, name, positive=True)
    if not d / timestep < MAX_STEPS:
        raise ValueError(f"{name} = {d:g} s is more than 2**62 plant steps of {timestep:g} s: give a "
                         f"shorter {name}")
    return step_count(d, timestep, name)
