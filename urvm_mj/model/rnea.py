"""Recursive Newton-Euler inverse dynamics with the same hydrodynamics as the ABA
(Featherstone's RNEA; thesis eq 2.25-2.31 outward, eq 3.19/4.19 inward).

Given the vehicle's nu_dot and the joint accelerations, the outward pass propagates spatial
accelerations a_i = X_i a_{i-1} + S_i qdd_i + c_i; each body needs the net wrench
I^H_i a_i - beta^H_i (eq 4.19, the bias terms of ``aba.hydrodynamic_bias``); the inward pass
accumulates what every joint transmits, f_i = net_i + X_{i+1}^T f_{i+1}, so tau_i = S_i^T f_i.
"""
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..spatial3 import cross
from .aba import ArticulatedBodyModel, _input


@dataclass(frozen=True, eq=False)
class InverseDynamics:
    """``wrench``: body-frame wrench at the vehicle CoM (thrusters + external) that, with ``tau``,
    produces the given accelerations (None with base_only_reaction); ``coupling_wrench``: the
    wrench the arm exerts on the vehicle, body frame, about the vehicle CoM (eq 3.46-3.49)."""
    wrench: Optional[np.ndarray]
    tau: np.ndarray
    coupling_wrench: np.ndarray


def _rnea_origin(model, kin, nu_dot, qdd, tip=None, with_base=True):
    """(base wrench at the frame origin or None, tau, arm-on-vehicle wrench at the origin)."""
    X, C, B = kin["X"], kin["c"], kin["beta"]
    n = model.n
    a = np.zeros(6) if model.fixed_base else np.asarray(nu_dot, dtype=float)
    f = [None] * (n + 1)
    for i in range(1, n + 1):
        b = model.bodies[i]
        a = X[i] @ a + C[i]
        a[b.s] += qdd[i - 1]
        f[i] = b.IH @ a - B[i]                   # eq 4.19: net wrench body i needs
    if tip is not None and n:
        f[n] = f[n] - tip
    tau = np.zeros(n)
    for i in range(n, 0, -1):
        tau[i - 1] = f[i][model.bodies[i].s]
        if i > 1:
            f[i - 1] = f[i - 1] + X[i].T @ f[i]
    on_vehicle = -(X[1].T @ f[1]) if n else np.zeros(6)
    if not with_base:
        return None, tau, on_vehicle
    a0 = np.zeros(6) if model.fixed_base else np.asarray(nu_dot, dtype=float)
    base = model.bodies[0].IH @ a0 - B[0] - on_vehicle
    return base, tau, on_vehicle


def _to_com(model, w):
    out = np.array(w, dtype=float)
    out[3:] -= cross(model.com0, out[:3])
    return out


def rnea(model: ArticulatedBodyModel, state, nu_dot=None, qdd=None, current=None, ee_wrench=None,
         base_only_reaction=False) -> InverseDynamics:
    """Inverse dynamics of the URVM at ``state`` for vehicle acceleration ``nu_dot`` (the plant's
    definition) and joint accelerations ``qdd``; same hydrodynamics, current and ee_wrench
    conventions as ``forward_dynamics``. Thrusters are not modelled here: ``wrench`` is the total
    body wrench (thrust included) the vehicle needs.

    ``base_only_reaction=True`` (Newton-Euler comparator): only the arm is solved, the vehicle's
    own dynamics are skipped (``wrench`` is None); tau and coupling_wrench are the arm's.
    """
    if not isinstance(model, ArticulatedBodyModel):
        raise ValueError(f"rnea needs an ArticulatedBodyModel, got {type(model).__name__}")
    model._check(state, None, None, None)
    nu_dot = _input(nu_dot, 6, "nu_dot")
    qdd = _input(qdd, model.n, "qdd")
    kin = model.kinematics(state, current, base_bias=not base_only_reaction)
    tip = model._tip_force(kin, ee_wrench)
    base, tau, on_vehicle = _rnea_origin(model, kin, nu_dot, qdd, tip, with_base=not base_only_reaction)
    return InverseDynamics(wrench=None if base is None else _to_com(model, base), tau=tau,
                           coupling_wrench=_to_com(model, on_vehicle))
