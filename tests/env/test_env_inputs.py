"""Env inputs refused with their name and env copies that work
independently: complex or string actions, a string random_current, time_limit <= 0 or NaN,
n_sub_steps = 0, a pilot returning the wrong number of torques; deepcopy / pickle / copy()."""
import copy
import pickle

import numpy as np
import pytest

from urvm_mj import env

ACTION = np.array([3.0, -2.0, 1.0, 0.5])


@pytest.mark.parametrize("bad, words", [
    ([1j, 0, 0, 0], "action must be real numbers .*complex128"),
    (np.array([1 + 2j, 0, 0, 0]), "action must be real numbers .*complex128"),
    (["1", "0", "0", "0"], "action must be real numbers"),
])
def test_complex_or_string_actions_are_refused_not_truncated(bad, words):
    e = env.load("station_keeping", task_kwargs={"random": 0})
    e.reset()
    state = e.physics.get_state().copy()
    with pytest.raises(ValueError, match=words):
        e.step(bad)
    assert np.array_equal(e.physics.get_state(), state)


@pytest.mark.parametrize("value, words", [("0.3", "random_current must be a real number, got str '0.3'"),
                                          (float("nan"), "random_current must be finite"),
                                          (-0.1, "random_current must be >= 0")])
def test_random_current_is_a_speed(value, words):
    with pytest.raises(ValueError, match=words):
        env.load("station_keeping", task_kwargs={"random_current": value})


@pytest.mark.parametrize("kw, words", [
    ({"time_limit": -1}, "time_limit must be a duration > 0 s .*got -1"),
    ({"time_limit": 0}, "time_limit must be a duration > 0 s .*got 0"),
    ({"time_limit": float("nan")}, "time_limit must be a duration > 0 s .*got nan"),
    ({"time_limit": "10"}, "time_limit must be a duration > 0 s .*got '10'"),
    ({"n_sub_steps": 0}, "n_sub_steps must be >= 1, got 0"),
    ({"n_sub_steps": 2.5}, "n_sub_steps must be a whole number"),
    ({"control_timestep": 0.0}, "control_timestep must be > 0"),
])
def test_environment_kwargs_are_checked(kw, words):
    for task in env.TASKS:
        with pytest.raises(ValueError, match=f"{task}: {words}"):
            env.load(task, environment_kwargs=kw)


def test_no_time_limit_is_still_allowed():
    e = env.load("station_keeping", environment_kwargs={"time_limit": float("inf")})
    e.reset()
    assert not e.step(ACTION).last()


def test_a_pilot_returning_two_torques_is_named():
    e = env.load("station_keeping", task_kwargs={"pilot": lambda t: [1.0, 2.0]})
    with pytest.raises(ValueError, match=r"the pilot's joint torques .*\(t=0\) must have 3 entries, got 2"):
        e.reset()


def _run(e, n=3, action=ACTION):
    return [e.step(action) for _ in range(n)]


def _same(a, b):
    return all(x.reward == y.reward and all(np.array_equal(x.observation[k], y.observation[k])
                                            for k in x.observation) for x, y in zip(a, b))


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
@pytest.mark.parametrize("task, kw", [("station_keeping", {"pilot": "random", "random_current": 0.4}),
                                      ("station_keeping_wrench", {}), ("reach", {"random_current": 0.2})])
def test_copied_environments_run_independently_and_identically(how, task, kw):
    e = env.load(task, task_kwargs={"random": 3, **kw})
    action = np.linspace(-1.0, 1.0, e.action_spec().shape[0])
    e.reset()
    _run(e, action=action)
    c = copy.deepcopy(e) if how == "deepcopy" else pickle.loads(pickle.dumps(e))
    assert c.physics.plant is not e.physics.plant and c.physics.plant.data is not e.physics.plant.data
    t = e.physics.time()
    a = _run(c, 4, action)
    assert e.physics.time() == t               # stepping the copy leaves the original alone
    assert _same(a, _run(e, 4, action))        # and the original then does exactly the same


def test_physics_copy_is_an_independent_plant():
    e = env.load("station_keeping", task_kwargs={"random": 1})
    e.reset()
    _run(e)
    for ph in (e.physics.copy(), e.physics.copy(share_model=True), copy.copy(e.physics)):
        assert ph.plant is not e.physics.plant
        assert np.array_equal(ph.get_state(), e.physics.get_state())
        ph.step(7)
        assert ph.time() > e.physics.time()
    ref = e.physics.copy()
    ref.step(7)
    e.physics.step(7)
    assert np.array_equal(ref.get_state(), e.physics.get_state())   # bit-identical from the copied state


def test_set_control_refuses_complex_values():
    ph = env.URVMPhysics()
    with pytest.raises(ValueError, match="set_control: actuator values must be real numbers, got complex128"):
        ph.set_control(np.full(ph.model.nu, 1 + 1j))
