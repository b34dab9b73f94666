"""URVMPhysics: an episode through the environment is bit-identical to the same inputs stepped
through the Plant directly, so the hydrodynamics and thrusters act at every physics substep."""
import mujoco
import numpy as np
import pytest
from dm_control.rl import control
from native_build import require_native

import urvm_mj
from urvm_mj import env
from urvm_mj.env.physics import URVMPhysics
from urvm_mj.hydro import Constant
from urvm_mj.plant.threads import ConcurrentUse, held_by_another_thread
from urvm_mj.scenarios import SinusoidTorque

N_STEPS = 8   # control steps of 10 ms


@pytest.fixture(params=["python", "native"])
def backend(request):
    if request.param == "native":
        require_native()   # skip without a native build (fail under CI)
    return request.param


def _actions(spec, seed, n=N_STEPS):
    rng = np.random.RandomState(seed)
    return [rng.uniform(spec.minimum, spec.maximum) for _ in range(n)]


def _plant_vector(plant):
    d = plant.data
    return np.concatenate(([d.time], d.qpos, d.qvel, d.act))


def test_station_keeping_episode_equals_plant_stepped_directly(backend):
    current = (0.2, -0.1, 0.0)
    pilot = SinusoidTorque(amplitude=(2.5, 1.0, 0.5), frequency=(3.0, 2.0, 1.0))  # varies within a step
    e = env.load("station_keeping", task_kwargs={"random": 1, "current": current, "pilot": pilot,
                                                 "plant": urvm_mj.Plant(backend=backend)})
    assert e.physics.plant.backend == backend
    n_sub = int(round(e.control_timestep() / e.physics.timestep()))
    assert n_sub == 10 and e.physics.timestep() == 0.001
    actions = _actions(e.action_spec(), 7)

    ts = e.reset()
    env_states = [_plant_vector(e.physics.plant)]
    obs = [ts.observation]
    for a in actions:
        ts = e.step(a)
        env_states.append(_plant_vector(e.physics.plant))
        obs.append(ts.observation)

    p = urvm_mj.Plant(current=Constant(current), backend=backend)
    ref = [_plant_vector(p)]
    for a in actions:
        for _ in range(n_sub):
            p.step(tau=pilot(p.time), voltage=a)   # the pilot's torque at every substep
        ref.append(_plant_vector(p))
        s = p.state
        o = obs[len(ref) - 1]
        assert np.array_equal(o["position"], s.eta[:3])
        # the env observes through urvm_env.c (libm's atan2), Plant.state through numpy: a few ulps
        np.testing.assert_allclose(o["euler"], s.eta[3:], rtol=0, atol=4 * np.finfo(float).eps)
        assert np.array_equal(o["body_velocity"], s.nu) and np.array_equal(o["propeller_rates"], s.omega)
        assert np.array_equal(o["joint_positions"], s.q) and np.array_equal(o["joint_velocities"], s.qd)
    for k, (a, b) in enumerate(zip(env_states, ref)):
        assert np.array_equal(a, b), f"control step {k}: max |diff| {np.max(np.abs(a - b))}"
    assert np.any(ref[-1] != ref[0])   # something moved (the comparison is not vacuous)


def test_reach_episode_equals_plant_stepped_directly_with_euler(backend):
    plant = urvm_mj.Plant(integrator="euler", backend=backend)
    e = env.load("reach", task_kwargs={"random": 3, "plant": plant})
    actions = _actions(e.action_spec(), 11)
    e.reset()
    for a in actions:
        e.step(a)
    p = urvm_mj.Plant(integrator="euler", backend=backend)
    for a in actions:
        for _ in range(10):
            p.step(tau=a[:3], voltage=a[3:])
    assert np.array_equal(_plant_vector(e.physics.plant), _plant_vector(p))


def test_named_access_and_set_control():
    ph = env.URVMPhysics()
    assert ph.named.data.qpos["vehicle"].shape == (7,)
    assert ph.named.data.qpos["vehicle"][3] == 1.0
    ph.set_control([2.5, 0.0, 0.0, 10.0, 10.0, 0.0, 0.0])   # MJCF actuator order: tau1..3, thrusters
    ph.step(3)
    p = urvm_mj.Plant()
    p.step(tau=[2.5, 0, 0], voltage=[10, 10, 0, 0], n=3)
    assert np.array_equal(ph.data.qpos, p.data.qpos) and np.array_equal(ph.data.act, p.data.act)
    assert ph.named.data.act["surge_port"] == p.state.omega[0] > 0
    assert ph.named.data.ctrl["sway_fwd"] == 0.0 and ph.named.data.ctrl["surge_stbd"] == 10.0
    with pytest.raises(ValueError, match="7 actuator values"):
        ph.set_control([1.0, 2.0])


def test_end_effector_is_current_after_step():
    ph = env.URVMPhysics()
    ph.set_inputs(tau=[2.5, 0, 0])
    ph.step(50)
    d = mujoco.MjData(ph.plant.model)
    d.qpos[:] = ph.data.qpos
    mujoco.mj_kinematics(ph.plant.model, d)
    np.testing.assert_array_equal(ph.end_effector(), d.site_xpos[ph.plant.hydro.end_effector_site_id])


def test_divergence_is_a_physics_error():
    ph = env.URVMPhysics()
    ph.plant.set_state(nu=[0, 0, 0, 0, 0, 1e150])
    ph.set_inputs(voltage=[24.0] * 4)
    with pytest.raises(control.PhysicsError, match="diverged"):
        ph.step(10)


def test_reset_restores_reference_state():
    ph = env.URVMPhysics()
    ph.set_inputs(tau=[1, 1, 1], voltage=[5, 5, 5, 5])
    ph.step(5)
    with ph.reset_context():
        pass
    fresh = urvm_mj.Plant()
    assert np.array_equal(_plant_vector(ph.plant), _plant_vector(fresh))
    # ph.copy() used to be refused; it now gives an independent copy (tests/env/test_env_inputs.py)


@pytest.mark.parametrize("compiled", [False, True])
def test_an_env_physics_refuses_to_step_a_plant_another_thread_is_using(compiled):
    """The env's physics steps its Plant (the compiled loop or Plant.step): while another thread is
    inside a call on that Plant, step and forward raise ConcurrentUse naming it; nothing moves."""
    if compiled:
        require_native()
    ph = URVMPhysics(urvm_mj.Plant(), loop="native" if compiled else "python")
    if compiled:
        ph.set_compiled_inputs([0.2, 0.0, 0.1], voltage=[5.0, 4.0, 0.0, 1.0])
    else:
        ph.set_inputs(tau=[0.2, 0.0, 0.1], voltage=[5.0, 4.0, 0.0, 1.0])
    ph.step(5)
    before = _plant_vector(ph.plant)
    with held_by_another_thread(ph.plant.guard):
        with pytest.raises(ConcurrentUse, match=r"^Plant: called from thread"):
            ph.step(5)
        with pytest.raises(ConcurrentUse, match=r"^Plant: called from thread"):
            ph.forward()
    assert np.array_equal(_plant_vector(ph.plant), before)
    ph.step(5)
    assert ph.plant.time == pytest.approx(0.01)
