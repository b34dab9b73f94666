"""Healey et al.'s thruster model (thesis 4.3, eq 4.22-4.45; 5.17-5.26).

States per thruster: propeller rate Omega (rad/s) and axial inflow speed u_a (m/s).
Input: armature voltage v_a (V). All functions broadcast over arrays of thrusters.

Four-quadrant mapping with atan2 (assumption A12). With phi = atan2(u_a, u_p), eq 4.33
(Omega > 0) and eq 4.34 (Omega < 0) both reduce to alpha_e = pi/2 - p - phi (mod 2 pi),
and eq 4.38 to theta = phi. This is continuous through Omega = 0 (the thesis' alpha_e = 0
there, eq 5.18c, would make the loads jump), finite for every (Omega, u_a), and exactly odd:
(Omega, u_a) -> (-Omega, -u_a) turns phi into phi + pi, leaves v^2 and 2 alpha_e unchanged
and flips R_theta, so thrust and torque change sign.
"""
from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class HealeyParams:
    """Thruster parameters (Appendix E.3). assumptions A4, A5: k1..k4, kh as identified by
    Healey; prop_radius 0.0381 m (the same number the thesis also uses as armature resistance)."""
    k1: float = 70.15            # 1/s, back-emf + damping (eq 4.29)
    k2: float = 1133.2           # rad/(V s^2), voltage gain (eq 4.29)
    kh: float = 17790.0          # 1/(kg m^2), inverse shaft inertia (eq 4.29)
    k3: float = 0.954            # kg/m, rho a l_gamma (eq 4.42)
    k4: float = 0.910            # kg/m^2, rho a dbeta (eq 4.43)
    prop_radius: float = 0.0381  # m, R in u_p = 0.7 R Omega / n_gr (eq 4.32)
    gear_ratio: float = 2.0      # n_gr
    pitch: float = np.pi / 6     # rad, p
    tunnel_area: float = 0.00445  # m^2, a
    cl_max: float = 1.75
    cd_max: float = 1.2

    ORDER = ("k1", "k2", "kh", "k3", "k4", "prop_radius", "gear_ratio", "pitch",
             "tunnel_area", "cl_max", "cd_max")

    @classmethod
    def from_vector(cls, values, where="thruster parameters"):
        v = np.asarray(values, dtype=float).ravel()
        if v.size != len(cls.ORDER):
            raise ValueError(f"{where}: expected {len(cls.ORDER)} numbers "
                             f"({' '.join(cls.ORDER)}), got {v.size}")
        p = cls(*map(float, v))
        p.validate(where)
        return p

    def as_vector(self):
        return np.array([getattr(self, n) for n in self.ORDER])

    def validate(self, where="thruster parameters"):
        for f in fields(self):
            val = getattr(self, f.name)
            if not np.isfinite(val):
                raise ValueError(f"{where}: {f.name} = {val} is not finite")
        for name in ("k2", "kh", "k3", "prop_radius", "gear_ratio", "tunnel_area"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{where}: {name} = {getattr(self, name)} must be > 0")
        for name in ("k1", "k4", "cl_max", "cd_max"):
            if getattr(self, name) < 0:
                raise ValueError(f"{where}: {name} = {getattr(self, name)} must be >= 0")


def propeller_loads(p: HealeyParams, rho, omega, ua):
    """Thrust tau and shaft load torque tau_L from (Omega, u_a) (eq 4.31-4.40, 5.17-5.23).

    Returns (thrust, tau_L). These are the thesis' g1(Omega, u_a) and g2(Omega, u_a) (eq 6.41-6.42).
    """
    omega = np.asarray(omega, dtype=float)
    ua = np.asarray(ua, dtype=float)
    up = 0.7 * p.prop_radius * omega / p.gear_ratio          # eq 4.32
    # Evaluate on the half plane u_p >= 0 and negate back: odd symmetry then holds bit for bit
    # (atan2(-y, -x) = atan2(y, x) - pi is not exact in floating point).
    sgn = np.where((up < 0) | ((up == 0) & (ua < 0)), -1.0, 1.0)
    up, ua = sgn * up, sgn * ua
    v2 = up * up + ua * ua                                     # eq 4.31
    phi = np.arctan2(ua, up)
    alpha = 0.5 * np.pi - p.pitch - phi                        # eq 4.33/4.34
    q = 0.5 * rho * v2 * p.tunnel_area
    lift = q * p.cl_max * np.sin(2.0 * alpha)                  # eq 4.35
    drag = q * p.cd_max * (1.0 - np.cos(2.0 * alpha))          # eq 4.36
    c, s = np.cos(phi), np.sin(phi)                            # theta = phi, eq 4.38
    thrust = sgn * (c * lift - s * drag)                       # eq 4.39
    fp = sgn * (s * lift + c * drag)
    tau_l = 0.7 * p.prop_radius * fp                           # eq 4.40
    return thrust, tau_l


def thruster_derivatives(p: HealeyParams, rho, omega, ua, voltage, u0):
    """(Omega_dot, u_a_dot, thrust) for armature voltage v_a and shroud axial speed u0.

    u0: the shroud's speed along the thruster axis relative to the water (eq 4.44 with the
    current included, assumption A13). eq 5.25 uses v_a (assumption A3):
        Omega_dot = -k1 Omega + k2 v_a - kh tau_L                (eq 4.30 / 5.25)
        u_a_dot   = -(k4/k3) ubar |ubar| + tau / k3,  ubar = u_a - u0   (eq 4.41 / 5.26)
    """
    thrust, tau_l = propeller_loads(p, rho, omega, ua)
    ubar = np.asarray(ua, dtype=float) - u0
    omega = np.asarray(omega, dtype=float)
    omega_dot = -p.k1 * omega + p.k2 * np.asarray(voltage, dtype=float) - p.kh * tau_l
    ua_dot = (-p.k4 * ubar * np.abs(ubar) + thrust) / p.k3
    return omega_dot, ua_dot, thrust
