"""The urvm.hydro plugin as any MuJoCo program sees it: configuration errors at load, the
double-add guard, per-data inputs, no shared state."""
import mujoco
import numpy as np
import pytest
from native_helpers import requires_native

import urvm_mj.native as native
from urvm_mj import Plant
from urvm_mj.hydro import Step
from urvm_mj.plant.model_io import load_spec

pytestmark = requires_native


def _spec(**numerics):
    """The thesis spec with the plugin declared; numerics: name -> data (None deletes it)."""
    spec, _ = load_spec(None)
    for name, data in numerics.items():
        name = name.replace("__", ":")
        n = [x for x in spec.numerics if x.name == name]
        if data is None:
            spec.delete(n[0])
        elif n:
            n[0].data = list(map(float, data))
            n[0].size = len(data)
        else:
            spec.add_numeric(name=name, data=list(map(float, data)))
    native.attach(spec)
    return spec


@pytest.mark.parametrize("numerics, message", [
    ({"urvm__link2__added_mass": None},
     r"body 'link2': missing hydrodynamic annotation\(s\) urvm:link2:added_mass"),
    ({"urvm__vehicle__added_mass": [1, 2, 3]}, r"expected 6 \(diagonal\) or 36 \(full 6x6\) numbers, got 3"),
    ({"urvm__vehicle__added_mass": [1.0 if i == 1 else (2.0 if i % 7 == 0 else 0.0) for i in range(36)]},
     r"not symmetric: M\[0,1\] = 1 but M\[1,0\] = 0"),
    ({"urvm__vehicle__added_mass": [1, 1, 1, 1, 1, -1]},
     r"not positive semi-definite \(smallest eigenvalue -1\)"),
    ({"urvm__vehicle__added_mass": [1, 1, float("nan"), 1, 1, 1]}, r"non-finite entry"),
    ({"urvm__link1__displaced_mass": [-1]}, r"displaced_mass must be one finite number >= 0 kg"),
    ({"urvm__vehicle__drag_coef": [1, 1]}, r"for a box needs 3 numbers"),
    ({"urvm__thruster": [1, 2, 3]}, r"thruster 'surge_port': expected 11 Healey parameters"),
    ({"urvm__thruster__sway_aft": [70.15, 1133.2, 17790, -0.954, 0.91, 0.0381, 2, 0.52, 0.00445, 1.75, 1.2]},
     r"thruster 'sway_aft': k3 = -0.954 must be > 0"),
    ({"urvm__vehicel__added_mass": [1, 1, 1, 1, 1, 1]}, r"unknown annotation 'urvm:vehicel:added_mass'"),
])
def test_bad_configuration_is_refused_at_load_with_a_clear_message(numerics, message):
    spec = _spec(**numerics)
    with pytest.raises(ValueError, match=r"urvm\.hydro: .*" + message):
        spec.compile()


def test_check_reports_the_same_message_without_compiling_the_plugin():
    spec, _ = load_spec(None)
    spec.delete(spec.numeric("urvm:link3:displaced_mass"))
    m = spec.compile()                       # no plugin: compiles
    with pytest.raises(ValueError, match=r"body 'link3': missing .*urvm:link3:displaced_mass"):
        native.check(m)
    native.check(load_spec(None)[0].compile())   # the shipped model is fine


def test_plant_native_reports_bad_annotations_by_name():
    spec = _spec(urvm__link1__drag_coef=[1, 2])
    message = r"body 'link1': urvm:link1:drag_coef for a cylinder needs 1 number, got 2"
    with pytest.raises(ValueError, match=message):
        Plant(spec, backend="native")


def _moving(backend="native", **kw):
    p = Plant(backend=backend, **kw)
    p.set_state(eta=[0.1, -0.2, 0.3, 0.2, -0.1, 0.5], nu=[0.3, -0.2, 0.1, 0.2, -0.3, 0.4],
                q=[0.3, -0.4, 0.5], qd=[1.0, -0.5, 0.7], omega=[30, -20, 10, 5], ua=[0.1, 0, -0.1, 0.2])
    p.set_current(Step((0.3, -0.2, 0.1), start=0.0, ramp=2.0))
    p.forward(tau=[1, 0.5, -0.2], voltage=[5, -5, 3, 2], wrench=[1, 2, 3, 0.1, 0.2, 0.3])
    return p


def test_mass_matrix_is_dry_plus_sum_of_jt_ma_j():
    """d.M after the plugin = MuJoCo's dry M + sum_i J_i^T M_A,i J_i, J_i from mj_jacBody."""
    p = _moving()
    m, d = p.model, p.data
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    dry = mujoco.MjData(m)
    mujoco.mj_copyData(dry, m, d)
    mujoco.mj_kinematics(m, dry)
    mujoco.mj_comPos(m, dry)
    mujoco.mj_makeM(m, dry)                  # MuJoCo's own inertia, no plugin
    M0 = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, dry, M0)
    MA = np.zeros((m.nv, m.nv))
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for bh in p.hydro.bodies:
        mujoco.mj_jacBody(m, d, jp, jr, bh.body_id)
        R = d.xmat[bh.body_id].reshape(3, 3)
        J = np.vstack((R.T @ jp, R.T @ jr))
        MA += J.T @ bh.added_mass @ J
    np.testing.assert_allclose(M, M0 + MA, rtol=0, atol=1e-12)
    assert np.max(np.abs(MA)) > 100          # heave added mass 115.8 kg is in there


@pytest.mark.parametrize("integrator", ["euler", "rk4", "implicitfast"])
def test_passive_stage_rerun_without_position_stage_adds_added_mass_once(integrator):
    p = _moving(integrator=integrator)
    m, d = p.model, p.data
    qacc, M = d.qacc.copy(), d.M.copy()
    for _ in range(3):
        mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_POS, 0)
        np.testing.assert_array_equal(d.M, M)
        np.testing.assert_array_equal(d.qacc, qacc)
    mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
    np.testing.assert_array_equal(d.qacc, qacc)
    mujoco.mj_forward(m, d)                  # a full forward rebuilds M and adds M_A once
    np.testing.assert_array_equal(d.M, M)
    np.testing.assert_array_equal(d.qacc, qacc)


def _next_state(m, d0, dx, eps):
    """State after one full mj_step (no skipped stages) from d0 perturbed by eps*dx (tangent space)."""
    d = mujoco.MjData(m)
    mujoco.mj_copyData(d, m, d0)
    mujoco.mj_integratePos(m, d.qpos, dx[:m.nv], eps)
    d.qvel[:] += eps * dx[m.nv:2 * m.nv]
    d.act[:] += eps * dx[2 * m.nv:]
    mujoco.mj_step(m, d)
    return d


def test_finite_difference_derivatives_match_full_steps():
    """mjd_transitionFD reruns the pipeline skipping the position (and velocity) stages; its A must
    equal central differences of full, unskipped steps - which it would not if M_A were added twice
    or the thrust were computed from a stale activation."""
    p = _moving(integrator="euler")
    m, d = p.model, p.data
    nx = 2 * m.nv + m.na
    A, B = np.zeros((nx, nx)), np.zeros((nx, m.nu))
    eps = 1e-6
    mujoco.mjd_transitionFD(m, d, eps, 1, A, B, None, None)
    A_ref = np.zeros((nx, nx))
    for j in range(nx):
        dx = np.zeros(nx)
        dx[j] = 1.0
        dp, dm = _next_state(m, d, dx, eps), _next_state(m, d, dx, -eps)
        dq = np.zeros(m.nv)
        mujoco.mj_differentiatePos(m, dq, 2 * eps, dm.qpos, dp.qpos)
        A_ref[:, j] = np.concatenate((dq, (dp.qvel - dm.qvel) / (2 * eps), (dp.act - dm.act) / (2 * eps)))
    scale = 1.0 + np.abs(A_ref)
    assert np.max(np.abs(A - A_ref) / scale) < 1e-6
    assert np.max(np.abs(A_ref[2 * m.nv:, 2 * m.nv:] - np.eye(m.na))) > 1e-3   # thruster states couple


def test_inputs_are_per_data_and_travel_with_copy_and_state():
    p = _moving()
    m = p.model
    d1, d2 = mujoco.MjData(m), mujoco.MjData(m)
    for d in (d1, d2):
        mujoco.mj_copyData(d, m, p.data)
    native.set_current(m, d2, [0.0, 0.0, 0.0])
    native.set_wrench(m, d2, np.zeros(6))
    for d in (d1, d2):
        mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d1.qacc, p.data.qacc)       # the copy carried current and wrench
    assert np.max(np.abs(d2.qacc - d1.qacc)) > 1e-3           # the other data's inputs are its own
    mujoco.mj_forward(m, p.data)
    np.testing.assert_array_equal(d1.qacc, p.data.qacc)       # and d2's did not leak back
    # mj_getState/mj_setState with mjSTATE_PLUGIN carries them too
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    row = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d1, row, spec)
    mujoco.mj_setState(m, d2, row, spec)
    mujoco.mj_forward(m, d2)
    np.testing.assert_array_equal(d2.qacc, d1.qacc)
    np.testing.assert_array_equal(native.get_wrench(m, d2), [1, 2, 3, 0.1, 0.2, 0.3])


def test_reset_keeps_the_environment_and_plant_reset_keeps_the_current():
    p = _moving()
    m, d = p.model, p.data
    before = d.plugin_state[native.state_slice(m)].copy()
    mujoco.mj_resetData(m, d)
    np.testing.assert_array_equal(d.plugin_state[native.state_slice(m)], before)
    q = Plant(current=Step((0.5, 0, 0), start=0.0, ramp=0.5))
    q.step(n=50)
    q.reset()
    r = Plant(current=Step((0.5, 0, 0), start=0.0, ramp=0.5))
    np.testing.assert_array_equal(q.step(n=50).nu, r.step(n=50).nu)


def test_two_models_in_one_process_do_not_share_state():
    a = _moving()
    b = Plant(drag=False)
    b.set_state(a.state)
    b.set_current(Step((0.3, -0.2, 0.1), start=0.0, ramp=2.0))
    qa = a.accelerations(tau=[1, 0.5, -0.2], voltage=[5, -5, 3, 2], wrench=[1, 2, 3, 0.1, 0.2, 0.3]).nu_dot
    qb = b.accelerations(tau=[1, 0.5, -0.2], voltage=[5, -5, 3, 2], wrench=[1, 2, 3, 0.1, 0.2, 0.3]).nu_dot
    assert np.max(np.abs(qa - qb)) > 1e-3    # b has no drag
    qa2 = a.accelerations(tau=[1, 0.5, -0.2], voltage=[5, -5, 3, 2], wrench=[1, 2, 3, 0.1, 0.2, 0.3]).nu_dot
    np.testing.assert_array_equal(qa, qa2)


def test_backend_selection(monkeypatch):
    from urvm_mj.plant import backends
    monkeypatch.delenv(backends.ENV, raising=False)
    assert Plant().backend == "native"
    assert Plant(backend="python").backend == "python"
    with pytest.raises(ValueError, match="backend must be one of"):
        Plant(backend="cuda")
    # an MJCF that declares the plugin runs on the python backend without a second copy of the forces
    spec = _spec()
    pp, pn = Plant(spec, backend="python"), Plant(spec, backend="native")
    assert pp.model.nplugin == 0 and pn.model.nplugin == 1
    np.testing.assert_allclose(pp.accelerations(voltage=[3, 3, 3, 3]).nu_dot,
                               pn.accelerations(voltage=[3, 3, 3, 3]).nu_dot, atol=1e-12)
    assert backends.resolve(None) in backends.BACKENDS


def test_new_data_starts_with_zero_inputs_even_on_reused_memory():
    """MuJoCo does not clear plugin_state; the plugin must (a reused allocation holds garbage)."""
    m = Plant().model
    sl = native.state_slice(m)
    for _ in range(5):
        d = mujoco.MjData(m)
        d.plugin_state[:] = np.nan
        del d
        d = mujoco.MjData(m)
        np.testing.assert_array_equal(d.plugin_state[sl], 0.0)


def test_shipped_native_mjcf_is_the_plant_model_with_the_plugin():
    """mjcf/urvm-native.xml (for MuJoCo's viewer and simulate) includes urvm.xml: same dynamics."""
    from urvm_mj.resources import mjcf_path
    native.load()
    m = mujoco.MjModel.from_xml_path(str(mjcf_path("urvm-native.xml")))
    d = mujoco.MjData(m)
    p = Plant(backend="native")
    m.opt.integrator, m.opt.disableflags = p.model.opt.integrator, p.model.opt.disableflags
    native.set_current(m, d, [0.3, -0.1, 0.0])
    p.set_current([0.3, -0.1, 0.0])
    d.ctrl[p._thr_act] = [5, 5, -2, 2]
    for _ in range(100):
        mujoco.mj_step(m, d)
    s = p.step(voltage=[5, 5, -2, 2], n=100)
    np.testing.assert_array_equal(d.qpos[p._q_adr], s.q)
    np.testing.assert_array_equal(d.act[p._thr_adr], s.omega)
    assert np.max(np.abs(d.qvel[:3])) > 1e-3        # it moved: thrusters and current act


def test_step_n_equals_mj_step_loop_and_stops_at_divergence():
    a, b = _moving(), _moving()
    for _ in range(200):
        mujoco.mj_step(a.model, a.data)
    assert native.step_n(b.model, b.data, 200) == 200
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    np.testing.assert_array_equal(a.data.act, b.data.act)
    # an absurd voltage makes the propellers blow up: the last finite state is kept
    b.data.ctrl[b._thr_act] = 1e200
    k = native.step_n(b.model, b.data, 100)
    assert k < 100
    assert np.all(np.isfinite(b.data.qpos)) and np.all(np.isfinite(b.data.act))
    assert b.data.time == pytest.approx(a.data.time + k * b.timestep)


def test_c_drag_equals_the_python_force_law_over_wide_velocities():
    """The plugin's strip drag (box and cylinders) against urvm_mj.hydro at random relative
    velocities spanning 1e-3..10 m/s and rad/s (small velocities alone hid a one-piece/two-piece
    quadrature mismatch of 4e-8 once)."""
    import ctypes

    import urvm_mj.native as native
    from urvm_mj.hydro import box_drag, cylinder_drag
    from urvm_mj.plant.annotations import BoxDrag
    p = Plant(backend="native")
    lib = native.load()
    lib.urvm_body_drag.argtypes = (ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_double),
                                   ctypes.POINTER(ctypes.c_double))
    dp = ctypes.POINTER(ctypes.c_double)
    rng = np.random.default_rng(0)
    worst = 0.0
    for k, bh in enumerate(p.hydro.bodies):
        g = bh.drag
        for _ in range(500):
            nu = rng.normal(0, 1, 6) * rng.choice([1e-3, 1.0, 10.0], 6)
            out = np.zeros(6)
            assert lib.urvm_body_drag(ctypes.c_void_p(p.model._address), k, nu.ctypes.data_as(dp),
                                      out.ctypes.data_as(dp)) == 0
            if isinstance(g, BoxDrag):
                ref = box_drag(nu, g.size, g.area, g.coef, g.rot_coef, p.hydro.density)
            else:
                ref = cylinder_drag(nu, g.center, g.axis, g.half_length, g.radius, g.coef, p.hydro.density)
            worst = max(worst, np.linalg.norm(out - ref) / np.linalg.norm(ref))
    assert worst < 1e-12


def test_native_diagnostics_recomputed_in_python_are_the_forces_the_plugin_applied():
    """With the native backend, hydro_wrenches() (and coupling_wrench(), from the same terms) are
    recomputed with the Python laws (plant/plugin_layer.py says so). Here they are held against what
    the plugin actually applied, at random moving states: the plugin's qfrc_passive (MuJoCo's own
    passive forces are zero on this model: no springs, dampers or fluid) must be
    sum_i J_i^T f_i(recomputed) + M_A qacc (hydro_wrenches' added-mass term includes -M_A,i J_i qacc)
    plus J_0^T of the external wrench, and the plugin's change of M must be sum_i J_i^T M_A,i J_i."""
    rng = np.random.default_rng(31)
    p = Plant(backend="native")
    m, d = p.model, p.data
    worst_f = worst_m = 0.0
    for _ in range(10):
        p.set_state(eta=np.r_[rng.normal(0, 1, 3), rng.uniform(-0.6, 0.6, 3)], nu=rng.normal(0, 0.5, 6),
                    q=rng.uniform(-1, 1, 3), qd=rng.normal(0, 1, 3), omega=rng.normal(0, 30, 4),
                    ua=rng.normal(0, 0.2, 4), t=rng.uniform(0, 3))
        p.set_current(Step(rng.normal(0, 0.3, 3), start=0.5, ramp=2.0))
        wrench = rng.normal(0, 2, 6)
        p.forward(tau=rng.normal(0, 1, 3), voltage=rng.normal(0, 5, 4), wrench=wrench)
        wrenches = p.hydro_wrenches(evaluate=False)
        recomputed = np.zeros(m.nv)
        MA = np.zeros((m.nv, m.nv))
        for bh in p.hydro.bodies:
            _, J = p.layer.body_jacobian(m, d, bh.body_id)
            recomputed += J.T @ sum(wrenches[bh.name].values())
            MA += J.T @ bh.added_mass @ J
        vb = p.hydro.vehicle_body_id
        _, J0 = p.layer.body_jacobian(m, d, vb)
        f = wrench[:3]
        recomputed += J0.T @ np.r_[f, wrench[3:] + np.cross(m.body_ipos[vb], f)] + MA @ d.qacc
        scale = np.max(np.abs(d.qfrc_passive))
        worst_f = max(worst_f, np.max(np.abs(d.qfrc_passive - recomputed)) / scale)
        dry = mujoco.MjData(m)
        mujoco.mj_copyData(dry, m, d)
        mujoco.mj_fwdPosition(m, dry)          # M built and factorised; the plugin runs later, in passive
        M, M0 = np.zeros((m.nv, m.nv)), np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        mujoco.mj_fullM(m, dry, M0)
        worst_m = max(worst_m, np.max(np.abs(M - M0 - MA)) / np.max(np.abs(MA)))
        assert scale > 1.0
    assert worst_f < 1e-10, worst_f
    assert worst_m < 1e-12, worst_m
