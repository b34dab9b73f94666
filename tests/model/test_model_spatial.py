"""The spatial-algebra module against its definitions and the rest of the code."""
import numpy as np
from model_helpers import random_state

from urvm_mj.hydro import coriolis_wrench
from urvm_mj.model import URVM, Data, Model, kinematics
from urvm_mj.model.kinematics import joint_transform
from urvm_mj.model.spatial import (
    crf,
    crm,
    cross_motion,
    motion_transform,
    quat_of_rotation,
    rigid_bias,
    rigid_inertia,
    shift_wrench,
)
from urvm_mj.state import euler_to_rotation, quat_to_rotation


def test_cross_products_and_rigid_bias():
    rng = np.random.default_rng(0)
    for _ in range(20):
        v, m, f = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
        np.testing.assert_allclose(cross_motion(v, m), crm(v) @ m, atol=1e-14)
        # v x m by its definition: the derivative of a motion vector m carried by a frame moving
        # with v, [w x m_v + v_l x m_w; w x m_w] (Featherstone 2.9, Fossen order)
        w, vl = v[3:], v[:3]
        by_definition = np.concatenate((np.cross(w, m[:3]) + np.cross(vl, m[3:]), np.cross(w, m[3:])))
        np.testing.assert_allclose(cross_motion(v, m), by_definition, atol=1e-14)
        # v x* f by its definition, the rate of a force carried by the moving frame: [w x f; v x f + w x n]
        rate = np.concatenate((np.cross(w, f[:3]), np.cross(vl, f[:3]) + np.cross(w, f[3:])))
        np.testing.assert_allclose(crf(v) @ f, rate, atol=1e-14)
        # v x* is the dual of v x: power is conserved, (v x m) . f + m . (v x* f) = 0 (Featherstone 2.10)
        assert abs(cross_motion(v, m) @ f + m @ (crf(v) @ f)) < 1e-12
        # v x v = 0 and the bias force does no work on v (power of -v x* I v)
        np.testing.assert_allclose(cross_motion(v, v), 0.0, atol=1e-14)
        A = rng.normal(size=(6, 6))
        I = A @ A.T
        np.testing.assert_allclose(rigid_bias(I, v), -crf(v) @ I @ v, atol=1e-12)
        np.testing.assert_allclose(rigid_bias(I, v), coriolis_wrench(I, v), atol=1e-12)
        assert abs(v @ rigid_bias(I, v)) < 1e-10


CHAIN = ["revolute", "prismatic", "revolute", "prismatic"]


def test_motion_transform_is_the_joint_transform_and_velocity_of_a_point():
    """The Model's joint transforms against the description's own (R, p) of each link."""
    d = URVM.serial_chain(4, joint_types=CHAIN)
    m = Model(d)
    rng = np.random.default_rng(1)
    for i, link in enumerate(d.links, start=1):
        q = rng.uniform(-1, 1)
        R, p = link.transform(q)
        X = np.zeros((6, 6))
        E, p_model = joint_transform(m, i, q, X)
        np.testing.assert_allclose(E, R.T, atol=1e-15)
        np.testing.assert_allclose(p_model, p, atol=1e-15)
        np.testing.assert_allclose(X, motion_transform(R.T, p), atol=1e-15)
        # the child frame's velocity is the parent's point velocity v + w x p, rotated
        v = rng.normal(size=6)
        np.testing.assert_allclose((X @ v)[:3], R.T @ (v[:3] + np.cross(v[3:], p)), atol=1e-14)


def test_kinematics_velocity_products_are_v_cross_S_qd():
    d = URVM.serial_chain(4, joint_types=CHAIN)
    m = Model(d)
    data = Data(m)
    s = random_state(np.random.default_rng(2), 4, 4)
    kinematics(m, data, s)
    for i in range(1, 5):
        S = m.S[i] * s.qd[i - 1]
        np.testing.assert_allclose(data.c[i], cross_motion(data.v[i], S), atol=1e-14)
        np.testing.assert_allclose(data.v[i], data.X[i] @ data.v[i - 1] + S, atol=1e-14)


def test_rigid_inertia_matches_the_plant_and_shift_wrench():
    from model_helpers import make_plant

    from urvm_mj.plant.plant import rigid_inertia as plant_rigid_inertia
    p = make_plant()
    link = URVM.thesis().links[0]
    np.testing.assert_allclose(rigid_inertia(link.mass, link.com, link.inertia),
                               plant_rigid_inertia(p.model, p.model.body("link1").id), atol=1e-15)
    f = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    r = np.array([0.5, -0.2, 0.1])
    np.testing.assert_allclose(shift_wrench(f, r), np.concatenate((f[:3], f[3:] + np.cross(r, f[:3]))))


def test_quaternion_round_trip_including_half_turns():
    rng = np.random.default_rng(3)
    rots = [euler_to_rotation(rng.uniform(-np.pi, np.pi, 3)) for _ in range(50)]
    rots += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]), np.eye(3)]
    for R in rots:
        q = quat_of_rotation(R)
        assert abs(np.linalg.norm(q) - 1) < 1e-14 and q[0] >= 0
        np.testing.assert_allclose(quat_to_rotation(q), R, atol=1e-14)
