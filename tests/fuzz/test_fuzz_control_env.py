"""Fuzz: StationKeeper options and measurements, and the dm_env tasks' actions and options.

Contract in fuzz_helpers.py: finite voltages / observations / rewards, or ValueError/TypeError
naming the argument (``action`` for env actions), nothing on stderr, no warning.
"""
import math
import warnings

import numpy as np
import pytest
from fuzz_helpers import HUGE, SPECIAL, Quiet, absurd, assert_names, finite, vectors
from hypothesis import given
from hypothesis import strategies as st

from urvm_mj import Plant, env
from urvm_mj.control import Measurement, StationKeeper, ThrustUnreachable
from urvm_mj.model import URVM
from urvm_mj.plant import MJCFOptionOverridden

pytestmark = pytest.mark.fuzz


@pytest.fixture(scope="module")
def desc():
    return URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)


@pytest.fixture(scope="module")
def layout():
    return URVM.thesis()


# -- StationKeeper -----------------------------------------------------------------------------
DOFS = ("x", "y", "z", "phi", "theta", "psi")
SPELLINGS = {"dofs": ("dofs", "DOF"), "random": ("random", "seed", "Seed"),   # other words for the field
             "control_timestep": ("control_timestep", "Control timestep")}
KEEPER_OPTIONS = {
    "dofs": st.one_of(st.lists(st.sampled_from(DOFS), min_size=1, max_size=6, unique=True).map(tuple),
                      st.sampled_from((("x", "q"), (), ("X",), "xy", ("x", "x")))),
    "model": st.sampled_from(("aba", "newton-euler", "pid", "ABA", None)),
    "period": st.one_of(st.floats(1e-4, 0.05), st.sampled_from((0.0, -1e-3, "0.01", None) + SPECIAL)),
    "allocation": st.sampled_from(("even", "pinv", "bogus", None)),
    "inertia": st.sampled_from(("gains", "model", "mass", None)),
    "target": st.one_of(st.none(), vectors(6, bound=2.0)),
    "voltage_limit": st.one_of(st.none(), st.floats(1.0, 48.0), st.sampled_from((0.0, -5.0, math.nan, "24"))),
}


@given(option=st.sampled_from(sorted(KEEPER_OPTIONS)), data=st.data())
def test_station_keeper_options(desc, layout, option, data, capfd):
    x = data.draw(KEEPER_OPTIONS[option], label=option)
    m = Measurement(t=0.0, eta=[0.1, -0.1, 0, 0, 0, 0.2], nu=[0.1, 0, 0, 0, 0, 0.05], q=[0.3, 0.1, 0.2],
                    qd=[0.1, 0, 0], tau=[0.5, 0, 0], omega=np.zeros(4))
    with Quiet(capfd):
        try:
            keeper = StationKeeper(desc, layout=layout, **{option: x})
        except (ValueError, TypeError) as e:
            assert_names(e, *SPELLINGS.get(option, (option,)))
            return
        try:
            v = keeper(m)
        except (ValueError, TypeError) as e:
            # a bad target may only be detected when used; it must still be named
            assert option == "target", f"StationKeeper({option}={x!r}) accepted, then failed: {e}"
            assert_names(e, "target")
            return
        finite(v)
        assert np.shape(v) == (4,)


measurement_fields = {"t": st.one_of(st.floats(0, 100), st.sampled_from(SPECIAL + ("1",))),
                      "eta": vectors(6, bound=3.0), "nu": vectors(6, bound=3.0), "q": vectors(3, bound=3.0),
                      "qd": vectors(3, bound=3.0), "tau": vectors(3, bound=3.0),
                      "omega": vectors(4, bound=50.0)}


@given(field=st.sampled_from(sorted(measurement_fields)), data=st.data())
def test_station_keeper_measurements(desc, layout, field, data, capfd):
    values = dict(t=0.0, eta=[0.1, -0.1, 0, 0, 0, 0.2], nu=[0.1, 0, 0, 0, 0, 0.05], q=[0.3, 0.1, 0.2],
                  qd=[0.1, 0, 0], tau=[0.5, 0, 0], omega=np.zeros(4))
    values[field] = data.draw(measurement_fields[field], label=field)
    keeper = StationKeeper(desc, layout=layout, target=np.zeros(6))
    with Quiet(capfd):
        try:
            m = Measurement(**values)
            v = keeper(m)
        except ThrustUnreachable as e:
            # without a thrust_limit the thesis' controller refuses a thrust no propeller gives (its
            # thruster and the thrust named): legal for an absurd measurement (a 1e6 rad/s yaw rate) only
            assert absurd(values[field]), f"{field}={values[field]!r}: {e}"
            return
        except (ValueError, TypeError) as e:
            assert_names(e, field)
            return
        finite(v)


# -- env actions ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def envs():
    out = {}
    for name in env.TASKS:
        e = env.load(name, task_kwargs={"random": 0})
        e.reset()
        out[name] = e
    return out


def actions(spec):
    n = spec.shape[0]
    inside = st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n).map(
        lambda u: spec.minimum + np.asarray(u) * (spec.maximum - spec.minimum))
    return st.one_of(inside, inside.map(list), vectors(n, bound=float(np.max(spec.maximum)) * 2),
                     st.lists(st.sampled_from(HUGE), min_size=n, max_size=n))


@pytest.mark.parametrize("task", env.TASKS)
@given(data=st.data())
def test_env_actions(envs, task, data, capfd):
    e = envs[task]
    a = data.draw(actions(e.action_spec()), label="action")
    with Quiet(capfd):
        try:
            ts = e.step(a)
        except (ValueError, TypeError) as err:
            assert_names(err, "action")
            return
        spec = e.action_spec()
        arr = np.asarray(a, dtype=float)
        assert arr.shape == spec.shape and np.all(arr >= spec.minimum) and np.all(arr <= spec.maximum), \
            f"action {a!r} outside the spec accepted"
        finite(*ts.observation.values())
        if not ts.first():   # after an episode's last step dm_control's step() restarts (no reward)
            finite(ts.reward)
            assert 0.0 <= ts.reward <= 1.0


ENV_OPTIONS = {
    "time_limit": st.one_of(st.floats(0.02, 0.1), st.sampled_from((0.0, -1.0, math.nan, "1", None))),
    "control_timestep": st.one_of(st.floats(0.001, 0.02), st.sampled_from((0.0, -0.01, math.nan, "0.01"))),
    "n_sub_steps": st.one_of(st.integers(1, 20), st.sampled_from((0, -1, 2.5, "10"))),
}
TASK_OPTIONS = {
    "random": st.one_of(st.integers(0, 2**31), st.sampled_from((-1, 2.5, "seed"))),
    "random_current": st.one_of(st.floats(0.0, 0.5), st.sampled_from(("0.3", -0.2, math.nan, [0.1, 0.2]))),
    "integrator": st.sampled_from(("rk4", "euler", "implicitfast", "bogus", 3)),
}


@given(kind=st.sampled_from(("environment", "task")), data=st.data())
def test_env_options(kind, data, capfd):
    options = ENV_OPTIONS if kind == "environment" else TASK_OPTIONS
    option = data.draw(st.sampled_from(sorted(options)), label="option")
    x = data.draw(options[option], label=option)
    kwargs = {"task_kwargs": {"random": 1}, "environment_kwargs": {}}
    kwargs["environment_kwargs" if kind == "environment" else "task_kwargs"][option] = x
    with Quiet(capfd):
        try:
            with warnings.catch_warnings():   # integrator="euler" over urvm.xml's RK4 is said
                warnings.simplefilter("ignore", MJCFOptionOverridden)
                e = env.load("station_keeping", **kwargs)
            ts = e.reset()
            steps = 0
            while not ts.last() and steps < 12:
                ts = e.step(np.zeros(e.action_spec().shape))
                steps += 1
        except (ValueError, TypeError) as err:
            assert_names(err, *SPELLINGS.get(option, (option,)))
            return
        if option == "time_limit" and x is not None:
            assert isinstance(x, float) and x > 0 and math.isfinite(x), f"time_limit={x!r} accepted"
            assert ts.last(), f"time_limit={x} s: no episode end after {steps} control steps"
        if option in ("control_timestep", "n_sub_steps"):
            assert not isinstance(x, str) and x > 0 and math.isfinite(x) and (option != "n_sub_steps"
                                                                                or int(x) == x), \
                f"{option}={x!r} accepted"
        if option == "random_current":
            assert isinstance(x, float) and 0 <= x and math.isfinite(x), f"random_current={x!r} accepted"
        finite(*ts.observation.values())


def test_plant_measurement_round_trip(desc, layout, capfd):
    """The keeper on a real plant's measurement (the path the env and experiments use) is finite."""
    p = Plant(thrusters=True)
    p.set_state(nu=[0.1, 0.05, 0, 0, 0, 0.1], qd=[0.5, 0.1, 0.0])
    keeper = StationKeeper(desc, layout=layout)
    with Quiet(capfd):
        for _ in range(20):
            v = keeper(Measurement.from_plant(p))
            finite(v)
            p.step(voltage=v, n=5)
    finite(p.state.eta, p.state.nu)
