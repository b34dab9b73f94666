"""Fuzz: Plant construction options and the inputs of set_state / step / accelerations, both backends.

The contract (finite results or a documented exception naming the field; no stderr, no warning,
no crash, no hang) is in fuzz_helpers.py.
"""
import math
import warnings

import numpy as np
import pytest
from fuzz_helpers import (
    BACKENDS,
    HUGE,
    SPECIAL,
    Quiet,
    absurd,
    assert_names,
    finite,
    finite_floats,
    state_vector,
    vectors,
)
from hypothesis import given
from hypothesis import strategies as st

from urvm_mj import Plant, SimulationDiverged
from urvm_mj.plant import MJCFOptionOverridden
from urvm_mj.state import euler_to_rotation

pytestmark = pytest.mark.fuzz

STEPS = {"native": 20, "python": 3}     # the Python layer costs ~3 ms a step
STEP_FIELDS = ("tau", "voltage", "wrench")
STATE_FIELDS = ("eta", "nu", "q", "qd", "omega", "ua")
FLAGS = ("added_mass", "drag", "buoyancy", "thrusters", "gravity")


@pytest.fixture(scope="module")
def plants():
    return {b: Plant(backend=b) for b in BACKENDS}


def _size(p, field):
    return {"tau": p.n_joints, "voltage": p.n_thrusters, "wrench": 6, "eta": 6, "nu": 6, "q": p.n_joints,
            "qd": p.n_joints, "omega": p.n_thrusters, "ua": p.n_thrusters}[field]


def _start(p):
    p.reset()
    p.set_state(nu=[0.1, 0.05, -0.02, 0.01, 0.02, 0.05], qd=[0.2, -0.1, 0.1][:p.n_joints])
    return state_vector(p.state)


def _check_diverged(p, e):
    assert math.isfinite(e.t), e
    finite(state_vector(p.state), state_vector(e.last_state))


# -- construction ----------------------------------------------------------------------------
timesteps = st.one_of(st.floats(1e-5, 5e-3), st.sampled_from((0.0, -1e-3) + SPECIAL + (1e300,)),
                      st.sampled_from(("0.001", None, [0.001], b"1")))
integrators = st.sampled_from(("rk4", "euler", "implicitfast", "RK4", "Euler", "bogus", "", None, 4))
backends = st.sampled_from(BACKENDS + (None, "Native", "c", 1))


@given(option=st.sampled_from(("backend", "integrator", "timestep")), data=st.data(),
       fixed_base=st.booleans(), flags=st.fixed_dictionaries({f: st.booleans() for f in FLAGS}))
def test_construction_options(option, data, fixed_base, flags, capfd):
    """One option fuzzed at a time (the others valid), so a refusal must name that option."""
    opts = dict(backend=data.draw(st.sampled_from(BACKENDS)), integrator="rk4", timestep=0.001)
    fuzzed = {"backend": backends, "integrator": integrators, "timestep": timesteps}[option]
    opts[option] = x = data.draw(fuzzed, label=option)
    # None: the MJCF's <option> value (urvm.xml writes RK4, 1 ms)
    valid = {"backend": BACKENDS + (None,), "integrator": ("rk4", "euler", "implicitfast", None)}
    with Quiet(capfd):
        try:
            with warnings.catch_warnings():   # another value than urvm.xml's is said (MJCFOptionOverridden)
                warnings.simplefilter("ignore", MJCFOptionOverridden)
                p = Plant(fixed_base=fixed_base, **opts, **flags)
        except (ValueError, TypeError) as e:
            if option == "timestep":
                # strings, lists, bytes are refused too: the documented type is seconds (a number)
                assert not (x is None or isinstance(x, float) and 0 < x < 1), f"timestep={x!r} refused: {e}"
            else:
                assert x not in valid[option], f"{option}={x!r} refused: {e}"
            assert_names(e, option)
            return
        if option == "timestep":
            assert (x is None and p.timestep == 0.001) or (isinstance(x, float) and p.timestep == x), \
                f"timestep={x!r} accepted"
        else:
            assert x in valid[option], f"{option}={x!r} accepted"
        assert p.fixed_base == fixed_base and p.integrator == (opts["integrator"] or "rk4")
        s = p.step(voltage=[3.0] * p.n_thrusters, tau=[0.1] * p.n_joints, n=STEPS[p.backend])
        finite(state_vector(s))


# -- step / accelerations inputs -------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@given(field=st.sampled_from(STEP_FIELDS), data=st.data())
def test_step_inputs(plants, backend, field, data, capfd):
    p = plants[backend]
    before = _start(p)
    x = data.draw(vectors(_size(p, field)), label=field)
    with Quiet(capfd):
        try:
            s = p.step(**{field: x}, n=STEPS[backend])
        except SimulationDiverged as e:
            _check_diverged(p, e)
        except (ValueError, TypeError) as e:
            assert_names(e, field)
            assert np.array_equal(state_vector(p.state), before), "a refused step changed the state"
        else:
            finite(state_vector(s))


@pytest.mark.parametrize("backend", BACKENDS)
@given(field=st.sampled_from(STEP_FIELDS), data=st.data())
def test_accelerations_inputs(plants, backend, field, data, capfd):
    p = plants[backend]
    before = _start(p)
    x = data.draw(vectors(_size(p, field)), label=field)
    with Quiet(capfd):
        try:
            a = p.accelerations(**{field: x})
        except SimulationDiverged as e:
            _check_diverged(p, e)
        except (ValueError, TypeError) as e:
            assert_names(e, field)
        else:
            finite(a.nu_dot, a.qdd, a.omega_dot, a.ua_dot, p.thrust(), p.end_effector())
        assert np.array_equal(state_vector(p.state), before), "accelerations() changed the state"


n_values = st.one_of(st.integers(1, 30), st.integers(-3, 0), st.sampled_from(
    (2.5, 3.0, math.nan, math.inf, -math.inf, "3", "x", None, [2], 1e-3, np.int64(4), np.float64(2.0), True)))


@pytest.mark.parametrize("backend", BACKENDS)
@given(n=n_values)
def test_step_count(plants, backend, n, capfd):
    p = plants[backend]
    before = _start(p)
    if backend == "python" and isinstance(n, int) and n > 3:
        n = 3
    with Quiet(capfd):
        try:
            s = p.step(voltage=[2.0] * p.n_thrusters, n=n)
        except (ValueError, TypeError) as e:
            assert_names(e, "n ", "n=", "n must", "steps")
            assert np.array_equal(state_vector(p.state), before)
        else:
            assert float(n) == int(n) >= 1, f"step(n={n!r}) accepted"
            assert s.t == pytest.approx(int(n) * p.timestep, rel=1e-12)
            finite(state_vector(s))


# -- set_state ---------------------------------------------------------------------------------
angles = st.one_of(finite_floats(math.pi), st.sampled_from((math.pi / 2, -math.pi / 2, math.pi, -math.pi)))
times = st.one_of(st.floats(0, 1e4), st.sampled_from(SPECIAL + HUGE + (-1.0,)),
                  st.sampled_from(("1", None, [0.5], {"t": 1}, 1 + 2j)))


def _eta_of(x):
    xyz, rpy = st.lists(finite_floats(5), min_size=3, max_size=3), st.lists(angles, min_size=3, max_size=3)
    pose = st.tuples(xyz, rpy)
    return pose.map(lambda pa: pa[0] + pa[1]) | x


@pytest.mark.parametrize("backend", BACKENDS)
@given(field=st.sampled_from(STATE_FIELDS + ("t",)), data=st.data())
def test_set_state_inputs(plants, backend, field, data, capfd):
    p = plants[backend]
    before = _start(p)
    if field == "t":
        x = data.draw(times, label="t")
    else:
        x = data.draw(_eta_of(vectors(6)) if field == "eta" else vectors(_size(p, field), bound=50.0),
                      label=field)
    with Quiet(capfd):
        try:
            p.set_state(**{field: x})
        except (ValueError, TypeError) as e:
            assert_names(e, field)
            assert np.array_equal(state_vector(p.state), before), "a refused set_state changed the state"
            return
        except SimulationDiverged as e:
            # a finite but absurd state (1e300 rad/s) may have no finite dynamics: refused as a
            # divergence at the kept state, naming the field; a moderate one must work
            assert absurd(x), f"set_state({field}={x!r}): {e}"
            assert_names(e, field)
            assert np.array_equal(state_vector(p.state), before), "a refused set_state changed the state"
            assert np.array_equal(state_vector(e.last_state), before), "last_state is not the kept state"
            return
        s = p.state
        finite(state_vector(s))
        given_ = np.asarray(x, dtype=float).reshape(-1)
        if field == "t":
            assert s.t == (before[0] if x is None else float(x))
        elif field == "eta":
            assert np.array_equal(s.eta[:3], given_[:3])
            assert np.allclose(euler_to_rotation(s.eta[3:]), euler_to_rotation(given_[3:]), atol=1e-9)
        elif field == "nu":
            assert np.allclose(s.nu, given_, rtol=1e-12, atol=1e-12 * np.max(np.abs(given_), initial=1.0))
        else:
            assert np.array_equal(getattr(s, field), given_)
        # the state read back is a fixed point: setting it again changes nothing (also at gimbal lock,
        # theta = +-pi/2)
        p.set_state(s)
        again = state_vector(p.state)
        assert np.allclose(again, state_vector(s), rtol=1e-12, atol=1e-9), \
            f"set_state(p.state) moved the state: {state_vector(s).tolist()} -> {again.tolist()}"
        try:
            finite(state_vector(p.step(n=STEPS[backend])))
        except SimulationDiverged as e:
            _check_diverged(p, e)


@pytest.mark.parametrize("backend", BACKENDS)
@given(state=st.sampled_from(({"t": 0.0}, [0.0] * 6, "state", 3.0, (1, 2))))
def test_set_state_whole_state_must_be_a_state(plants, backend, state, capfd):
    p = plants[backend]
    before = _start(p)
    with Quiet(capfd):
        with pytest.raises((TypeError, ValueError)) as e:
            p.set_state(state)
    assert_names(e.value, "state", "State")
    assert np.array_equal(state_vector(p.state), before)
