"""Action bounds of the environments, derived from the thrusters rather than typed in.

The thesis gives no voltage limit (its thruster test, 4.3, steps 10 V) and no joint-torque limit
(its pilot, 5.3.2, applies 2.5 N m). The environments use

    VOLTAGE_LIMIT = 24 V   a common supply for small ROV thrusters; 2.4x the thesis' step
    TORQUE_LIMIT  = 5 N m  2x the pilot's largest torque

and bound the body-wrench action by what the thrusters deliver at VOLTAGE_LIMIT in still water
(``wrench_bounds``).
"""
import numpy as np

from ..thrusters import propeller_loads

VOLTAGE_LIMIT = 24.0
TORQUE_LIMIT = 5.0


def _bisect(f, lo, hi, n=200):
    """Root of a scalar f with f(lo) < 0 < f(hi), to machine precision (deterministic)."""
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if f(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def steady_thrust(params, rho, voltage):
    """Steady-state thrust (N) of a Healey thruster (eq 4.30, 4.41) held at ``voltage`` in still
    water with the vehicle at rest (u0 = 0).

    At steady state u_a_dot = 0 gives thrust(Omega, u_a) = k4 u_a |u_a| and Omega_dot = 0 gives
    k2 v_a = k1 Omega + kh tau_L(Omega, u_a). Thrust and tau_L are quadratic forms in (Omega, u_a)
    whose direction only depends on u_a / Omega, so the steady inflow ratio c = u_a / Omega is
    one constant of the thruster, and then k2 v_a = k1 Omega + kh tau_L(1, c) Omega^2.
    Odd in the voltage, like the model.
    """
    v = float(voltage)
    if not np.isfinite(v):
        raise ValueError(f"steady_thrust: voltage = {voltage!r} is not finite")
    if v == 0.0:
        return 0.0
    if v < 0.0:
        return -steady_thrust(params, rho, -v)

    def residual(c):   # thrust - k4 u_a^2 at Omega = 1, u_a = c: decreasing in c
        thrust, _ = propeller_loads(params, rho, 1.0, c)
        return -(float(thrust) - params.k4 * c * abs(c))

    hi = 1.0
    while residual(hi) < 0.0:
        hi *= 2.0
    c = _bisect(residual, 0.0, hi)
    _, tau_l = propeller_loads(params, rho, 1.0, c)
    a, b = params.kh * float(tau_l), params.k1     # a Omega^2 + b Omega - k2 v = 0
    omega = (2.0 * params.k2 * v) / (b + np.sqrt(b * b + 4.0 * a * params.k2 * v))
    thrust, _ = propeller_loads(params, rho, omega, c * omega)
    return float(thrust)


def wrench_bounds(thruster_map, max_thrust, axes=(0, 1, 5), allocate=None):
    """Half-widths b of the largest box of body wrenches on ``axes`` (default X, Y, N), scaled
    like each axis' own capability, whose every point the allocation delivers with
    |T_j| <= max_thrust_j.

    allocate: the linear allocation in use, a callable 6-wrench -> thrusts (e.g. the driver's
    ``allocate``); None = the pseudo-inverse of ``thruster_map``. With P its matrix on ``axes``
    (h x k), axis i alone reaches c_i = min_j max_thrust_j / |P_ji|; the box b = s c is feasible
    iff max_j sum_i |P_ji| b_i / max_thrust_j <= 1, which fixes s. For the thesis layout:
    pseudo-inverse X, Y +/-T_max, N +/-T_max / 3.2; the thesis' even split X, Y +/-T_max,
    N +/-0.3 T_max.
    """
    L = np.asarray(thruster_map, dtype=float)
    h = L.shape[1]
    tmax = np.broadcast_to(np.asarray(max_thrust, dtype=float), (h,))
    if np.any(tmax <= 0) or not np.all(np.isfinite(tmax)):
        raise ValueError(f"wrench_bounds: max_thrust must be positive and finite, got {tmax.tolist()}")
    if allocate is None:
        P = np.linalg.pinv(L[list(axes)])                     # h x k
    else:
        P = np.column_stack([np.asarray(allocate(np.eye(6)[i]), dtype=float).reshape(h) for i in axes])
    P = np.abs(P)
    with np.errstate(divide="ignore"):
        c = np.min(np.where(P > 0, tmax[:, None] / P, np.inf), axis=0)
    if not np.all(np.isfinite(c)):
        missing = [axes[i] for i in np.flatnonzero(~np.isfinite(c))]
        raise ValueError(f"wrench_bounds: no thruster acts on wrench axes {missing}")
    s = 1.0 / np.max((P @ c) / tmax)
    return s * c
