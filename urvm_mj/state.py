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
            raise ValueError(f"State.omega and State.ua differ in length: {self.omega.size} vs {self.ua.size}")
        for name in ("t", "eta", "nu", "q", "qd", "omega", "ua"):
            v = np.asarray(getattr(self, name))
            if not np.all(np.isfinite(v)):
                raise ValueError(f"State.{name} is not finite: {v.tolist()}")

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


def rotation_to_euler(R):
    """[phi theta psi] of a rotation matrix (ZYX); theta in [-pi/2, pi/2]."""
    theta = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    phi = np.arctan2(R[2, 1], R[2, 2])
    psi = np.arctan2(R[1, 0], R[0, 0])
    return np.array([phi, theta, psi])


def quat_to_rotation(quat):
    """Rotation matrix of a MuJoCo [w x y z] quaternion (normalised here)."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
