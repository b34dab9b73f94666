"""A small spatial-algebra module (Featherstone's spatial_v2, thesis ch. 3), in Fossen order.

Spatial vectors here are **linear first**, like the rest of urvm-mj and the shared force laws:
a motion vector is [v; w] (the thesis' [w; v] with its blocks swapped), a force vector
[f; n]. Keeping one order inside the model means the hydrodynamic wrenches of
``urvm_mj.hydro`` plug in without any reordering; the thesis' angular-first equations map
to these by swapping the 3x3 blocks.

Coordinate transform from frame A to frame B, where B's origin sits at p (A coordinates) and
E rotates A coordinates into B coordinates (E = R_B^T R_A):

    motion  X = [[E, -E p~], [0, E]]         v_B = X v_A           (thesis eq 3.1-3.2)
    force   X^T maps a force at B to A:      f_A = X^T f_B         (thesis eq 3.18-3.19)
"""
import numpy as np

from ..spatial3 import cross, skew


def motion_transform(E, p, out=None):
    """X = [[E, -E p~], [0, E]] (eq 3.1 in Fossen order). ``out``: a 6x6 array to fill."""
    X = np.zeros((6, 6)) if out is None else out
    X[:3, :3] = E
    X[:3, 3:] = -E @ skew(p)
    X[3:, 3:] = E
    X[3:, :3] = 0.0
    return X


def crm(v):
    """Motion cross product matrix: crm(v) @ m = v x m = [w x m_v + v_l x m_w; w x m_w]."""
    vl, w = skew(v[:3]), skew(v[3:])
    out = np.zeros((6, 6))
    out[:3, :3] = w
    out[:3, 3:] = vl
    out[3:, 3:] = w
    return out


def cross_motion(v, m):
    """v x m for spatial motion vectors (Fossen order): the velocity-product acceleration.
    Plain float arithmetic: this runs once per body per ABA call."""
    a, b, c, w0, w1, w2 = v.tolist()
    x, y, z, p, q, r = m.tolist()
    return np.array((w1 * z - w2 * y + b * r - c * q, w2 * x - w0 * z + c * p - a * r,
                     w0 * y - w1 * x + a * q - b * p,
                     w1 * r - w2 * q, w2 * p - w0 * r, w0 * q - w1 * p))


def rigid_bias(I, v):
    """-v x* (I v): the velocity-product (Coriolis/centripetal) term of a rigid body's bias force,
    thesis beta_i of eq 5.4/5.9 with the sign of assumption A2, at the frame origin. Plain
    float arithmetic: this runs once per body per ABA call."""
    p = (I @ v).tolist()
    a, b, c, w0, w1, w2 = v.tolist()
    return np.array((w2 * p[1] - w1 * p[2], w0 * p[2] - w2 * p[0], w1 * p[0] - w0 * p[1],
                     c * p[1] - b * p[2] + w2 * p[4] - w1 * p[5],
                     a * p[2] - c * p[0] + w0 * p[5] - w2 * p[3],
                     b * p[0] - a * p[1] + w1 * p[3] - w0 * p[4]))


def crf(v):
    """Force cross product matrix: crf(v) = -crm(v)^T; crf(v) @ f = v x* f."""
    return -crm(v).T


def rigid_inertia(mass, com, inertia_com):
    """6x6 spatial inertia at the frame origin (Fossen order) of a body with ``mass``, centre of
    mass ``com`` and 3x3 rotational inertia ``inertia_com`` about the CoM (thesis eq 3.18: the
    first mass moment h = m c enters the off-diagonal blocks, I_a = I_c - m c~ c~ by Steiner)."""
    S = skew(com)
    return np.block([[mass * np.eye(3), -mass * S], [mass * S, np.asarray(inertia_com) - mass * S @ S]])


def shift_wrench(wrench, r):
    """The same wrench [f; n] referred to a point displaced by -r: n + r x f.
    Use r = (point of application) - (new reference point)."""
    f = wrench[:3]
    return np.concatenate((f, wrench[3:] + cross(r, f)))


def quat_of_rotation(R):
    """[w x y z] unit quaternion of a rotation matrix (Shepperd's method, any rotation)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cands = (tr, R[0, 0], R[1, 1], R[2, 2])
    k = int(np.argmax(cands))
    if k == 0:
        w = 0.5 * np.sqrt(1.0 + tr)
        q = (w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w))
    elif k == 1:
        x = 0.5 * np.sqrt(1.0 + 2 * R[0, 0] - tr)
        q = ((R[2, 1] - R[1, 2]) / (4 * x), x, (R[0, 1] + R[1, 0]) / (4 * x), (R[0, 2] + R[2, 0]) / (4 * x))
    elif k == 2:
        y = 0.5 * np.sqrt(1.0 + 2 * R[1, 1] - tr)
        q = ((R[0, 2] - R[2, 0]) / (4 * y), (R[0, 1] + R[1, 0]) / (4 * y), y, (R[1, 2] + R[2, 1]) / (4 * y))
    else:
        z = 0.5 * np.sqrt(1.0 + 2 * R[2, 2] - tr)
        q = ((R[1, 0] - R[0, 1]) / (4 * z), (R[0, 2] + R[2, 0]) / (4 * z), (R[1, 2] + R[2, 1]) / (4 * z), z)
    q = np.array(q)
    return q / np.linalg.norm(q) * (1.0 if q[0] >= 0 else -1.0)
