"""mujoco.rollout over the plugin: thread-count independence and agreement with Plant.step."""
import signal
import subprocess
import sys
import time

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from native_helpers import requires_native

from urvm_mj import Plant, batch
from urvm_mj.batch import initial_states, run_batch, with_annotation
from urvm_mj.hydro import Constant, Pulse, Step

pytestmark = requires_native

CURRENTS = [Constant((0.4, 0.0, 0.0)), Step((0.0, 0.5, 0.1), start=0.05, ramp=0.1),
            Pulse((1.0, 1.0, 0.0), duration=0.2, start=0.02, ramp=0.02), None]


def test_rollout_one_and_two_threads_are_bit_identical():
    p = Plant(integrator="rk4")
    init = initial_states([p], currents=CURRENTS,
                          wrenches=[None, [0, 0, 5, 0, 0, 1], None, [3, 0, 0, 0, 0, 0]])
    ctrl = np.zeros((len(CURRENTS), 150, p.model.nu))
    volts = np.linspace(-8, 8, len(CURRENTS) * p.n_thrusters).reshape(len(CURRENTS), 1, -1)
    ctrl[:, :, p.thruster_actuator_ids] = volts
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
    plants = [Plant(with_annotation(None, "urvm:vehicle:added_mass", base * s), thrusters=False)
              for s in scales]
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


def test_a_diverging_case_raises_like_plant_step():
    """1e6 V makes Plant.step raise; run_batch must too, naming the case and time."""
    from urvm_mj import SimulationDiverged
    p = Plant()
    with pytest.raises(SimulationDiverged) as alone:
        Plant().step(voltage=[1e6] * 4, n=20)
    with pytest.raises(SimulationDiverged, match=r"run_batch case 1 of 2") as e:
        run_batch(p, 20, voltage=[[0, 0, 0, 0], [1e6] * 4], wrenches=[None, None], n_threads=1)
    assert np.all(np.isfinite(e.value.last_state.nu))
    assert e.value.t == pytest.approx(alone.value.t, abs=1e-12)
    from urvm_mj.plant.plant import STATE_BOUND
    assert np.all(np.abs(e.value.last_state.omega) <= STATE_BOUND)


def test_a_case_diverging_at_its_first_step_reports_its_initial_state():
    from urvm_mj import SimulationDiverged, State
    s = State(nu=[0, 0, 0, 1e154, 0, 0], q=np.zeros(3), qd=np.zeros(3), omega=np.zeros(4), ua=np.zeros(4))
    with pytest.raises(SimulationDiverged, match=r"case 0 of 1, step 1") as e:
        run_batch(Plant(thrusters=False, drag=False), 5, states=[s])
    assert e.value.last_state.nu[3] == 1e154 and e.value.last_state.t == 0.0


@pytest.mark.parametrize("call, match", [
    (lambda p: run_batch([], 10), r"plants is empty"),
    (lambda p: run_batch(p, 10, currents=[]), r"currents is empty"),
    (lambda p: run_batch(p, 10, currents=[Constant(), Constant()], wrenches=[[0] * 6] * 3),
     r"per-case lists differ in length.*'currents': 2.*'wrenches': 3"),
    (lambda p: run_batch([p, Plant(fixed_base=True)], 10), r"plants\[1\] has another model size"),
    (lambda p: run_batch(p, 2.7), r"n_steps must be a whole number"),
    (lambda p: run_batch(p, "10"), r"n_steps must be a whole number.*str"),
    (lambda p: run_batch(p, 0), r"n_steps must be >= 1"),
    (lambda p: run_batch(p, 10, n_threads=0), r"n_threads must be >= 1"),
    (lambda p: run_batch(p, 10, states=[{"eta": [0] * 6}]), r"states\[0\] must be a urvm_mj.State.*dict"),
    (lambda p: run_batch(p, 10, states={"eta": [0] * 6}), r"states must be a list"),
    (lambda p: run_batch(p, 10, wrenches=[[0, 0, 0]]), r"wrenches\[0\]: wrench must be 6"),
    (lambda p: run_batch(p, 10, voltage="5555"), r"voltage must be numbers, got str"),
    (lambda p: run_batch(p, 10, tau=[[1, 2, 3], [1, 2]]), r"tau must be .* numbers"),
    (lambda p: run_batch(p, 10, currents=[lambda t: (np.zeros(3), np.zeros(3))]),
     r"currents\[0\]: a batch current must be a Constant, Step or Pulse"),
    (lambda p: run_batch("plant", 10), r"plants\[0\] must be a urvm_mj.Plant"),
])
def test_bad_batches_are_refused_naming_the_argument(call, match):
    with pytest.raises(ValueError, match=match):
        call(Plant())


def test_a_current_subclass_is_not_a_batch_current():
    class Mine(Step):
        def __call__(self, t):
            return -super().__call__(t)[0], np.zeros(3)
    with pytest.raises(ValueError, match=r"currents\[0\]"):
        run_batch(Plant(), 5, currents=[Mine()])


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_low_batch_eta_nu_are_bit_identical_to_the_plant_stepped_alone(integrator):
    """README: bit for bit. The Fossen-order unpacking is Plant.state's own formula."""
    from urvm_mj import State
    states = [State(eta=[0.1 * k, 0, 0.2, 0.3 * k, 0.2 - 0.1 * k, 0.5 * k],
                    nu=[0.2 * k, -0.1, 0.05, 0.1, 0, 0.1], q=[0.1, 0.2, 0.3], qd=[0, 0.1, 0],
                    omega=[10, 10, 0, 0], ua=[0, 0, 0, 0]) for k in range(3)]
    res = run_batch(Plant(integrator=integrator), 120, states=states, voltage=[3, 3, 1, -1],
                    currents=CURRENTS[:3], n_threads=2)
    for k, s0 in enumerate(states):
        q = Plant(integrator=integrator, current=CURRENTS[k])
        q.set_state(s0)
        for j in range(120):
            s = q.step(voltage=[3, 3, 1, -1])
            if j in (0, 59, 119):
                np.testing.assert_array_equal(res.eta[k, j], s.eta)
                np.testing.assert_array_equal(res.nu[k, j], s.nu)
                np.testing.assert_array_equal(res.omega[k, j], s.omega)
                np.testing.assert_array_equal(res.qd[k, j], s.qd)
                assert res.t[k, j] == s.t


def _direct_rollout(p, init, control, n_steps, n_threads):
    """One mujoco.rollout call, as run_batch made it before it ran long batches in pieces."""
    raw, _ = rollout.rollout(p.model, [mujoco.MjData(p.model) for _ in range(n_threads)], init, control,
                             control_spec=batch.CONTROL_SPEC, nstep=n_steps)
    return raw


def test_a_batch_run_in_pieces_is_bit_identical_to_one_rollout():
    p = Plant(integrator="rk4")
    n = 300
    init = initial_states([p], currents=CURRENTS, wrenches=[None, [0, 0, 5, 0, 0, 1], None, None])
    control = np.zeros((len(CURRENTS), n, p.model.nu + p.model.nv))      # a voltage ramp per step
    control[:, :, p.thruster_actuator_ids] = np.linspace(-6, 6, n)[None, :, None] * [1, 1, 0.5, -0.5]
    control[:, :, p.model.nu + p.dof_adr] = [0.5, -0.2, 0.1]
    one = _direct_rollout(p, init, control, n, 2)
    assert np.all(np.isfinite(one)) and len({one[k, -1].tobytes() for k in range(len(CURRENTS))}) == 4
    for steps in (1, 7, 64, 299):
        pieces = batch._rollout(p.model, [mujoco.MjData(p.model) for _ in range(2)], init, control, n, steps)
        assert np.array_equal(pieces, one), steps
    # run_batch itself (it picks its pieces from the step time): the same bits, a constant input too
    ramp = control[:, :, p.thruster_actuator_ids]
    res = run_batch(p, n, currents=CURRENTS, wrenches=[None, [0, 0, 5, 0, 0, 1], None, None],
                    voltage=ramp, tau=[0.5, -0.2, 0.1], n_threads=2)
    assert np.array_equal(res.raw, one)


def test_batches_of_models_with_constraints_run_as_one_rollout():
    # the solver's warmstart, which a state row does not carry, matters only when constraints are active
    box = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="plane" size="5 5 .1"/><body pos="0 0 .3"><freejoint/>'
        '<geom type="box" size=".1 .1 .1"/></body></worldbody></mujoco>')
    assert not batch._constraint_free(box)
    assert batch._constraint_free(Plant().model)


def test_run_batch_never_starts_more_threads_than_cases(monkeypatch):
    seen = []
    real = batch._rollout

    def spy(models, datas, *a):
        seen.append(len(datas))
        return real(models, datas, *a)

    monkeypatch.setattr(batch, "_rollout", spy)
    p = Plant()
    run_batch(p, 5, n_threads=1000)
    run_batch(p, 5, currents=CURRENTS[:3], n_threads=1000)
    run_batch(p, 5, currents=CURRENTS[:3], n_threads=2)
    assert seen == [1, 3, 2]


@pytest.mark.parametrize("n_threads", [True, 2.0, "2", -3, 0])
def test_run_batch_refuses_a_bad_thread_count(n_threads):
    with pytest.raises(ValueError, match=r"run_batch: n_threads must be"):
        run_batch(Plant(), 5, n_threads=n_threads)


LONG_BATCH = """
import signal
import sys
signal.signal(signal.SIGINT, signal.default_int_handler)   # even if this runs in a background job
from urvm_mj import Plant
from urvm_mj.batch import run_batch
plant = Plant()
print("running", flush=True)
try:
    run_batch(plant, 2_000_000, voltage=[5, 5, 0, 0], n_threads=1)   # ~1 min on one core
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(0)
print("finished", flush=True)
sys.exit(1)
"""


def test_ctrl_c_stops_a_long_batch_long_before_it_would_end():
    proc = subprocess.Popen([sys.executable, "-c", LONG_BATCH], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "running", proc.stderr.read()
        time.sleep(1.0)               # inside the rollouts by now (the set-up takes milliseconds)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)    # a single rollout of the batch would take ~50 s or more
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and out.strip() == "interrupted", (out, err)
