"""The URVM state (thesis u_s, eq 5.1) in Fossen order, and the attitude conversions at the door.

eta = [x y z phi theta psi] (world frame, z down; ZYX Euler angles, eq 2.1-2.3),
nu = [u v w p q r] (body frame), q and qd the joint positions and rates,
omega and ua the thruster propeller rates and axial inflow speeds.
"""
from dataclasses import dataclass, field

import numpy as np


def _arr(x):
    return np.array(x, dtype=float).reshape(-1)


@dataclass(frozen=True)
class State:
    """A snapshot of the URVM state. Arrays are copies; the State never aliases MjData."""
    t: float = 0.0
    eta: np.ndarray = field(default_factory=lambda: np.zeros(6))
    nu: np.ndarray = field(default_factory=lambda: np.zeros(6))
    q: np.ndarray = field(default_factory=lambda: np.zeros(0))
    qd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    omega: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ua: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self):
        for name in ("eta", "nu", "q", "qd", "omega", "ua"):
            a = _arr(getattr(self, name))
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        for name, n in (("eta", 6), ("nu", 6)):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"State.{name} must have {n} entries, got {getattr(self, name).shape[0]}")
        if self.q.shape != self.qd.shape:
            raise ValueError(f"State.q and State.qd differ in length: {self.q.size} vs {self.qd.size}")
        if self.omega.shape != self.ua.shape:
            raise ValueError(f"State.omega and State.ua differ in length: {self.omega.size} vs "
                             f"{self.ua.size}")
        for name in ("t", "eta", "nu", "q", "qd", "omega", "ua"):
            v = np.asarray(getattr(self, name))
            if not np.all(np.isfinite(v)):
                raise ValueError(f"State.{name} is not finite: {v.tolist()}")

    def __reduce__(self):
        # through the constructor, so an unpickled State is validated and read-only like any other
        return (State, (self.t, self.eta, self.nu, self.q, self.qd, self.omega, self.ua))

    @property
    def rotation(self):
        """Body-to-world rotation R (eq 2.3)."""
        return euler_to_rotation(self.eta[3:])

    def as_vector(self):
        """[t, eta, nu, q, qd, omega, ua] flattened (for saving and bit-exact comparisons)."""
        return np.concatenate(([self.t], self.eta, self.nu, self.q, self.qd, self.omega, self.ua))


def euler_to_rotation(rpy):
    """R = Rz(psi) Ry(theta) Rx(phi), body to world (eq 2.1-2.3)."""
    phi, theta, psi = rpy
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array([
        [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * st * cf],
        [sp * ct, cp * cf + sp * st * sf, -cp * sf + sp * st * cf],
        [-st, ct * sf, ct * cf],
    ])


def euler_to_quat(rpy):
    """MuJoCo quaternion [w x y z] of the ZYX Euler angles [phi theta psi]."""
    phi, theta, psi = 0.5 * np.asarray(rpy, dtype=float)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array([
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    ])


# |cos theta| below which psi is taken as 0 (gimbal lock): there only phi - psi (theta = pi/2) or
# phi + psi (theta = -pi/2) is defined, and phi carries it all. The attitude error of that choice is
# at most pi |cos theta|, so the bound sits at rounding level (R of theta = +-pi/2 exactly, made
# from a quaternion, has |cos theta| ~ 1e-16)
GIMBAL_LOCK = 1e-15


def _euler(R00, R01, R02, R10, R11, R12, R20):
    """[phi theta psi] (ZYX) from the entries of R, elementwise (scalars or arrays alike).

    theta = atan2(-R20, |cos theta|) is well conditioned everywhere (arcsin is not near +-pi/2);
    psi = atan2(R10, R00), or 0 at gimbal lock; phi is then solved from the entries that stay
    well defined at the singularity, sin phi = s_psi R02 - c_psi R12 and cos phi = c_psi R11 -
    s_psi R01 (expand Rz(psi) Ry(theta) Rx(phi)), so euler_to_rotation of the result is R to
    rounding for every R, including theta = +-pi/2 exactly (set_state(p.state) keeps the attitude)."""
    # numpy's transcendental ufuncs give the same bits for a scalar as for an array element (its
    # SIMD loops), math's do not: keep np.* here, whatever the arguments are
    c = np.hypot(R00, R10)
    if np.ndim(c):     # a batch: into one (..., 3) array, few numpy calls
        out = np.empty(c.shape + (3,))
        np.arctan2(-R20, c, out=out[..., 1])
        psi = out[..., 2]
        np.arctan2(R10, R00, out=psi)
        psi[c < GIMBAL_LOCK] = 0.0
        sp, cp = np.sin(psi), np.cos(psi)
        np.arctan2(sp * R02 - cp * R12, cp * R11 - sp * R01, out=out[..., 0])
        return out
    theta = np.arctan2(-R20, c)
    psi = 0.0 if c < GIMBAL_LOCK else np.arctan2(R10, R00)
    sp, cp = np.sin(psi), np.cos(psi)
    phi = np.arctan2(sp * R02 - cp * R12, cp * R11 - sp * R01)
    return np.array([phi, theta, psi])


def rotation_to_euler(R):
    """[phi theta psi] of a rotation matrix (ZYX); theta in [-pi/2, pi/2], psi = 0 at gimbal lock."""
    R = np.asarray(R, dtype=float)
    return _euler(R[..., 0, 0], R[..., 0, 1], R[..., 0, 2], R[..., 1, 0], R[..., 1, 1], R[..., 1, 2],
                  R[..., 2, 0])


def free_joint_to_fossen(qpos, qvel):
    """(eta, nu) from a free joint's MuJoCo qpos [x y z qw qx qy qz] and qvel [world linear; body
    angular], vectorised over leading axes. One elementwise formula for a single state
    (``Plant.state``) and a batch of trajectories (``run_batch``), so the two agree bit for bit:
    R from the normalised quaternion, eta = [p; euler(R)], nu = [R^T v; w]. A single state runs
    the arithmetic on Python floats (IEEE, the same bits as numpy's elementwise loops, ~5x faster
    than numpy on 0-d arrays: Plant.state is on the step's hot path); a batch runs the same
    operations on stacked columns (``_fossen_batch``: few numpy calls for a batched env's step)."""
    qpos = np.asarray(qpos, dtype=float)
    qvel = np.asarray(qvel, dtype=float)
    if qpos.ndim != 1:
        return _fossen_batch(qpos, qvel)
    (w, x, y, z), (v0, v1, v2) = qpos[3:7].tolist(), qvel[:3].tolist()
    n = float(np.sqrt(w * w + x * x + y * y + z * z))
    w, x, y, z = w / n, x / n, y / n, z / n
    R00, R01, R02 = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    R10, R11, R12 = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    R20, R21, R22 = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    l0 = R00 * v0 + R10 * v1 + R20 * v2
    l1 = R01 * v0 + R11 * v1 + R21 * v2
    l2 = R02 * v0 + R12 * v1 + R22 * v2
    e = _euler(R00, R01, R02, R10, R11, R12, R20)
    p, w3 = qpos[:3].tolist(), qvel[3:6].tolist()
    return (np.array((p[0], p[1], p[2], e[0], e[1], e[2])),
            np.array((l0, l1, l2, w3[0], w3[1], w3[2])))


# R's entries (row major) as 1 - 2 (a b + c d) on the diagonal and 2 (a b +- c d) off it: the flat
# indices of a b and c d in the (4 x 4) products of [w x y z], and the sign; the float path's
# expressions, entry for entry (a - b is a + (-b) in IEEE arithmetic, signed zeros included)
_R_PRODUCTS = np.array([[10, 6, 7, 6, 5, 11, 7, 11, 5],
                        [15, 12, 8, 12, 15, 4, 8, 4, 10]])
_R_SIGN = np.array([1.0, -1.0, 1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0])


def unit_quaternion(q):
    """q / |q| over the last axis, |q| summed as w^2 + x^2 + y^2 + z^2 in that order: the same bits
    for one quaternion (Python floats, faster on one) and for each row of a batch (no BLAS reduction)."""
    if q.ndim == 1:
        w, x, y, z = q.tolist()
        return q / np.sqrt(w * w + x * x + y * y + z * z)
    qq = q * q
    return q / np.sqrt(qq[..., 0] + qq[..., 1] + qq[..., 2] + qq[..., 3])[..., None]


def _fossen_batch(qpos, qvel):
    """``free_joint_to_fossen``'s operations on a batch, entry for entry those of one state."""
    u = unit_quaternion(qpos[..., 3:7])
    lead = u.shape[:-1]
    uu = np.take((u[..., :, None] * u[..., None, :]).reshape(lead + (16,)), _R_PRODUCTS, axis=-1)
    t = 2 * (uu[..., 0, :] + uu[..., 1, :] * _R_SIGN)
    t[..., ::4] = 1 - t[..., ::4]
    R = t.reshape(lead + (3, 3))
    rv = R * qvel[..., :3, None]                     # R_ij v_i: l_j = R_0j v0 + R_1j v1 + R_2j v2
    eta, nu = np.empty(qpos.shape[:-1] + (6,)), np.empty(qpos.shape[:-1] + (6,))
    np.add(rv[..., 0, :], rv[..., 1, :], out=nu[..., :3])
    nu[..., :3] += rv[..., 2, :]
    nu[..., 3:] = qvel[..., 3:6]
    eta[..., :3] = qpos[..., :3]
    eta[..., 3:] = _euler(t[..., 0], t[..., 1], t[..., 2], t[..., 3], t[..., 4], t[..., 5], t[..., 6])
    return eta, nu


def components(x):
    """The entries of ``x`` along its last axis: Python floats for one vector (IEEE arithmetic: the
    bits of numpy's elementwise loops, several times faster than numpy scalars), columns for a batch.
    With ``ufunc``, a formula written once gives one state and a batch of states the same bits."""
    return x.tolist() if x.ndim == 1 else [x[..., i] for i in range(x.shape[-1])]


def ufunc(f, x):
    """numpy's transcendental ufunc ``f`` (the same bits for a scalar as for an array element; math's
    are not), a float back for a float."""
    return float(f(x)) if isinstance(x, float) else f(x)


def quat_to_rotation(quat):
    """Rotation matrix of a MuJoCo [w x y z] quaternion (normalised here)."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
