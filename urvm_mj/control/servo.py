"""A joint position servo: what drives the arm of a real vehicle-manipulator (the Reach Alpha 5 of
the Hinsdale trials is position-controlled), so a measured joint-angle series can be replayed
through the plant while the plant's hydrodynamics act on the links.

Per joint i, from the measured q, qd and the target (q_ref, qd_ref), every control period dt:

    e    = q_ref - q
    s    = s + e dt                         (anti-windup: not while that pushes the output further
                                             into saturation, and |ki s| <= tau_max)
    tau  = sat_{+-tau_max}( kp e + kd (qd_ref - qd) + ki s )

The servo sees measurements only (the controller's door): it keeps its integral state between
calls and nothing else. ``JointServo.tuned`` picks the gains of a critically damped second-order
loop on a joint of effective inertia I (kp = I w^2, kd = 2 I w, ki = kp w / 10) and refuses a
bandwidth that the sampled loop cannot hold (w dt >= 0.5).

The compiled pool replay (urvm_mj/native/src/urvm_replay.c) computes ``torque`` in C with the same
operations in the same order; keep the two in step (the equality is
tests/experiments/test_pool_replay.py::test_compiled_servo_equals_joint_servo_in_saturation).
"""
import numpy as np

from ..checks import scalar, vector

# w dt above this, a critically damped continuous design is no longer one when sampled
MAX_BANDWIDTH_STEP = 0.5


class JointServo:
    """PID position servo with torque limits for n joints (gains per joint)."""

    def __init__(self, kp, kd, tau_max, *, ki=None, dt):
        n = 1 if isinstance(kp, (str, bytes, dict)) else int(np.size(kp))   # vector() refuses those
        self.kp = vector(kp, n, "servo kp (N m/rad)", nonneg=True)
        self.kd = vector(kd, n, "servo kd (N m s/rad)", nonneg=True)
        self.ki = vector(ki, n, "servo ki (N m/(rad s))", nonneg=True)
        self.tau_max = vector(tau_max, n, "servo tau_max (N m)", positive=True)
        self.dt = scalar(dt, "servo dt (s)", positive=True)
        if not np.any(self.kp > 0):
            raise ValueError(f"servo kp = {self.kp.tolist()}: at least one joint needs a position gain")
        self.n = n
        self._s = np.zeros(n)

    @classmethod
    def tuned(cls, inertia, bandwidth_hz, tau_max, *, dt, integral=True):
        """Critically damped gains for joints of effective inertia ``inertia`` (kg m^2, e.g. the
        diagonal of the mass matrix with added mass) and closed-loop natural frequency
        ``bandwidth_hz``; ki = kp w / 10 (a slow integral that removes the gravity offset)."""
        inertia = np.atleast_1d(np.asarray(inertia, dtype=float))
        n = inertia.size
        inertia = vector(inertia, n, "servo inertia (kg m^2)", positive=True)
        f = vector(np.broadcast_to(np.asarray(bandwidth_hz, dtype=float), (n,)), n, "servo bandwidth (Hz)",
                   positive=True)
        dt = scalar(dt, "servo dt (s)", positive=True)
        w = 2.0 * np.pi * f
        if np.any(w * dt >= MAX_BANDWIDTH_STEP):
            raise ValueError(f"servo bandwidth {f.tolist()} Hz is too high for dt = {dt:g} s (w dt = "
                             f"{(w * dt).tolist()}, must be < {MAX_BANDWIDTH_STEP}): lower it or the step")
        kp = inertia * w ** 2
        ki = kp * w / 10.0 if integral else None
        return cls(kp, 2.0 * inertia * w, np.broadcast_to(tau_max, (n,)), ki=ki, dt=dt)

    def reset(self):
        self._s[:] = 0.0

    @property
    def integral(self):
        return self._s.copy()

    def torque(self, q, qd, q_ref, qd_ref=None):
        """The joint torques for this control period (advances the integral state)."""
        n = self.n
        q = vector(q, n, "servo q (measured joint angles, rad)", default_zero=False)
        qd = vector(qd, n, "servo qd (measured joint rates, rad/s)", default_zero=False)
        q_ref = vector(q_ref, n, "servo q_ref (target joint angles, rad)", default_zero=False)
        qd_ref = vector(qd_ref, n, "servo qd_ref (target joint rates, rad/s)")
        e = q_ref - q
        pd = self.kp * e + self.kd * (qd_ref - qd)
        s_new = self._s + e * self.dt
        raw = pd + self.ki * s_new
        tau = np.clip(raw, -self.tau_max, self.tau_max)
        # integrate only where that does not push further into saturation (conditional integration)
        keep = (raw == tau) | (np.sign(e) != np.sign(raw))
        s_new = np.where(keep, s_new, self._s)
        # and the integral term alone never beyond the limit (it may wind while the PD part saturates)
        bound = np.divide(self.tau_max, self.ki, out=np.full(self.n, np.inf), where=self.ki > 0)
        self._s = np.clip(s_new, -bound, bound)
        return np.clip(pd + self.ki * self._s, -self.tau_max, self.tau_max)
