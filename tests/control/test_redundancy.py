"""Redundancy resolution (thesis 7.4.2): the end-effector Jacobian against finite differences of the
model's forward kinematics, the primary task met while the secondary converges in its null space,
damped least squares bounded at a singular arm, the paths' derivatives."""
import numpy as np
import pytest

from urvm_mj.control import Measurement
from urvm_mj.control.redundancy import (
    Circle,
    IKGains,
    Line,
    TaskPriorityReference,
    dls,
    ee_jacobian,
    manipulability,
    path_point,
    task_priority,
)
from urvm_mj.model import URVM, Model, end_effector
from urvm_mj.spatial3 import skew
from urvm_mj.state import State, euler_to_rotation, rotation_to_euler


def _moved(st, zeta, h):
    """The configuration after moving with zeta (body-frame nu, joint rates) for time h."""
    R = euler_to_rotation(st.eta[3:])
    w = zeta[3:6] * h
    th = np.linalg.norm(w)
    K = skew(w / th) if th > 0 else np.zeros((3, 3))
    Rn = R @ (np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K)
    eta = np.r_[st.eta[:3] + R @ zeta[:3] * h, rotation_to_euler(Rn)]
    return State(eta=eta, q=st.q + zeta[6:] * h, qd=np.zeros(st.q.size))


@pytest.mark.parametrize("desc", [URVM.thesis(),
                                  URVM.serial_chain(4, joint_types=["revolute", "prismatic", "revolute",
                                                                    "revolute"])],
                         ids=["thesis", "chain-rprr"])
def test_ee_jacobian_is_the_derivative_of_the_forward_kinematics(desc):
    model = Model(desc)
    rng = np.random.default_rng(5)
    n = model.n_joints
    for _ in range(5):
        st = State(eta=np.r_[rng.normal(size=3), rng.uniform(-1, 1, size=3)],
                   q=rng.uniform(-1.5, 1.5, size=n), qd=np.zeros(n))
        p, J = ee_jacobian(model, st)
        np.testing.assert_allclose(p, end_effector(model, st), atol=1e-14)
        for k in range(6 + n):
            z = np.zeros(6 + n)
            z[k] = 1.0
            h = 1e-6
            fd = (end_effector(model, _moved(st, z, h)) - end_effector(model, _moved(st, z, -h))) / (2 * h)
            np.testing.assert_allclose(J[:, k], fd, atol=1e-7)


def test_dls_is_the_pseudoinverse_away_from_singularities_and_bounded_at_one():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 6))
    np.testing.assert_allclose(dls(J, eps=1e-3), np.linalg.pinv(J), atol=1e-12)
    U, _, Vt = np.linalg.svd(J, full_matrices=False)
    lam = 0.05
    for smin in (1e-3, 1e-6, 0.0):
        Js = U @ np.diag([1.0, 0.5, smin]) @ Vt
        P = dls(Js, lambda_max=lam, eps=0.05)
        assert np.linalg.norm(P, 2) <= 1.0 / (2 * lam) + 1e-12             # max s / (s^2 + lam^2)
        if smin > 0:
            assert np.linalg.norm(np.linalg.pinv(Js), 2) >= 1 / smin * 0.999  # what pinv would give


def test_near_a_singular_arm_the_ik_rates_stay_bounded():
    """The thesis arm stretched out (q2 = q3 = 0): asking the end effector to move along the arm is
    impossible for the joints alone; the DLS joint rates stay bounded (fixed vehicle)."""
    desc = URVM.thesis()
    model = Model(desc)
    q = np.array([0.0, 1e-4, -1e-4])
    st = State(q=q, qd=np.zeros(3))
    p0, J = ee_jacobian(model, st)
    outward = np.array([1.0, 0.0, 0.0])             # the arm points along the vehicle's x
    Ja = J[:, 6:]
    assert np.linalg.svd(Ja, compute_uv=False).min() < 1e-3
    qd_pinv = np.linalg.pinv(Ja) @ (0.1 * outward)
    qd_dls = task_priority([(Ja, 0.1 * outward)], 3)
    assert np.linalg.norm(qd_pinv) > 50.0
    assert np.linalg.norm(qd_dls) <= 0.1 / (2 * 0.05) + 1e-9
    # through the reference generator, for a target out of reach: at every step the joint rates stay
    # within the DLS bound |x_dot| max_sigma sigma / (sigma^2 + lambda^2) <= |x_dot| / eps (eps =
    # lambda_max = 0.05) plus the projected joint-centring velocity
    path = Line(start=tuple(p0), end=tuple(p0 + 0.2 * outward), duration=0.5)
    ref = TaskPriorityReference(desc, path, dofs=(), follow_free=False)
    m = Measurement(t=0.0, eta=np.zeros(6), nu=np.zeros(6), q=q, qd=np.zeros(3), tau=np.zeros(3),
                    omega=np.zeros(4))
    worst_pinv = 0.0
    for k in range(100):
        r = ref(0.01 * k, m)
        assert np.all(np.isfinite(r.q))
        L = ref.last
        bound = np.linalg.norm(L["ee_task_rate"]) / 0.05 + np.linalg.norm(L["joint_task_rate"])
        assert np.linalg.norm(r.qd) <= bound + 1e-9
        _, Jk = ee_jacobian(model, State(q=r.q, qd=np.zeros(3)))
        worst_pinv = max(worst_pinv, np.linalg.norm(np.linalg.pinv(Jk[:, 6:]) @ L["ee_task_rate"]))
    assert np.max(np.abs(r.qd)) < 0.2 * worst_pinv


def test_primary_task_met_while_the_station_converges_in_the_null_space():
    """The end effector held on a point while the vehicle returns from an offset to its station:
    the arm takes up the vehicle's motion (thesis vehicle: x, y, psi and three joints)."""
    desc = URVM.thesis()
    model = Model(desc)
    q0 = np.array([0.3, 0.6, -1.2])
    eta0 = np.array([0.05, -0.04, 0.0, 0.0, 0.0, 0.08])
    p_ee = end_effector(model, State(eta=eta0, q=q0, qd=np.zeros(3)))
    ref = TaskPriorityReference(desc, lambda t: p_ee, dofs=("x", "y", "psi"), station=np.zeros(6),
                                gains=IKGains(k_vehicle=1.0))
    m = Measurement(t=0.0, eta=eta0, nu=np.zeros(6), q=q0, qd=np.zeros(3), tau=np.zeros(3), omega=np.zeros(4))
    dt, worst = 0.005, 0.0
    errs = []
    for k in range(1001):
        r = ref(k * dt, m)
        p = end_effector(model, State(eta=r.eta, q=r.q, qd=np.zeros(3)))
        worst = max(worst, float(np.linalg.norm(p - p_ee)))
        errs.append(np.r_[r.eta[:2], r.eta[5]])
    errs = np.array(errs)
    assert worst < 1e-4                                              # primary: the point is held
    start = np.abs(errs[0])
    for T in (1.0, 3.0, 5.0):                                        # secondary: e(t) ~ e0 exp(-k t)
        k = int(T / dt)
        np.testing.assert_allclose(errs[k], errs[0] * np.exp(-1.0 * T), atol=0.02 * start.max())
    assert np.all(np.abs(errs[-1]) < 0.01 * start + 1e-9)
    # the joints moved to make room: the arm is not where it started
    assert np.linalg.norm(r.q - q0) > 0.05


def test_joint_centring_acts_in_the_remaining_null_space():
    """Attitude-only secondary (psi) leaves the vehicle's x, y to the joint task: joint 1 turns to
    q_rest while the end effector stays put (the vehicle's x, y make room; the end effector's depth
    needs q2, q3 as they are: z is not among the IK's DOFs)."""
    desc = URVM.thesis()
    model = Model(desc)
    q0 = np.array([0.3, 0.6, -1.2])
    q_rest = np.array([0.0, 0.6, -1.2])
    p_ee = end_effector(model, State(q=q0, qd=np.zeros(3)))
    ref = TaskPriorityReference(desc, lambda t: p_ee, dofs=("x", "y", "psi"), vehicle_task="attitude",
                                q_rest=q_rest, gains=IKGains(k_joint=1.0))
    m = Measurement(t=0.0, eta=np.zeros(6), nu=np.zeros(6), q=q0, qd=np.zeros(3), tau=np.zeros(3),
                    omega=np.zeros(4))
    dist = []
    for k in range(801):
        r = ref(k * 0.005, m)
        dist.append(np.linalg.norm(r.q - q_rest))
        assert np.linalg.norm(end_effector(model, State(eta=r.eta, q=r.q, qd=np.zeros(3))) - p_ee) < 1e-4
    # N v slows the centring (v's part along the free direction, which also moves the vehicle), but it
    # never reverses it
    assert np.all(np.diff(dist) < 0) and dist[-1] < 0.15 * dist[0]
    assert np.linalg.norm(r.eta[:2]) > 0.05
    assert abs(r.eta[5]) < 1e-6                                       # the attitude task holds psi


def test_manipulability_gradient_raises_manipulability():
    desc = URVM.thesis()
    model = Model(desc)
    q0 = np.array([0.0, 0.3, -0.2])                                   # near the stretched arm
    p_ee = end_effector(model, State(q=q0, qd=np.zeros(3)))
    ref = TaskPriorityReference(desc, lambda t: p_ee, dofs=("x", "y", "psi"), vehicle_task="attitude",
                                gains=IKGains(k_joint=0.0, k_manip=2.0))
    m = Measurement(t=0.0, eta=np.zeros(6), nu=np.zeros(6), q=q0, qd=np.zeros(3), tau=np.zeros(3),
                    omega=np.zeros(4))
    for k in range(401):
        r = ref(k * 0.005, m)
    w0 = manipulability(model, State(q=q0, qd=np.zeros(3)))
    w1 = manipulability(model, State(eta=r.eta, q=r.q, qd=np.zeros(3)))
    assert w1 > 1.5 * w0


@pytest.mark.parametrize("path", [Circle(center=(0.5, 0.1, 0.2), radius=0.05, period=2.0),
                                  Circle(center=(0, 0, 0), radius=0.1, normal=(1, 1, 0), start_dir=(0, 0, 1)),
                                  Line(start=(0, 0, 0), end=(0.3, -0.1, 0.05), duration=1.5)],
                         ids=["circle", "tilted-circle", "line"])
def test_paths_velocities_and_accelerations_are_their_derivatives(path):
    h = 1e-5
    for t in (0.2, 0.77, 1.4, 2.5):
        p, v, a = path(t)
        pp, vp, _ = path(t + h)
        pm, vm, _ = path(t - h)
        np.testing.assert_allclose(v, (pp - pm) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-6)
    if isinstance(path, Circle):
        c = np.array(path.center)
        assert np.linalg.norm(path(0.9)[0] - c) == pytest.approx(path.radius)
        np.testing.assert_allclose(path(0.0)[1], 0.0, atol=1e-12)        # no velocity jump at the start
    else:
        np.testing.assert_allclose(path(5.0)[0], path.end)


def test_path_point_accepts_any_callable_and_names_bad_output():
    p, v = path_point(lambda t: (t, 2 * t, 0.0), 0.5)
    np.testing.assert_allclose(v, [1.0, 2.0, 0.0], atol=1e-8)
    with pytest.raises(ValueError, match="path\\(0.5\\) position must have 3 entries"):
        path_point(lambda t: [1.0, 2.0], 0.5)
    with pytest.raises(ValueError, match="path must be callable"):
        TaskPriorityReference(URVM.thesis(), path=(0, 0, 0))
    with pytest.raises(ValueError, match="not a string"):
        TaskPriorityReference(URVM.thesis(), path=lambda t: np.zeros(3), dofs="xy")
    with pytest.raises(ValueError, match="IKGains.k_ee"):
        IKGains(k_ee=0.0)
    with pytest.raises(ValueError, match="vehicle_task"):
        TaskPriorityReference(URVM.thesis(), path=lambda t: np.zeros(3), vehicle_task="hover")


# -- several end effectors (two arms, thesis 3.7) ------------------------------------------------------
@pytest.mark.parametrize("order", [("tip", "middle"), ("middle", "tip")])
def test_the_first_end_effector_task_has_priority_over_the_second(order):
    """Two points of link 3 (its tip and a point a third of the way along) asked to move in
    conflicting ways with the vehicle held (dofs=()): three joint rates cannot meet six task rows.
    The task listed first is met exactly (J1 zeta = its rate, away from a singularity: DLS is then the
    pseudoinverse); the second gets only what the first leaves free; swapping them swaps which is met."""
    desc = URVM.thesis()
    model = Model(desc)
    q0 = np.array([0.3, 0.6, -1.2])
    st = State(eta=np.zeros(6), q=q0, qd=np.zeros(3))
    point = {"tip": (0.298, 0.0, 0.0), "middle": (0.1, 0.0, 0.0)}
    ees = [("link3", point[name]) for name in order]
    here = [ee_jacobian(model, st, (desc.body_index(n), p))[0] for n, p in ees]
    # each point asked to move 2 cm away from where it is, in directions the arm cannot serve both
    targets = [here[0] + (0.02, 0.0, 0.0), here[1] + (0.0, 0.0, 0.02)]
    ref = TaskPriorityReference(desc, [lambda t, p=p: p for p in targets], dofs=(), end_effectors=ees,
                                gains=IKGains(k_joint=0.0))
    m = Measurement(t=0.0, eta=np.zeros(6), nu=np.zeros(6), q=q0, qd=np.zeros(3), tau=np.zeros(3),
                    omega=np.zeros(4))
    r = ref(0.0, m)
    zeta = np.r_[r.nu, r.qd]
    for k, (name, p) in enumerate(ees):
        _, J = ee_jacobian(model, st, (desc.body_index(name), p))
        achieved, asked = J @ zeta, ref.last["ee_task_rate"][k]
        if k == 0:
            assert np.linalg.svd(J[:, 6:], compute_uv=False).min() > IKGains().eps   # no damping
            np.testing.assert_allclose(achieved, asked, atol=1e-12 * np.abs(asked).max())
        else:
            assert np.linalg.norm(achieved - asked) > 0.1 * np.linalg.norm(asked)   # not met
    assert ref.last["ee_ref"].shape == (2, 3)


def test_several_end_effectors_need_one_path_each():
    desc = URVM.thesis()
    with pytest.raises(ValueError, match="one callable path per end effector"):
        TaskPriorityReference(desc, lambda t: np.zeros(3), end_effectors=[("link3", (0, 0, 0))] * 2)
    with pytest.raises(ValueError, match=r"end_effectors\[0\] must be \(body, point\)"):
        TaskPriorityReference(desc, [lambda t: np.zeros(3)], end_effectors=["link3"])
    with pytest.raises(ValueError, match="no body named"):
        TaskPriorityReference(desc, [lambda t: np.zeros(3)], end_effectors=[("hand", (0, 0, 0))])
