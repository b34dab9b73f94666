"""mujoco.rollout over the plugin: thread-count independence and agreement with Plant.step."""
import mujoco
import numpy as np
import pytest
from mujoco import rollout

from urvm_mj import Plant
from urvm_mj.batch import initial_states, run_batch, with_annotation
from urvm_mj.hydro import Constant, Pulse, Step

from native_helpers import requires_native

pytestmark = requires_native

CURRENTS = [Constant((0.4, 0.0, 0.0)), Step((0.0, 0.5, 0.1), start=0.05, ramp=0.1),
            Pulse((1.0, 1.0, 0.0), duration=0.2, start=0.02, ramp=0.02), None]


def test_rollout_one_and_two_threads_are_bit_identical():
    p = Plant(integrator="rk4")
    init = initial_states([p], currents=CURRENTS, wrenches=[None, [0, 0, 5, 0, 0, 1], None, [3, 0, 0, 0, 0, 0]])
    ctrl = np.zeros((len(CURRENTS), 150, p.model.nu))
    ctrl[:, :, p._thr_act] = np.linspace(-8, 8, len(CURRENTS) * p.n_thrusters).reshape(len(CURRENTS), 1, -1)
    one, _ = rollout.rollout(p.model, [mujoco.MjData(p.model)], init, ctrl)
    two, _ = rollout.rollout(p.model, [mujoco.MjData(p.model) for _ in range(2)], init, ctrl)
    assert np.all(np.isfinite(one))
    assert np.array_equal(one, two)
    # the cases really differ (the current and wrench travel in the plugin state of each case)
    assert len({one[k, -1, 1:4].tobytes() for k in range(len(CURRENTS))}) == len(CURRENTS)


def test_batch_case_equals_the_same_plant_stepped_in_python():
    p = Plant(integrator="rk4")
    res = run_batch(p, 200, currents=CURRENTS[:3], wrenches=[[1, 2, 3, 0.1, 0.2, 0.3]] * 3,
                    tau=[1.0, -0.5, 0.2], voltage=[5, 5, 1, -1], n_threads=2)
    for k, c in enumerate(CURRENTS[:3]):
        q = Plant(integrator="rk4", current=c)
        q.step(tau=[1.0, -0.5, 0.2], voltage=[5, 5, 1, -1], wrench=[1, 2, 3, 0.1, 0.2, 0.3], n=200)
        s = q.state
        # MuJoCo's own state bit for bit (same engine, same plugin, same inputs)
        full = np.empty(mujoco.mj_stateSize(q.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(q.model, q.data, full, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        assert np.array_equal(res.raw[k, -1], full)
        # and the Fossen-order unpacking
        np.testing.assert_allclose(res.eta[k, -1], s.eta, atol=1e-14)
        np.testing.assert_allclose(res.nu[k, -1], s.nu, atol=1e-14)
        np.testing.assert_array_equal(res.q[k, -1], s.q)
        np.testing.assert_array_equal(res.omega[k, -1], s.omega)


def test_parameter_error_set_runs_and_orders_as_physics_says():
    """Surge from rest under a constant 10 N push, with 0.5x, 1x and 2x the vehicle's added mass:
    after 50 ms (drag still negligible) u ~ F t / (m + X_udot + arm), slower the heavier."""
    from urvm_mj.plant.model_io import load_spec
    spec, _ = load_spec(None)
    base = np.array(spec.numeric("urvm:vehicle:added_mass").data)
    scales = (0.5, 1.0, 2.0)
    plants = [Plant(with_annotation(None, "urvm:vehicle:added_mass", base * s), thrusters=False) for s in scales]
    res = run_batch(plants, 50, wrenches=[[10.0, 0, 0, 0, 0, 0]] * 3, n_threads=2)
    u = res.nu[:, -1, 0]
    assert u[0] > u[1] > u[2] > 0
    arm = 3.0 + 3 * 0.1078   # the links' mass and transverse added mass ride along in surge (approx.)
    for s, uk in zip(scales, u):
        assert uk == pytest.approx(10.0 * 0.05 / (32.0 + s * base[0] + arm), rel=0.05)


def test_batch_refuses_python_backend_and_python_currents():
    with pytest.raises(ValueError, match="native-backend"):
        run_batch(Plant(backend="python"), 10)
    p = Plant(current=lambda t: (np.zeros(3), np.zeros(3)))
    with pytest.raises(ValueError, match="Python function"):
        run_batch(p, 10)
    with pytest.raises(ValueError, match="tau must be"):
        run_batch(Plant(), 10, tau=[1.0, 2.0])


def test_batch_from_given_states_leaves_the_plant_alone():
    from urvm_mj import State
    p = Plant(integrator="euler")
    before = p.state
    states = [State(eta=[0, 0, 0, 0, 0, 0.3 * k], nu=[0.2 * k, 0, 0, 0, 0, 0.1], q=[0.1, 0.2, 0.3],
                    qd=[0, 0, 0], omega=[10, 10, 0, 0], ua=[0, 0, 0, 0]) for k in range(3)]
    res = run_batch(p, 100, states=states, voltage=[3, 3, 0, 0], n_threads=2)
    np.testing.assert_array_equal(p.state.eta, before.eta)
    for k, s0 in enumerate(states):
        q = Plant(integrator="euler")
        q.set_state(s0)
        s = q.step(voltage=[3, 3, 0, 0], n=100)
        np.testing.assert_allclose(res.eta[k, -1], s.eta, atol=1e-13)
        np.testing.assert_allclose(res.nu[k, -1], s.nu, atol=1e-13)
