"""The env's compiled path (URVMPhysics.set_compiled_inputs, the C closed loop for the substeps):
taken when it can be, the Python path otherwise; the same steps as the Python path; copies that
never share a loop or a driver; errors as the Python path raises them; the elementwise
observation formulas against the matrix ones."""
import copy
import pickle

import numpy as np
import pytest
from dm_control.rl import control
from native_build import require_native

import urvm_mj
from urvm_mj import env
from urvm_mj.control import pose_error_body
from urvm_mj.env import tasks
from urvm_mj.loop import Drive
from urvm_mj.scenarios import SinusoidTorque
from urvm_mj.state import euler_to_rotation, quat_to_rotation


@pytest.fixture(autouse=True)
def _native():
    require_native()


def _vector(e):
    d = e.physics.plant.data
    return np.concatenate(([d.time], d.qpos, d.qvel, d.act, d.ctrl, d.qfrc_applied))


@pytest.mark.parametrize("pilot", ["random", "thesis", "none"])
def test_compiled_station_keeping_is_the_python_path_bit_for_bit(pilot):
    """Held voltages, the pilot evaluated in C at every substep: every state, observation and
    reward of an episode equal to the Python path's (the pilot called per substep)."""
    kw = {"random": 3, "pilot": pilot, "random_current": 0.4}
    es = [env.load("station_keeping", task_kwargs={**kw, "loop": loop},
                   environment_kwargs={"time_limit": 0.5}) for loop in ("python", None)]
    ts = [e.reset() for e in es]
    assert [e.task._compiled for e in es] == [False, True]
    spec = es[0].action_spec()
    rng = np.random.RandomState(4)
    while not ts[0].last():
        a = rng.uniform(spec.minimum, spec.maximum)
        ts = [e.step(a) for e in es]
        assert ts[0].reward == ts[1].reward
        for k in ts[0].observation:
            assert np.array_equal(ts[0].observation[k], ts[1].observation[k]), k
        assert np.array_equal(_vector(es[0]), _vector(es[1]))
    assert ts[1].last() and es[1].physics.time() == pytest.approx(0.5)


def test_a_user_callable_pilot_takes_the_python_path_and_loop_native_refuses_it():
    pilot = lambda t: np.array([np.sin(t), 0.0, 0.0])    # noqa: E731
    e = env.load("station_keeping", task_kwargs={"pilot": pilot})
    e.reset()
    assert not e.task._compiled
    assert "user callable" in e.physics.compiled_reason(pilot)
    e.step(np.zeros(4))
    with pytest.raises(ValueError, match="loop='native'.*user callable"):
        env.load("station_keeping", task_kwargs={"pilot": pilot, "loop": "native"}).reset()
    with pytest.raises(ValueError, match="loop must be None, 'native' or 'python'"):
        env.URVMPhysics(loop="fast")


def test_python_backend_plant_takes_the_python_path():
    e = env.load("station_keeping", task_kwargs={"plant": urvm_mj.Plant(backend="python")})
    e.reset()
    assert not e.task._compiled and "backend" in e.physics.compiled_reason(None)


def test_pilot_torque_observation_is_the_pilot_at_the_time():
    pilot = SinusoidTorque(amplitude=(2.0, 1.0, 0.5), frequency=(1.3, 0.7, 2.1), phase=(0.1, 0.2, 0.3))
    e = env.load("station_keeping", task_kwargs={"pilot": pilot})
    e.reset()
    assert e.task._compiled
    for _ in range(7):
        ts = e.step(np.zeros(4))
        assert np.array_equal(ts.observation["pilot_torque"], pilot(e.physics.time()))


def test_the_plant_keeps_the_inputs_its_last_step_held():
    """After a compiled step the Plant's inputs are those of its last substep (what
    hydro_wrenches and copies read), as after Plant.step."""
    pilot = SinusoidTorque(amplitude=(2.0, 0.0, 0.0), frequency=(3.0, 0.0, 0.0))
    e = env.load("station_keeping", task_kwargs={"pilot": pilot})
    e.reset()
    v = np.array([5.0, -3.0, 2.0, 1.0])
    e.step(v)
    p = e.physics.plant
    tau, volts, wrench = p._inputs
    np.testing.assert_array_equal(tau, pilot(p.time - p.timestep))
    np.testing.assert_array_equal(volts, v)
    np.testing.assert_array_equal(wrench, np.zeros(6))
    ref = urvm_mj.Plant()
    for _ in range(10):
        ref.step(tau=pilot(ref.time), voltage=v)
    for body, terms in ref.hydro_wrenches().items():
        for k, w in terms.items():
            np.testing.assert_array_equal(p.hydro_wrenches()[body][k], w)


def test_physics_copies_of_the_wrench_task_own_their_loop_and_driver():
    e = env.load("station_keeping_wrench", task_kwargs={"random": 2, "pilot": "random"})
    e.reset()
    a = np.array([3.0, -2.0, 0.5])
    for _ in range(3):
        e.step(a)
    ph = e.physics
    for c in (ph.copy(), copy.deepcopy(ph), pickle.loads(pickle.dumps(ph))):
        assert c._loop is None or c._loop is not ph._loop
        drive, mine = c._compiled[2], ph._compiled[2]
        assert drive is not mine and drive.compiled().handle.value != mine.compiled().handle.value
        np.testing.assert_array_equal(drive.compiled().state(), mine.compiled().state())
        c.step(20)
        assert c._loop.L.d == c.plant.data._address != ph.plant.data._address
    ref = ph.copy()
    ref.step(30)
    ph.step(30)
    assert np.array_equal(ref.get_state(), ph.get_state())   # the copy's driver state was the original's


def test_reset_and_new_pilots_rebuild_the_loop_lazily():
    e = env.load("station_keeping", task_kwargs={"random": 0, "pilot": "random"})
    e.reset()
    e.step(np.zeros(4))
    first = e.physics._loop
    e.step(np.zeros(4))
    assert e.physics._loop is first                  # one loop per episode's pilot
    e.reset()
    e.step(np.zeros(4))
    assert e.physics._loop is not first              # the new episode's pilot


def test_a_diverging_compiled_step_is_a_physics_error_with_the_plant_before_it():
    e = env.load("station_keeping", task_kwargs={"random": 0})
    e.reset()
    e.physics.plant.set_state(nu=[0, 0, 0, 0, 0, 1e150])
    with pytest.raises(control.PhysicsError, match="diverged"):
        e.step(np.full(4, 24.0))
    assert e.physics.time() == 0.0 and np.all(np.isfinite(e.physics.data.qpos))


def test_set_compiled_inputs_checks():
    ph = env.URVMPhysics()
    with pytest.raises(ValueError, match="voltage must be 4 finite"):
        ph.set_compiled_inputs(None, voltage=[1.0, 2.0])
    with pytest.raises(ValueError, match="voltage must be 4 finite"):
        ph.set_compiled_inputs(None, voltage=[np.nan, 0.0, 0.0, 0.0])
    d = Drive(urvm_mj.model.URVM.thesis(), kind="wrench", hold=2)
    with pytest.raises(ValueError, match="hold=1"):
        ph.set_compiled_inputs(None, drive=d)
    with pytest.raises(ValueError, match="not both"):
        ph.set_compiled_inputs(None, voltage=np.zeros(4), drive=Drive(urvm_mj.model.URVM.thesis(),
                                                                      kind="wrench"))
    ph.set_compiled_inputs(None, voltage=np.full(4, 10.0))
    ph.step(5)
    p = urvm_mj.Plant()
    p.step(voltage=np.full(4, 10.0), n=5)
    assert np.array_equal(ph.plant.data.qpos, p.data.qpos) and np.array_equal(ph.plant.data.act, p.data.act)


def test_elementwise_pose_error_and_rotation_equal_the_matrix_formulas():
    rng = np.random.RandomState(9)
    for _ in range(200):
        eta = np.r_[rng.uniform(-3, 3, 3), rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, 1.5),
                    rng.uniform(-np.pi, np.pi)]
        eta0 = np.r_[rng.uniform(-3, 3, 3), rng.uniform(-np.pi, np.pi, 3)]
        np.testing.assert_allclose(tasks.pose_error(eta, eta0), pose_error_body(eta, eta0), rtol=1e-13,
                                   atol=1e-14)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        v = rng.uniform(-1, 1, 3)
        np.testing.assert_allclose(tasks.to_body(q, v), quat_to_rotation(q).T @ v, rtol=1e-13, atol=1e-15)
        assert euler_to_rotation(eta[3:]).shape == (3, 3)
    etas = rng.uniform(-1, 1, (5, 6))
    batch = tasks.pose_error(etas, etas[::-1])
    for i in range(5):
        assert np.array_equal(batch[i], tasks.pose_error(etas[i], etas[4 - i]))   # batch rows = singles
