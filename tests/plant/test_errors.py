"""Errors with their cause: what user code raises inside a step is raised from that step, as
itself, with nothing printed, and the plant is left at its state before the step. Both backends
(conftest), and the Plant's state and stepping checks (step counts, bounds, Euler round trips)."""
import copy
import gc
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import pytest

from urvm_mj import Plant, SimulationDiverged, State
from urvm_mj.hydro import Constant, Step
from urvm_mj.plant.plant import STATE_BOUND
from urvm_mj.state import euler_to_quat, euler_to_rotation, free_joint_to_fossen, rotation_to_euler

FULL = mujoco.mjtState.mjSTATE_INTEGRATION
U = dict(tau=[0.5, 0.2, -0.3], voltage=[5.0, 5.0, 1.0, -1.0])


def full_state(p):
    s = np.empty(mujoco.mj_stateSize(p.model, FULL))
    mujoco.mj_getState(p.model, p.data, s, FULL)
    return s


def calm(t):
    return np.array([0.2, 0.0, 0.0]), np.zeros(3)


def raising_after(t_fail, exc=ZeroDivisionError, once=False):
    """A current raising ``exc`` at t > t_fail (every time, or only the first time)."""
    raised = []

    def current(t):
        if t > t_fail and not (once and raised):
            raised.append(t)
            raise exc("boom")
        return calm(t)
    return current


def test_zero_division_in_a_current_in_a_fresh_process(tmp_path, plant_backend):
    script = tmp_path / "s.py"
    script.write_text(textwrap.dedent("""
        import numpy as np
        from urvm_mj import Plant
        def current(t):
            if t > 0.0105:
                return 1 / 0
            return np.zeros(3), np.zeros(3)
        p = Plant(current=current)
        p.step(n=10)
        try:
            p.step(n=5)
        except ZeroDivisionError as e:
            print("ZeroDivisionError", round(p.time, 12), any("at t = 0.0105" in n for n in e.__notes__))
    """))
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""            # no "Exception ignored on calling ctypes callback function"
    assert r.stdout.split() == ["ZeroDivisionError", "0.01", "True"]


@pytest.mark.parametrize("integrator, t_fail", [("rk4", 0.0104), ("rk4", 0.0109), ("euler", 0.0099)])
def test_the_failed_step_is_undone(integrator, t_fail):
    """The step from t = 0.010 fails (at its RK4 stage t + h/2 or t + h, or Euler's t): the plant is
    back at t = 0.010, with qpos, qvel, act, plugin state and warm start as they were, and the
    derived quantities (qacc, ...) evaluated at that state."""
    p = Plant(integrator=integrator, current=raising_after(t_fail, once=True))
    p.step(**U, n=10)
    before = full_state(p)
    with pytest.raises(ZeroDivisionError) as e:
        p.step(**U, n=3)
    assert p.time == pytest.approx(0.010, abs=1e-15)
    np.testing.assert_array_equal(full_state(p), before)
    fresh = copy.deepcopy(p)
    np.testing.assert_array_equal(p.data.qacc, fresh.data.qacc)
    notes = " ".join(e.value.__notes__)
    assert "raising_after.<locals>.current" in notes and "t = 0.01" in notes
    # and it steps on normally once the cause is gone
    p.set_current(calm)
    q = Plant(integrator=integrator, current=calm)
    q.step(**U, n=10)
    np.testing.assert_array_equal(p.step(**U, n=5).as_vector(), q.step(**U, n=5).as_vector())


@pytest.mark.parametrize("bad, match", [
    (lambda t: (np.zeros(2), np.zeros(3)), r"current .* v_f at t=0.00.*3-vector"),
    (lambda t: (np.array([np.nan, 0, 0]), np.zeros(3)), r"current .* v_f at t=0.00"),
    (lambda t: (np.zeros(3), np.array([0, np.inf, 0])), r"current .* a_f at t=0.00"),
    (lambda t: np.zeros(3), r"current .* must return \(v_f, a_f\).* at t=0.00"),
])
def test_a_current_returning_garbage_is_a_value_error_not_a_divergence(bad, match):
    ok = {"n": 0}

    def current(t):
        ok["n"] += 1
        return bad(t) if t > 0.0015 else calm(t)
    p = Plant(current=current)
    with pytest.raises(ValueError, match=match):
        p.step(n=5)
    assert p.time == pytest.approx(0.001, abs=1e-15)


def test_a_plant_with_a_raising_current_is_not_built_on_either_backend():
    with pytest.raises(KeyError, match="no current at all"):
        Plant(current=lambda t: {}["no current at all"])


def test_errors_from_forward_and_accelerations_and_set_state():
    p = Plant(current=raising_after(0.5, RuntimeError))
    before = p.step(n=2).as_vector()
    with pytest.raises(RuntimeError, match="boom"):
        p.set_state(t=0.7)
    np.testing.assert_array_equal(p.state.as_vector(), before)   # set_state is all or nothing
    p.accelerations()                                             # the old state still evaluates
    p.set_current(raising_after(0.0, RuntimeError))
    with pytest.raises(RuntimeError, match="boom"):
        p.accelerations()
    p.set_current(calm)
    p.accelerations()     # nothing left over from the failures


def test_a_current_subclass_of_ones_own_is_called():
    class Gusty(Step):
        calls = 0

        def __call__(self, t):
            Gusty.calls += 1
            v, a = super().__call__(t)
            return -3 * v, -3 * a
    g = Gusty((0.4, 0.0, 0.0), start=0.0, ramp=0.01)
    p = Plant(current=g)
    assert p.current is g
    s = p.step(n=50)
    assert Gusty.calls > 50
    as_function = Plant(current=lambda t: g(t))
    np.testing.assert_array_equal(as_function.step(n=50).as_vector(), s.as_vector())
    plain = Plant(current=Step((0.4, 0.0, 0.0), start=0.0, ramp=0.01)).step(n=50)
    assert np.sign(s.nu[0]) != np.sign(plain.nu[0])   # the water goes the other way


def test_a_stateful_current_is_asked_again_at_the_same_time():
    flow = {"u": 0.0}
    p = Plant(current=lambda t: (np.array([flow["u"], 0.0, 0.0]), np.zeros(3)))
    a0 = p.accelerations().nu_dot.copy()
    flow["u"] = 0.8
    a1 = p.accelerations().nu_dot
    assert p.time == 0.0
    assert not np.allclose(a0, a1)
    np.testing.assert_array_equal(a1, Plant(current=Constant((0.8, 0, 0))).accelerations().nu_dot)


def test_after_a_divergence_the_outputs_describe_the_restored_state():
    p = Plant()
    with pytest.raises(SimulationDiverged):
        p.step(voltage=[1e6] * 4, n=3000)
    q = copy.deepcopy(p)    # the same full state, evaluated afresh
    np.testing.assert_array_equal(p.data.qacc, q.data.qacc)
    np.testing.assert_array_equal(p.end_effector(), q.end_effector())
    np.testing.assert_array_equal(p.thrust(), q.thrust())
    assert np.all(np.abs(p.data.qacc) < 1e8)


@pytest.mark.parametrize("theta", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, -np.pi / 2 + 1e-12, 0.3])
def test_euler_round_trip_keeps_the_attitude_at_and_near_gimbal_lock(theta):
    eta = np.array([0.1, -0.2, 0.3, 0.3, theta, 0.2])
    p = Plant()
    p.set_state(eta=eta)
    R = euler_to_rotation(eta[3:])
    np.testing.assert_allclose(euler_to_rotation(p.state.eta[3:]), R, atol=5e-15)
    quat = p.data.qpos[3:7].copy()
    for _ in range(3):
        p.set_state(p.state)
    dq = min(np.abs(p.data.qpos[3:7] - quat).max(), np.abs(p.data.qpos[3:7] + quat).max())
    assert dq < 5e-15
    if abs(theta) == np.pi / 2:
        assert p.state.eta[5] == 0.0            # the convention at the singularity: psi = 0
        assert p.state.eta[4] == theta
        assert p.state.eta[3] == pytest.approx(0.3 - np.sign(theta) * 0.2, abs=1e-15)


def test_rotation_to_euler_inverts_euler_to_rotation_everywhere():
    rng = np.random.default_rng(16)
    angles = rng.uniform(-np.pi, np.pi, size=(2000, 3))
    angles[:, 1] /= 2
    angles[::7, 1] = np.pi / 2
    angles[3::7, 1] = -np.pi / 2
    for a in angles:
        R = euler_to_rotation(a)
        np.testing.assert_allclose(euler_to_rotation(rotation_to_euler(R)), R, atol=5e-15)
        e, _ = free_joint_to_fossen(np.r_[0, 0, 0, euler_to_quat(a)], np.zeros(6))
        np.testing.assert_allclose(euler_to_rotation(e[3:]), R, atol=5e-15)


def test_the_native_mjcf_loads_in_a_fresh_process(tmp_path):
    from urvm_mj.plant.model_io import default_mjcf
    native_xml = default_mjcf().with_name("urvm-native.xml")
    code = f"from urvm_mj import Plant; print(Plant({str(native_xml)!r}).step().t)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "0.001"


@pytest.mark.parametrize("n", [2.7, float("nan"), "10", True, 0, -3, None, 10.0])
def test_step_n_is_a_whole_number_of_at_least_one(n):
    p = Plant()
    with pytest.raises(ValueError, match=r"step: n .*(whole number|>= 1)"):
        p.step(n=n)
    assert p.time == 0.0


def test_huge_finite_states_are_a_divergence(plant_backend):
    """Beyond STATE_BOUND the run is over, finite or not (1e124 once passed as a state)."""
    if plant_backend == "native":
        from urvm_mj import native
        assert native.state_bound() == STATE_BOUND   # the C step loop and Python agree
    p = Plant(thrusters=False, drag=False)
    p.set_state(nu=[0, 0, 0, 2 * STATE_BOUND, 0, 0])
    with pytest.raises(SimulationDiverged, match=r"> 1e\+10"):
        p.step()
    p = Plant()
    with pytest.raises(SimulationDiverged) as e:
        p.step(voltage=[1e6] * 4, n=5000)
    assert np.all(np.abs(e.value.last_state.omega) <= STATE_BOUND)
    assert np.all(np.abs(full_state(p)) <= STATE_BOUND)


@pytest.mark.parametrize("kw, match", [
    (dict(tau=["a", "b", "c"]), r"tau .* real numbers"),
    (dict(tau="123"), r"tau .* real numbers, got str"),
    (dict(tau=[1j, 0, 0]), r"tau .* real numbers, got complex"),
    (dict(tau={"a": 1}), r"tau .* got dict"),
    (dict(voltage=[None, 0, 0, 0]), r"voltage .* real numbers"),
])
def test_low_inputs_of_the_wrong_kind_name_the_field(kw, match):
    p = Plant()
    with pytest.raises(ValueError, match=match):
        p.step(**kw)


def test_low_set_state_refuses_a_string_time_and_a_dict():
    p = Plant()
    with pytest.raises(ValueError, match=r"set_state: t .* real number, got str"):
        p.set_state(t="1")
    with pytest.raises(ValueError, match=r"set_state: state must be a urvm_mj.State.*dict"):
        p.set_state({"eta": np.zeros(6)})
    p.set_state(State(t=1.0, eta=np.zeros(6), nu=np.zeros(6), q=np.zeros(3), qd=np.zeros(3),
                      omega=np.zeros(4), ua=np.zeros(4)))
    assert p.time == 1.0


# None is not here: it means "the MJCF's <option timestep>" (tests/plant/test_mjcf_options.py)
@pytest.mark.parametrize("timestep", ["0.001", [0.001], -1e-3, 0.0, float("inf"), True])
def test_low_timestep_must_be_a_positive_number(timestep):
    with pytest.raises(ValueError, match=r"timestep \(s\) must be"):
        Plant(timestep=timestep)


def test_low_mjcf_as_bytes_or_with_a_byte_order_mark():
    from urvm_mj.plant.model_io import default_mjcf
    text = default_mjcf().read_text()
    ref = Plant().step(**U, n=5).as_vector()
    for src in (text.encode(), "\ufeff" + text, b"\xef\xbb\xbf" + text.encode()):
        np.testing.assert_array_equal(Plant(src).step(**U, n=5).as_vector(), ref)
    with pytest.raises(ValueError, match="UTF-8"):
        Plant(b"\xff\xfe<mujoco/>")
    with pytest.raises(ValueError, match="mjcf must be a path, an XML string or a mujoco.MjSpec"):
        Plant(42)


def test_low_reset_forgets_the_external_wrench():
    p = Plant()
    p.step(wrench=[50, 0, 0, 0, 0, 5], n=3)
    p.reset()
    np.testing.assert_array_equal(p.data.qacc, Plant().data.qacc)
    assert not np.any(p.inputs[2])


def test_low_a_plant_built_inside_a_current_function():
    made = []

    def current(t):
        if not made:
            made.append(Plant(backend="python"))
            made.append(Plant())
        return calm(t)
    p = Plant(current=current)
    p.step(n=3)
    ref = Plant(current=calm)
    ref.step(n=3)
    np.testing.assert_array_equal(p.state.as_vector(), ref.state.as_vector())
    for q in made:
        np.testing.assert_array_equal(q.step(n=2).as_vector(), Plant(backend=q.backend).step(n=2).as_vector())
    del made[:]
    gc.collect()
