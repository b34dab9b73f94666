"""Fuzz: user current functions (valid, raising, wrong shapes, NaN, huge) and current specs, both backends.

Contract in fuzz_helpers.py: a failing current function surfaces as the user's own exception (or one
whose ``__cause__`` it is) or a ValueError/TypeError naming the current, from the call that ran it,
with nothing on stderr and the plant left in its pre-step state. A valid function gives the same
trajectory on both backends (the Python layer is the oracle of the C plugin).
"""
import math

import numpy as np
import pytest
from fuzz_helpers import (
    BACKENDS,
    HUGE,
    SPECIAL,
    Quiet,
    UserError,
    absurd,
    assert_names,
    finite,
    is_user_error,
    state_vector,
)
from hypothesis import given
from hypothesis import strategies as st

from urvm_mj import Plant, SimulationDiverged
from urvm_mj.hydro import Constant, Current, Pulse, Step

pytestmark = pytest.mark.fuzz

STEPS = 9


def _swirl(amp, w):
    def fn(t):
        return (np.array([amp[0] * math.sin(w * t), amp[1] * math.cos(w * t), amp[2]]),
                np.array([amp[0] * w * math.cos(w * t), -amp[1] * w * math.sin(w * t), 0.0]))
    return fn


class Swirl(Current):
    """A user Current subclass with its own __call__ (must not be read as the built-in it derives from)."""

    def __init__(self, amp, w):
        self.fn = _swirl(amp, w)

    def __call__(self, t):
        return self.fn(t)


class Raising:
    """Raises the user's error from the k-th call on (0: at once, i.e. already at construction)."""

    def __init__(self, k, exc):
        self.k, self.calls, self.exc = k, 0, exc

    def __call__(self, t):
        self.calls += 1
        if self.calls > self.k:
            raise self.exc(f"fuzz current failed at call {self.calls}")
        return np.zeros(3), np.zeros(3)


class Returning:
    """Returns ``out`` at every call (a wrong shape, a string, NaN, or huge but finite numbers)."""

    def __init__(self, out):
        self.out = out

    def __repr__(self):
        return f"Returning({self.out!r})"

    def __call__(self, t):
        return self.out

    @property
    def finite_numbers(self):
        """Two finite 3-vectors: a legal current, however large (then a divergence is legal too)."""
        try:
            v, a = (np.asarray(x, dtype=float) for x in self.out)
        except (TypeError, ValueError):
            return False
        return v.shape == a.shape == (3,) and bool(np.all(np.isfinite(v)) and np.all(np.isfinite(a)))


amps = st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3)
freqs = st.floats(0.1, 5.0)
valid_fns = st.one_of(st.builds(_swirl, amps, freqs), st.builds(Swirl, amps, freqs))
bad_outputs = st.one_of(
    st.sampled_from([None, 3.0, "ab", (np.zeros(2), np.zeros(3)), (np.zeros(3),), (np.zeros(3), "abc"),
                     (np.zeros(3), np.zeros(3), 0), {"v": 1}, (np.zeros((3, 3)), np.zeros(3))]),
    st.tuples(st.lists(st.sampled_from(SPECIAL + HUGE), min_size=3, max_size=3), st.just([0.0, 0.0, 0.0])),
    st.tuples(st.just([0.0, 0.0, 0.0]), st.lists(st.sampled_from(SPECIAL), min_size=3, max_size=3)),
)
raising_fns = st.builds(Raising, st.integers(0, 6), st.sampled_from([UserError, ZeroDivisionError, KeyError]))


def _is_user(e, fn):
    if isinstance(fn, Raising):
        return isinstance(e, fn.exc) or is_user_error(e) or isinstance(e.__cause__, fn.exc)
    return False


@pytest.mark.parametrize("backend", BACKENDS)
@given(fn=st.one_of(valid_fns, raising_fns, bad_outputs.map(Returning)))
def test_current_functions(backend, fn, capfd):
    with Quiet(capfd):
        try:
            p = Plant(backend=backend, current=fn)
        except SimulationDiverged as e:   # a legal but enormous current: no finite dynamics at t = 0
            assert isinstance(fn, Returning) and fn.finite_numbers, e
            return
        except Exception as e:   # noqa: BLE001 - the property decides
            assert _is_user(e, fn) or (isinstance(e, (ValueError, TypeError)) and "current" in str(e)), \
                f"Plant(current=...) raised {type(e).__name__}: {e}"
            return
        calls = [lambda: p.set_state(nu=[0.1, 0.0, 0.05, 0.0, 0.0, 0.1])]
        # single steps: a failing step is undone, the steps before it in the same call are kept
        # (Plant.step), so "before" is the state before the failing step
        calls += [lambda: p.step(voltage=[2.0, 2.0, 0.0, 0.0])] * STEPS + [p.accelerations]
        for call in calls:   # each runs the current function (set_state and accelerations: a forward)
            before = state_vector(p.state)
            try:
                call()
            except SimulationDiverged as e:
                if isinstance(fn, Returning) and fn.finite_numbers:
                    assert np.all(np.isfinite(state_vector(p.state))), e
                    break
                raise AssertionError(f"a current function's failure reported as a divergence: {e}") from e
            except Exception as e:   # noqa: BLE001
                ok = _is_user(e, fn) or (isinstance(e, (ValueError, TypeError)) and "current" in str(e))
                assert ok, f"{type(e).__name__}: {e}"
                assert np.array_equal(state_vector(p.state), before), "a failed call left the plant moved"
                break
            finite(state_vector(p.state), p.data.qacc)


both_backends = pytest.mark.skipif(len(BACKENDS) < 2, reason="needs the native plugin and the Python layer")


@both_backends
@given(fn=valid_fns, n=st.integers(1, 40))
def test_valid_current_functions_agree_across_backends(fn, n, capfd):
    """Two implementations, one trajectory: a user function (or Current subclass) is evaluated
    by the native backend exactly as by the Python layer."""
    out = []
    with Quiet(capfd):
        for backend in BACKENDS:
            p = Plant(backend=backend, current=fn)
            p.set_state(nu=[0.2, -0.1, 0.05, 0.1, -0.1, 0.3], qd=[0.5, -0.5, 0.2])
            out.append(state_vector(p.step(tau=[0.5, -0.2, 0.1], voltage=[4, 4, -3, 3], n=n)))
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-10)


@both_backends
@given(fn=valid_fns)
def test_stateful_current_is_evaluated_at_every_call(fn, capfd):
    """A function whose output changes between two calls at the same t is called again."""
    gain = [1.0]

    def scaled(t):
        v, a = fn(t)
        return gain[0] * (v + np.array([0.3, 0.0, 0.0])), gain[0] * a

    res = {}
    with Quiet(capfd):
        for backend in BACKENDS:
            p = Plant(backend=backend, current=scaled)
            p.set_state(nu=[0.2, -0.1, 0.05, 0.1, -0.1, 0.3])
            gain[0] = 1.0
            a1 = p.accelerations().nu_dot
            gain[0] = -2.0
            a2 = p.accelerations().nu_dot
            res[backend] = (a1, a2)
            gain[0] = 1.0
    for backend in BACKENDS:
        assert not np.allclose(*res[backend], rtol=0, atol=1e-9), f"{backend}: stale current at the same t"
    np.testing.assert_allclose(res["native"][1], res["python"][1], rtol=1e-9, atol=1e-9)


specs = st.one_of(
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    st.lists(st.floats(-2, 2), min_size=0, max_size=5).filter(lambda v: len(v) != 3),
    st.lists(st.sampled_from(SPECIAL + HUGE), min_size=3, max_size=3),
    st.sampled_from(["0.3", "abc", {"x": 1}, 0.5, 1 + 1j]),
)
shapes = st.sampled_from(("Constant", "Step", "Pulse"))
times = st.one_of(st.floats(0, 5), st.sampled_from(SPECIAL + (-1.0, 1e300, "1")))


@pytest.mark.parametrize("backend", BACKENDS)
@given(shape=shapes, v=specs, start=times, ramp=times, duration=times)
def test_builtin_currents(backend, shape, v, start, ramp, duration, capfd):
    """Constant / Step / Pulse with any fields: refused naming the field, or finite steps, or,
    for an absurd velocity only, a reported divergence."""
    with Quiet(capfd):
        try:
            c = {"Constant": lambda: Constant(v), "Step": lambda: Step(v, start=start, ramp=ramp),
                 "Pulse": lambda: Pulse(v, start=start, duration=duration, ramp=ramp)}[shape]()
        except (ValueError, TypeError) as e:
            assert_names(e, "velocity", "start", "ramp", "duration", "current")
            return
        for name, x in (("start", start), ("ramp", ramp), ("duration", duration)):
            if shape == "Constant" or (name == "duration" and shape == "Step"):
                continue
            ok = isinstance(x, float) and math.isfinite(x) and (name == "start" or x >= 0)
            assert ok, f"{shape}({name}={x!r}) accepted"
        # a legal but physically absurd current (1e6 m/s and beyond: the HUGE entries) may make the
        # plant diverge, reported as such at a finite state; a moderate one (|v| <= 2 m/s) may not
        huge = absurd(c.velocity)
        try:
            p = Plant(backend=backend, current=c)
        except SimulationDiverged as e:   # no finite dynamics at t = 0
            assert huge, f"{c!r}: diverged at construction: {e}"
            return
        t_end = 0.0
        for t0 in (0.0, max(c.start if hasattr(c, "start") else 0.0, 0.0) - 0.001):
            p.set_state(t=t0)
            if math.isfinite(t0):
                try:
                    finite(state_vector(p.step(voltage=[1.0] * 4, n=STEPS)))
                except SimulationDiverged as e:
                    if not huge:
                        raise AssertionError(f"{c!r}: diverged: {e}") from e
                    finite(state_vector(p.state), state_vector(e.last_state))
                    return
                t_end = p.time
        assert math.isfinite(t_end)
