"""Model-based velocity control of Healey thrusters (thesis 6.3, eq 6.40-6.45, after Fossen & Fjellstad).

Per thruster, from the desired thrust tau_d, the measured propeller rate Omega and the open-loop
estimate u_a^e of the axial inflow (the plant's u_a is never read):

    u_a^e' = -(k4/k3) ubar^e |ubar^e| + tau_d / k3,   ubar^e = u_a^e - u0        (eq 6.40)
    Omega_d = g1^-1(tau_d, u_a^e)                                                (eq 6.43)
    i_a = k_m^-1 g2(Omega, u_a^e) + k_m^-1 k_fb (Omega - Omega_d)                (eq 6.44)
    v_a = r i_a + k_b Omega_d                                                    (eq 6.45)

With b_m = 0 (Appendix E.3) eq 4.29 gives r / k_m = kh / k2 and k_b = k1 / k2 (= 0.0619 V s/rad,
the listed k_b), so the law is written with the identified k1, k2, kh only (assumptions A4, A5).

Discrete time. With the law held for a period dt (zero-order hold), the rate error obeys
e_{k+1} = (exp(-k1 dt) - (1 - exp(-k1 dt)) kh |k_fb| / k1) e_k: k_fb = -1 (E.5, tuned with
continuous-time control) diverges for dt > ~0.1 ms (the factor is -16 at 1 ms). The driver
therefore applies, by default, the ZOH gain that places the discrete pole where the continuous
law puts it, exp(-(k1 + kh |k_fb|) dt) (pole matching); it tends to k_fb as dt -> 0, so the
thesis' law is the limit. ``discrete_gain=False`` applies k_fb literally.
"""
from dataclasses import dataclass

import numpy as np

from ..checks import scalar
from ..thrusters import propeller_loads

OMEGA_MAX = 1000.0   # rad/s: the bracket of g1^-1; ~600 N of thrust with the Appendix E propeller


class ThrustUnreachable(ValueError):
    """The desired thrust is outside g1(+-omega_max, u_a)."""


def _groups(params):
    """Indices of thrusters sharing one HealeyParams (one vectorised solve per group)."""
    out = {}
    for i, p in enumerate(params):
        out.setdefault(p, []).append(i)
    return [(p, np.array(ix)) for p, ix in out.items()]


def thrust_inverse(p, rho, thrust, ua, *, omega_max=OMEGA_MAX, tol=1e-9, names=None, max_iter=200):
    """Omega_d with g1(Omega_d, u_a) = thrust (eq 6.43), for arrays of thrusters sharing ``p``.

    g1 is strictly increasing in Omega at fixed u_a (tests check it over the operating range), so
    the root in [-omega_max, omega_max] is unique; it is bracketed by [0, +-omega_max] on the side
    where g1(0, u_a) - thrust points, and found by the Illinois (modified regula falsi) method,
    which keeps the bracket: the answer always satisfies |g1 - thrust| <= tol (1 + |thrust|).
    A thrust outside [g1(-omega_max, u_a), g1(omega_max, u_a)] raises ThrustUnreachable.
    """
    T = np.atleast_1d(np.asarray(thrust, dtype=float))
    ua = np.broadcast_to(np.asarray(ua, dtype=float), T.shape).copy()
    if not (np.all(np.isfinite(T)) and np.all(np.isfinite(ua))):
        raise ValueError(f"thrust_inverse: thrust {T.tolist()} and u_a {ua.tolist()} must be finite")
    g = lambda w: propeller_loads(p, rho, w, ua)[0] - T   # noqa: E731
    f0 = g(np.zeros_like(T))
    side = np.where(f0 < 0.0, 1.0, -1.0)                  # root lies at Omega > 0 iff g1(0) < thrust
    a, b = np.zeros_like(T), side * omega_max
    fa, fb = f0, g(b)
    bad = np.sign(fb) == np.sign(fa)
    bad &= fa != 0.0
    if np.any(bad):
        i = int(np.argmax(bad))
        lo, hi = propeller_loads(p, rho, np.array([-omega_max, omega_max]), ua[i])[0]
        who = f"thruster {names[i]!r}" if names is not None else f"thruster #{i}"
        raise ThrustUnreachable(f"{who}: thrust {T[i]:.6g} N is unreachable with u_a = {ua[i]:.6g} m/s and "
                                f"|Omega| <= {omega_max:g} rad/s (reachable: [{lo:.6g}, {hi:.6g}] N)")
    tol_f = tol * (1.0 + np.abs(T))
    done = np.abs(fa) <= tol_f
    b = np.where(done, a, b)
    fb = np.where(done, fa, fb)
    for _ in range(max_iter):
        done = np.abs(fb) <= tol_f
        if np.all(done):
            return b
        den = fb - fa
        c = np.where(den != 0.0, b - fb * (b - a) / np.where(den != 0.0, den, 1.0), 0.5 * (a + b))
        c = np.where(done, b, c)
        fc = g(c)
        flip = np.sign(fc) != np.sign(fb)
        a = np.where(flip, b, a)
        fa = np.where(flip, fb, 0.5 * fa)                  # Illinois: halve the stale end's value
        b, fb = c, fc
    raise RuntimeError(f"thrust_inverse: no convergence after {max_iter} iterations for thrust {T.tolist()}, "
                       f"u_a {ua.tolist()} (residual {fb.tolist()} N)")


def zoh_feedback_gain(p, k_fb, dt):
    """The rate-feedback gain that, held for dt, puts the discrete pole at exp(-(k1 + kh |k_fb|) dt)."""
    if dt is None or dt == 0.0:
        return k_fb
    a = p.k1
    target = np.exp(-(a + p.kh * abs(k_fb)) * dt)
    if a > 0:
        decay = np.exp(-a * dt)
        g = (decay - target) * a / ((1.0 - decay) * p.kh)
    else:
        g = (1.0 - target) / (p.kh * dt)
    return -g if k_fb < 0 else g


@dataclass
class ThrustController:
    """Per-thruster thrust -> armature voltage (eq 6.40-6.45) with its open-loop u_a observer.

    params: one HealeyParams per thruster; rho: fluid density; period: the hold time of the
    voltages (s), used to integrate the observer and for the ZOH feedback gain;
    voltage_limit: |v_a| clip (V) or None.
    """
    params: tuple
    rho: float
    names: tuple = None
    k_fb: float = -1.0
    period: float = 0.001
    voltage_limit: float = None
    discrete_gain: bool = True
    omega_max: float = OMEGA_MAX

    def __post_init__(self):
        self.params = tuple(self.params)
        h = len(self.params)
        if self.names is None:
            self.names = tuple(f"thruster{i}" for i in range(h))
        if len(self.names) != h:
            raise ValueError(f"ThrustController: {len(self.names)} names for {h} thrusters")
        if not self.k_fb < 0:
            raise ValueError(f"ThrustController: k_fb must be < 0 (eq 6.44), got {self.k_fb}")
        if not (self.period is None or self.period > 0):
            raise ValueError(f"ThrustController: period must be > 0 s or None, got {self.period}")
        if self.voltage_limit is not None:
            self.voltage_limit = scalar(self.voltage_limit, "ThrustController: voltage_limit (V, or None)",
                                        positive=True)
        self._groups = _groups(self.params)
        dt = self.period if self.discrete_gain else None
        self._gain = np.array([zoh_feedback_gain(p, self.k_fb, dt) for p in self.params])
        self._k1 = np.array([p.k1 for p in self.params])
        self._k2 = np.array([p.k2 for p in self.params])
        self._kh = np.array([p.kh for p in self.params])
        self._k3 = np.array([p.k3 for p in self.params])
        self._k4 = np.array([p.k4 for p in self.params])
        self.reset()

    @property
    def n(self):
        return len(self.params)

    @property
    def feedback_gain(self):
        """The speed-error gain applied per thruster (k_fb, or its zero-order-hold equivalent); a copy."""
        return self._gain.copy()

    def reset(self, ua_est=None):
        self.ua_est = np.zeros(self.n) if ua_est is None else np.array(ua_est, dtype=float).reshape(self.n)
        self._t = None
        self._tau_d = np.zeros(self.n)
        self._u0 = np.zeros(self.n)
        self.last = {"thrust_cmd": np.zeros(self.n), "ua_est": self.ua_est.copy(),
                     "omega_d": np.zeros(self.n),
                     "voltage": np.zeros(self.n)}

    def _ua_dot(self, ua):
        ub = ua - self._u0
        return (-self._k4 * ub * np.abs(ub) + self._tau_d) / self._k3       # eq 6.40

    def _observe(self, t):
        """Advance u_a^e to t with the thrust demand held since the last call (RK4, steps <= 1 ms)."""
        if self._t is None:
            self._t = t
            return
        span = t - self._t
        if span < 0:
            raise ValueError(f"ThrustController: time went backwards ({self._t} -> {t}); call reset()")
        n = int(np.ceil(span / 0.001 - 1e-9)) if span > 0 else 0
        u = self.ua_est
        for _ in range(n):   # classic RK4; its stages are d1..d4 (k1..k4 are Healey's parameters here)
            h = span / n
            d1 = self._ua_dot(u)
            d2 = self._ua_dot(u + 0.5 * h * d1)
            d3 = self._ua_dot(u + 0.5 * h * d2)
            d4 = self._ua_dot(u + h * d3)
            u = u + h / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)
        self.ua_est, self._t = u, t

    def omega_desired(self, thrust_cmd, ua):
        out = np.empty(self.n)
        for p, ix in self._groups:
            out[ix] = thrust_inverse(p, self.rho, thrust_cmd[ix], ua[ix], omega_max=self.omega_max,
                                     names=[self.names[i] for i in ix])
        return out

    def __call__(self, thrust_cmd, omega, t, u0=None):
        """Voltages for thrust_cmd (N) given measured omega (rad/s) at time t.

        u0: each shroud's axial speed relative to the water (m/s; eq 4.44), from the measured
        vehicle velocity and the known current; None = 0.
        """
        thrust_cmd = np.asarray(thrust_cmd, dtype=float).reshape(self.n)
        omega = np.asarray(omega, dtype=float).reshape(self.n)
        self._observe(float(t))
        self._u0 = np.zeros(self.n) if u0 is None else np.asarray(u0, dtype=float).reshape(self.n)
        self._tau_d = thrust_cmd
        ua = self.ua_est
        wd = self.omega_desired(thrust_cmd, ua)
        g2 = np.empty(self.n)
        for p, ix in self._groups:
            g2[ix] = propeller_loads(p, self.rho, omega[ix], ua[ix])[1]
        # eq 6.44-6.45 with r/k_m = kh/k2 and k_b = k1/k2 (b_m = 0, eq 4.29)
        v = (self._kh / self._k2) * (g2 + self._gain * (omega - wd)) + (self._k1 / self._k2) * wd
        if self.voltage_limit is not None:
            v = np.clip(v, -self.voltage_limit, self.voltage_limit)
        self.last = {"thrust_cmd": thrust_cmd.copy(), "ua_est": ua.copy(), "omega_d": wd, "voltage": v}
        return v
