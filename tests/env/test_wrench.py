"""station_keeping_wrench: the driver of urvm_mj.control at every substep, the action box
delivered by the thrusters, and the sliding-mode baseline against doing nothing."""
import numpy as np
import pytest

import urvm_mj
from urvm_mj import control, env, model
from urvm_mj.env import baselines
from urvm_mj.scenarios import THESIS_TORQUES


def test_episode_equals_plant_with_driver_stepped_directly():
    e = env.load("station_keeping_wrench", task_kwargs={"random": 0})
    spec = e.action_spec()
    rng = np.random.RandomState(3)
    actions = [rng.uniform(spec.minimum, spec.maximum) for _ in range(6)]
    e.reset()
    for a in actions:
        e.step(a)

    p = urvm_mj.Plant()
    driver = control.ThrusterDriver(model.URVM.thesis().estimated(), allocation="even",
                                    voltage_limit=env.VOLTAGE_LIMIT)
    for a in actions:
        w = np.zeros(6)
        w[[0, 1, 5]] = a
        for _ in range(10):
            s = p.state
            u0 = driver.shroud_speeds(s.nu, s.rotation)
            p.step(tau=THESIS_TORQUES(s.t), voltage=driver(w, s.omega, s.t, u0=u0))
    d1, d2 = e.physics.plant.data, p.data
    assert d1.time == d2.time
    for field in ("qpos", "qvel", "act"):
        np.testing.assert_array_equal(getattr(d1, field), getattr(d2, field))


@pytest.mark.slow
def test_corners_of_the_action_box_are_delivered():
    """Vehicle welded (u0 = 0, the bounds' premise): after 0.4 s the thrusters deliver a corner
    wrench of the spec to 1e-3 without exceeding the voltage limit."""
    e = env.load("station_keeping_wrench",
                 task_kwargs={"random": 0, "pilot": "none", "plant": urvm_mj.Plant(fixed_base=True)},
                 environment_kwargs={"time_limit": 0.4})
    spec = e.action_spec()
    np.testing.assert_allclose(spec.maximum[[0, 1]], env.steady_thrust(urvm_mj.thrusters.HealeyParams(),
                                                                        998.0, env.VOLTAGE_LIMIT))
    corner = np.r_[spec.maximum[0], -spec.maximum[1], spec.maximum[2]]
    ts = e.reset()
    while not ts.last():
        ts = e.step(corner)
    p = e.physics.plant
    np.testing.assert_allclose((p.thruster_map() @ p.thrust())[[0, 1, 5]], corner, rtol=1e-3)
    assert np.all(np.abs(p.data.ctrl) <= env.VOLTAGE_LIMIT)


@pytest.mark.slow
def test_smc_baseline_holds_station_and_zero_action_does_not():
    kw = {"time_limit": 1.0}
    smc = baselines.average_return("smc", episodes=1, environment_kwargs=kw)
    zero = baselines.average_return("zero", episodes=1, environment_kwargs=kw)
    assert smc["steps_per_episode"] == zero["steps_per_episode"] == 100
    assert smc["mean_reward_per_step"] > 0.99
    assert zero["mean_reward_per_step"] < 0.5
