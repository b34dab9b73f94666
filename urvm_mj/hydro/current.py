"""Ocean currents: world-frame velocity v_f(t) with a consistent acceleration a_f(t).

A current is any callable ``current(t) -> (v_f, a_f)`` (two world-frame 3-vectors);
the shapes here cover the thesis' scenarios. The fluid is uniform in space and
irrotational (thesis 4.2.1).
"""
import abc
import math
from dataclasses import dataclass

import numpy as np

from ..checks import scalar, vector


class Current(abc.ABC):
    """Base class; subclasses implement __call__(t) -> (v_f, a_f)."""

    @abc.abstractmethod
    def __call__(self, t):
        """World-frame (v_f, a_f) at time t."""


def _vec3(v, name):
    """A finite world-frame 3-vector; anything else (strings, dicts, NaN, wrong length) refused
    naming ``name``."""
    return vector(v, 3, f"{name} (a finite world-frame 3-vector [x, y, z])", default_zero=False)


@dataclass(frozen=True)
class Constant(Current):
    """A steady current: v_f constant, a_f = 0."""
    velocity: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "velocity", tuple(_vec3(self.velocity, "current velocity")))

    def __call__(self, t):
        return np.array(self.velocity), np.zeros(3)


def _smoothstep(x):
    """C1 ramp 0 -> 1 on [0, 1] and its derivative."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x)


def _step_profile(t, start, ramp):
    """(s, ds/dt) of a unit step at ``start`` with a C1 ramp of ``ramp`` seconds (ideal if 0)."""
    if ramp == 0.0:
        return (1.0 if t >= start else 0.0), 0.0
    s, ds = _smoothstep((t - start) / ramp)
    return s, ds / ramp


@dataclass(frozen=True)
class Step(Current):
    """Current switching on to ``velocity`` at ``start`` with a C1 ramp of ``ramp`` seconds.

    With ``ramp = 0`` the step is ideal: v_f jumps and a_f = 0 (its Dirac impulse is not
    representable); a finite ramp gives the fluid-acceleration forces of the transition.
    """
    velocity: tuple = (1.0, 0.0, 0.0)
    start: float = 0.0
    ramp: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "velocity", tuple(_vec3(self.velocity, "current velocity")))
        object.__setattr__(self, "start", scalar(self.start, "Step: start (s)"))
        object.__setattr__(self, "ramp", scalar(self.ramp, "Step: ramp (s)", nonneg=True))

    def __call__(self, t):
        s, ds = _step_profile(t, self.start, self.ramp)
        v = np.array(self.velocity)
        return s * v, ds * v


@dataclass(frozen=True)
class Pulse(Current):
    """``velocity`` from ``start`` for ``duration`` seconds, on and off with C1 ramps.

    The thesis' comparative study (6.5): Pulse((1, 1, 0), duration=0.2).
    """
    velocity: tuple = (1.0, 1.0, 0.0)
    duration: float = 0.2
    start: float = 0.0
    ramp: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "velocity", tuple(_vec3(self.velocity, "current velocity")))
        object.__setattr__(self, "start", scalar(self.start, "Pulse: start (s)"))
        object.__setattr__(self, "duration", scalar(self.duration, "Pulse: duration (s)", positive=True))
        object.__setattr__(self, "ramp", scalar(self.ramp, "Pulse: ramp (s)", nonneg=True))
        if not (2 * self.ramp <= self.duration and math.isfinite(self.start + self.duration)):
            raise ValueError(f"Pulse: need duration > 0 and 0 <= ramp <= duration/2, "
                             f"got duration={self.duration}, ramp={self.ramp}")

    def __call__(self, t):
        s1, d1 = _step_profile(t, self.start, self.ramp)
        s2, d2 = _step_profile(t, self.start + self.duration - self.ramp, self.ramp)
        v = np.array(self.velocity)
        return (s1 - s2) * v, (d1 - d2) * v


BUILT_IN = (Constant, Step, Pulse)


class _Checked(Current):
    """Wraps a user callable (a function or a Current subclass of one's own) and checks what it
    returns, naming the callable and the time; an exception it raises gets a note naming both."""

    def __init__(self, fn):
        self.fn = fn

    def __repr__(self):
        return f"current({self.fn!r})"

    def __call__(self, t):
        try:
            out = self.fn(t)
        except Exception as e:
            e.add_note(f"raised by the current {self.fn!r} at t = {t!r} s")
            raise
        try:
            v, a = out
        except (TypeError, ValueError):
            raise ValueError(f"current {self.fn!r} must return (v_f, a_f), got {out!r} at t={t}") from None
        return _vec3(v, f"current {self.fn!r}: v_f at t={t}"), _vec3(a, f"current {self.fn!r}: a_f at t={t}")


def checked(current):
    """``current`` as a callable whose output is validated: the built-in shapes (trusted) as they
    are, anything else (a user function or Current subclass) wrapped in the checks."""
    return current if type(current) in BUILT_IN or type(current) is _Checked else _Checked(current)


def as_current(spec):
    """A Current from None (still water), a 3-vector (constant), a Current, or fn(t)->(v_f, a_f)."""
    if spec is None:
        return Constant()
    if isinstance(spec, Current):
        return spec
    if callable(spec):
        return _Checked(spec)
    return Constant(tuple(_vec3(spec, "current velocity")))
