"""The centralized sliding-mode controller (thesis Appendix F): the properties F.1 assumes on the
controller's model (M SPD, s^T (M_dot - 2C) s = 0 with M_dot by finite differences), C zeta against
the RNEA's velocity terms, and the closed loop on the plant with a perfect model (reaching the
boundary layer, then the error decaying at the rate Upsilon sets: the analytic first-order decay)."""
from dataclasses import replace

import numpy as np
import pytest

from urvm_mj import Plant
from urvm_mj.control import Measurement
from urvm_mj.control.centralized import (
    CentralizedGains,
    CentralizedSMC,
    DOFGains,
    Hold,
    Reference,
    actuation_matrix,
    bias_at_origin,
    body_jacobians,
    coriolis_matrix,
)
from urvm_mj.model import URVM, Data, Model, crba, kinematics
from urvm_mj.model.spatial import crf
from urvm_mj.state import State, euler_to_rotation

DESCRIPTIONS = {
    "thesis": URVM.thesis(),
    "estimated": URVM.thesis().estimated(),
    "chain-rpr": URVM.serial_chain(3, joint_types=["revolute", "prismatic", "revolute"]),
    "chain-5": URVM.serial_chain(5),
    "com-offset": replace(URVM.thesis(),
                          vehicle=replace(URVM.thesis().vehicle, com=np.array([0.02, -0.01, 0.03]))),
}


def _random_state(rng, n):
    return State(eta=np.r_[rng.normal(size=3), rng.uniform(-1, 1, size=3)], nu=rng.normal(size=6),
                 q=rng.uniform(-1.5, 1.5, size=n), qd=rng.normal(size=n))


def _mass_matrix_rate(model, data, st, h=1e-6):
    """M_dot = dM/dq qd by central differences (M depends on q only, in body coordinates)."""
    def M(q):
        kinematics(model, data, State(eta=st.eta, nu=st.nu, q=q, qd=st.qd))
        return crba(model, data)
    return (M(st.q + h * st.qd) - M(st.q - h * st.qd)) / (2 * h)


@pytest.mark.parametrize("name", sorted(DESCRIPTIONS))
def test_mass_matrix_spd_and_m_dot_minus_2c_skew(name):
    model = Model(DESCRIPTIONS[name])
    data = Data(model)
    rng = np.random.default_rng(7)
    for _ in range(8):
        st = _random_state(rng, model.n_joints)
        kinematics(model, data, st)
        M = crba(model, data)
        C = coriolis_matrix(model, data)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-13 * np.abs(M).max())   # up to rounding
        assert np.linalg.eigvalsh(M).min() > 1e-4
        Md = _mass_matrix_rate(model, data, st)
        A = Md - 2 * C
        scale = np.abs(Md).max() + np.abs(C).max()
        for _ in range(5):
            s = rng.normal(size=M.shape[0])
            assert abs(s @ A @ s) <= 1e-7 * scale * (s @ s)
        np.testing.assert_allclose(A + A.T, 0.0, atol=1e-7 * scale)


def test_the_skew_property_discriminates_the_parametrisation():
    """C' = sum J^T (I^H J_dot + crf(v) I^c J) has the same C' zeta but M_dot - 2C' is not skew:
    the property test above would fail for it."""
    model = Model(URVM.thesis())
    data = Data(model)
    rng = np.random.default_rng(3)
    st = _random_state(rng, 3)
    kinematics(model, data, st)
    J, Jd = body_jacobians(model, data)
    Cn = sum(J[i].T @ (model.IH[i] @ Jd[i] + crf(data.v[i]) @ model.IH[i] @ J[i]) for i in range(model.nb))
    C = coriolis_matrix(model, data)
    zeta = np.r_[st.nu, st.qd]
    np.testing.assert_allclose(Cn @ zeta, C @ zeta, atol=1e-10)
    A = _mass_matrix_rate(model, data, st) - 2 * Cn
    assert np.abs(A + A.T).max() > 1e-2


def _without_drag(desc):
    def nodrag(b):
        return replace(b, hydro=None if b.hydro is None else replace(b.hydro, drag=None))
    return replace(desc, vehicle=nodrag(desc.vehicle), links=tuple(nodrag(l) for l in desc.links),
                   gravity=0.0)


@pytest.mark.parametrize("desc", [replace(URVM.thesis().dry(), gravity=0.0), _without_drag(URVM.thesis()),
                                  _without_drag(URVM.thesis().estimated()),
                                  _without_drag(DESCRIPTIONS["com-offset"])],
                         ids=["dry", "added-mass-coriolis", "no-added-mass-coriolis", "com-offset"])
def test_c_zeta_is_the_rnea_at_zero_acceleration_without_gravity_drag_current(desc):
    model = Model(desc)
    data = Data(model)
    rng = np.random.default_rng(11)
    for _ in range(5):
        st = _random_state(rng, 3)
        h = bias_at_origin(model, data, st)
        C = coriolis_matrix(model, data)
        np.testing.assert_allclose(C @ np.r_[st.nu, st.qd], h, rtol=1e-12, atol=1e-12 * np.abs(h).max())


def test_actuation_matrix_and_inferred_dofs():
    desc = URVM.thesis()
    model = Model(desc)
    B = actuation_matrix(model)
    assert B.shape == (9, 7)
    np.testing.assert_allclose(B[:6, :4], desc.thruster_map())       # CoM at the origin (thesis)
    np.testing.assert_array_equal(B[6:, 4:], np.eye(3))
    assert CentralizedSMC(desc).dofs == ("x", "y", "psi")
    assert CentralizedSMC(desc, vehicle_actuation="wrench").dofs == ("x", "y", "z", "phi", "theta", "psi")
    # a CoM off the origin: the thrust's moment about the origin gains c x f
    off = replace(desc, vehicle=replace(desc.vehicle, com=np.array([0.01, 0.0, 0.02])))
    Bo = actuation_matrix(Model(off))
    f = off.thruster_map()
    np.testing.assert_allclose(Bo[3:6, :4], f[3:] + np.cross([0.01, 0.0, 0.02], f[:3].T).T)


STIFF = CentralizedGains(linear=DOFGains(upsilon=2.0, k_s=2.0, boundary_layer=0.02),
                         angular=DOFGains(upsilon=2.0, k_s=0.2, boundary_layer=0.02),
                         joints=DOFGains(upsilon=3.0, k_s=0.01, boundary_layer=0.02), bandwidth=30.0)
Q0 = np.array([0.2, 0.5, -0.8])
TARGET = Reference.still([0.1, -0.05, 0.05, 0.05, -0.05, 0.2], [0.0, 0.3, -0.5])


def _closed_loop(desc, duration, vehicle_actuation="wrench", dofs=None, gains=STIFF):
    """Perfect model (the plant's own description, added-mass Coriolis included), still water, no
    limits; the thrust enters as the body wrench Lambda T (no thruster dynamics)."""
    plant = Plant(thrusters=False)
    plant.set_state(q=Q0)
    ctl = CentralizedSMC(desc, gains=gains, dofs=dofs, vehicle_actuation=vehicle_actuation,
                         reference=lambda t, m: TARGET)
    rows = []
    for _ in range(int(round(duration / plant.timestep))):
        m = Measurement.from_plant(plant)
        c = ctl(m)
        rows.append((m.t, ctl.last["s"].copy(), ctl.last["error"].copy(), np.array(m.eta)))
        plant.step(tau=c.tau, wrench=c.wrench)
    t = np.array([r[0] for r in rows])
    s, e, eta = (np.array([r[k] for r in rows]) for k in (1, 2, 3))
    return ctl, t, s, e, eta


def test_perfect_model_reaches_the_boundary_layer_and_decays_at_upsilon():
    ctl, t, s, e, eta = _closed_loop(URVM.thesis(), 3.0)
    phi = ctl.phi
    outside = np.any(np.abs(s) > phi, axis=1)
    t_reach = t[np.nonzero(outside)[0][-1] + 1]
    assert t_reach < 1.0                                              # then |s| <= Phi for good
    assert np.all(np.abs(s[t >= t_reach]) <= phi)
    # e_dot = -Upsilon e + s exactly for the joints and for the world-frame position error
    # e_w = p_d - p = R e_p (s_w = R s_p: R s_p = Upsilon e_w - p_dot): so e(t) = e(t1) exp(-Upsilon
    # (t - t1)) up to the integral of |s| since t1, the analytic first-order decay
    R = np.array([euler_to_rotation(x[3:]) for x in eta])
    e_w = np.einsum("kij,kj->ki", R, e[:, :3])
    s_w = np.einsum("kij,kj->ki", R, s[:, :3])
    ee, ss = np.c_[e_w, e[:, 6:]], np.c_[s_w, s[:, 6:]]
    ups = ctl.upsilon[np.r_[0:3, 6:9]]
    k1 = np.searchsorted(t, t_reach + 0.2)
    dt = np.diff(t[k1:], prepend=t[k1])
    for j in range(6):
        bound = np.cumsum(np.abs(ss[k1:, j]) * dt) + 1e-9
        analytic = ee[k1, j] * np.exp(-ups[j] * (t[k1:] - t[k1]))
        assert np.all(np.abs(ee[k1:, j] - analytic) <= bound), j
        assert abs(ee[k1, j]) > 20 * bound[-1]                        # the decay dominates the bound
        wrong = ee[k1, j] * np.exp(-0.9 * ups[j] * (t[k1:] - t[k1]))  # a 10% slower rate is refused
        assert np.any(np.abs(ee[k1:, j] - wrong) > bound)


def test_perfect_model_lyapunov_function_decays_at_twice_the_bandwidth():
    """V = s^T M s / 2 (eq F.9) with V_dot <= -2 kappa V (K_D = kappa M): V(t) <= V(0) exp(-2 kappa t),
    sampled every 10 ms (M at the measured joints; the vehicle's rows do not depend on the pose)."""
    desc = URVM.thesis()
    model = Model(desc)
    data = Data(model)
    ctl, t, s, e, _ = _closed_loop(desc, 0.3)
    V = []
    for k in range(0, len(t), 10):
        kinematics(model, data, State(q=TARGET.q - e[k, 6:], qd=np.zeros(3)))
        V.append(0.5 * s[k] @ crba(model, data) @ s[k])
    V, tk = np.array(V), t[::10]
    assert np.all(np.diff(V) < 0)
    assert np.all(V <= V[0] * np.exp(-2 * ctl.kappa * tk) * 1.05)
    assert V[-1] < 1e-4 * V[0]


def test_thesis_vehicle_controls_x_y_psi_and_the_joints_free_dofs_eliminated():
    """Four thrusters (x, y, psi): z, phi, theta free; the controlled errors still converge."""
    desc = URVM.thesis()
    plant = Plant(thrusters=False)
    plant.set_state(q=Q0)
    target = Reference.still([0.05, -0.03, 0.0, 0.0, 0.0, 0.1], [0.0, 0.3, -0.5])
    ctl = CentralizedSMC(desc, reference=lambda t, m: target)
    assert ctl.dofs == ("x", "y", "psi") and ctl.free.tolist() == [2, 3, 4]
    Lam = desc.thruster_map()
    e0 = None
    for _ in range(3000):
        c = ctl(Measurement.from_plant(plant))
        e0 = ctl.last["error"] if e0 is None else e0
        plant.step(tau=c.tau, wrench=Lam @ c.thrust)
    e = ctl.last["error"]
    for col in (0, 1, 5, 6, 7, 8):
        assert abs(e[col]) < 0.05 * abs(e0[col]), (col, e0[col], e[col])


def test_voltages_limits_and_determinism():
    desc = URVM.thesis().estimated()

    def run():
        plant = Plant()
        plant.set_state(q=Q0)
        ctl = CentralizedSMC(desc, reference=Hold(eta=[0.2, 0, 0, 0, 0, 0.3]), thrust_limit=5.0,
                             torque_limit=0.5)
        out = []
        for _ in range(200):
            c = ctl(Measurement.from_plant(plant))
            assert np.all(np.abs(c.thrust) <= 5.0) and np.all(np.abs(c.tau) <= 0.5)
            out.append(np.r_[c.voltage, c.tau])
            plant.step(tau=c.tau, voltage=c.voltage)
        return np.array(out), plant.state.as_vector()
    a, sa = run()
    b, sb = run()
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(sa, sb)
    assert np.max(np.abs(a[:, :4])) > 1.0                             # the thrusters are driven


def test_period_holds_the_command():
    plant = Plant()
    ctl = CentralizedSMC(URVM.thesis().estimated(), period=0.005, reference=Hold(eta=[0.1, 0, 0, 0, 0, 0]))
    cmds = []
    for _ in range(10):
        cmds.append(ctl(Measurement.from_plant(plant)).voltage)
        plant.step(voltage=cmds[-1])
    assert all(np.array_equal(cmds[0], c) for c in cmds[:5]) and not np.array_equal(cmds[0], cmds[5])


def test_bad_input_is_named():
    desc = URVM.thesis()
    with pytest.raises(ValueError, match="dofs = 'xy'"):
        CentralizedSMC(desc, dofs="xy")
    with pytest.raises(ValueError, match="distinct vehicle DOF names"):
        CentralizedSMC(desc, dofs=("x", "x"))
    with pytest.raises(ValueError, match="vehicle_actuation"):
        CentralizedSMC(desc, vehicle_actuation="sails")
    with pytest.raises(ValueError, match="thrust_limit applies to thrusters"):
        CentralizedSMC(desc, vehicle_actuation="wrench", thrust_limit=10.0)
    with pytest.raises(ValueError, match="no thrusters"):
        CentralizedSMC(replace(desc, thrusters=()))
    with pytest.raises(ValueError, match="gains must be a CentralizedGains"):
        CentralizedSMC(desc, gains={"x": 1})
    with pytest.raises(ValueError, match="DOFGains.k_s"):
        DOFGains(upsilon=1.0, k_s=-1.0, boundary_layer=0.1)
    with pytest.raises(ValueError, match="bandwidth"):
        CentralizedGains(bandwidth=0.0)
    m = Measurement.from_plant(Plant())
    bad = Reference.still(np.zeros(6), np.zeros(2))
    with pytest.raises(ValueError, match=r"reference\.q must have 3 entries"):
        CentralizedSMC(desc, reference=lambda t, m: bad)(m)
    with pytest.raises(ValueError, match="must return a urvm_mj.control.centralized.Reference"):
        CentralizedSMC(desc, reference=lambda t, m: (0, 0))(m)
    with pytest.raises(ValueError, match="Measurement.omega must have 4 entries"):
        CentralizedSMC(desc)(replace(m, omega=np.zeros(2)))


def test_saturated_thrusters_leave_the_joints_on_their_surface():
    """Thrusts held at the limit (a 1 m station offset at 5 N per thruster): the joint torques are
    solved with the vehicle free under the thrust it gets, so with a perfect model the joints reach
    their sliding surface and track while the vehicle is still far from its target."""
    desc = URVM.thesis()
    plant = Plant(thrusters=False)
    plant.set_state(q=Q0)
    target = Reference.still([1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.3, -0.5])
    ctl = CentralizedSMC(desc, reference=lambda t, m: target, thrust_limit=5.0)
    Lam = desc.thruster_map()
    saturated = 0
    for _ in range(2000):
        c = ctl(Measurement.from_plant(plant))
        saturated += np.max(np.abs(c.thrust)) >= 5.0 - 1e-9
        plant.step(tau=c.tau, wrench=Lam @ c.thrust)
    assert saturated == 2000
    s, e = ctl.last["s"], ctl.last["error"]
    assert np.all(np.abs(s[3:]) <= ctl.phi[3:])                        # the joints' s, inside the layer
    assert np.all(np.abs(e[6:]) < 0.05 * np.abs(np.array([0.0, 0.3, -0.5]) - Q0).max())
    assert e[0] > 0.5                                                 # the vehicle is not there yet
