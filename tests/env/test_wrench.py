"""station_keeping_wrench: the driver of urvm_mj.control at every substep, the action box
delivered by the thrusters, and the sliding-mode baseline against doing nothing."""
import numpy as np
import pytest
from native_build import require_native

import urvm_mj
from urvm_mj import control, env, model
from urvm_mj.env import baselines
from urvm_mj.scenarios import THESIS_TORQUES


def test_episode_equals_plant_with_driver_stepped_directly():
    """The Python loop (the readable reference): the Python driver at every substep, bit for bit."""
    e = env.load("station_keeping_wrench", task_kwargs={"random": 0, "loop": "python"})
    spec = e.action_spec()
    rng = np.random.RandomState(3)
    actions = [rng.uniform(spec.minimum, spec.maximum) for _ in range(6)]
    e.reset()
    assert not e.task._compiled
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


def test_compiled_driver_voltages_equal_the_python_driver():
    """The compiled path's driver (inside the C loop) against the task's Python path
    (``ThrusterDriver`` with u0 from the measured nu and attitude), one substep per env step, 1000
    random wrench demands with a random pilot and current: in lock-step on the compiled run's
    states, every substep's voltages agree to 1e-12 V (the limit of 24 V is reached); the whole
    Python-path episode stays within 1e-12 relative of the compiled one."""
    require_native()
    kw = {"random": 4, "pilot": "random", "random_current": 0.4}
    ek = {"n_sub_steps": 1, "time_limit": 1.0}
    es = [env.load("station_keeping_wrench", task_kwargs={**kw, "loop": loop}, environment_kwargs=ek)
          for loop in ("native", "python")]
    drv = control.ThrusterDriver(model.URVM.thesis().estimated(), allocation="even",
                                 voltage_limit=env.VOLTAGE_LIMIT, period=0.001)
    spec = es[0].action_spec()
    rng = np.random.RandomState(5)
    for e in es:
        e.reset()
    assert [e.task._compiled for e in es] == [True, False]
    ph = es[0].physics
    thr = ph.plant.thruster_actuator_ids
    v_c, v_py, s_c, s_py = [], [], [], []
    for _ in range(1000):
        a = rng.uniform(spec.minimum, spec.maximum)
        w = np.zeros(6)
        w[[0, 1, 5]] = a
        s = ph.plant.state           # what the driver measures before the substep
        v_py.append(drv(w, s.omega, s.t, u0=drv.shroud_speeds(s.nu, ph.vehicle_rotation())))
        for e, out in zip(es, (s_c, s_py)):
            e.step(a)
            d = e.physics.data
            out.append(np.concatenate(([d.time], d.qpos, d.qvel, d.act)))
        v_c.append(ph.data.ctrl[thr].copy())
    v_c, v_py = np.array(v_c), np.array(v_py)
    assert np.max(np.abs(v_py)) == env.VOLTAGE_LIMIT and np.ptp(v_py) > env.VOLTAGE_LIMIT
    np.testing.assert_allclose(v_c, v_py, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(s_py), np.array(s_c), rtol=1e-12, atol=1e-15)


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
