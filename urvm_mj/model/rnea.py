"""Recursive Newton-Euler inverse dynamics with the same hydrodynamics as the ABA
(Featherstone's RNEA, spatial_v2 ``ID``; thesis eq 2.25-2.31 outward, eq 3.19/4.19 inward).

Given the vehicle's nu_dot and the joint accelerations, the outward pass propagates spatial
accelerations a_i = X_i a_parent + S_i qdd_i + c_i; each body needs the net wrench
I^H_i a_i + p_i (eq 4.19, p = -beta^H of ``kinematics.hydrodynamic_bias``); the inward pass
accumulates what every joint transmits, f_parent += X_i^T f_i, so tau_i = S_i^T f_i.
"""
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..spatial3 import cross
from .aba import tip_force
from .kinematics import kinematics
from .model import Data, Model, check_inputs, joint_passive_torque, vector_input


@dataclass(frozen=True, eq=False)
class InverseDynamics:
    """``wrench``: body-frame wrench at the vehicle CoM (thrusters + external) that, with ``tau``,
    produces the given accelerations (None with base_only_reaction); ``coupling_wrench``: the
    wrench the arm exerts on the vehicle, body frame, about the vehicle CoM (eq 3.46-3.49)."""
    wrench: Optional[np.ndarray]
    tau: np.ndarray
    coupling_wrench: np.ndarray


def transmitted_wrenches(model, data, nu_dot, qdd, tip=None, with_base=True):
    """The RNEA passes on kinematics already in ``data``: fills data.a and data.f (the wrench
    each joint transmits to its body) and returns (base wrench at the vehicle origin or None,
    tau, arm-on-vehicle wrench at the origin)."""
    X, c, S, sidx, parent = data.X, data.c, model.S, model.s_index, model.parent
    a, f = data.a, data.f
    a[0] = np.zeros(6) if model.fixed_base else np.asarray(nu_dot, dtype=float)
    for i in range(1, model.nb):
        ai = X[i] @ a[parent[i]] + c[i]
        k = sidx[i]
        if k is not None:
            ai[k] += qdd[i - 1]
        else:
            ai = ai + S[i] * qdd[i - 1]
        a[i] = ai
        f[i] = model.IH[i] @ ai + data.p[i]           # eq 4.19: net wrench body i needs
    if tip is not None:
        b, f_tip = tip
        f[b] = f[b] - f_tip
    tau = np.zeros(model.n_joints)
    on_vehicle = np.zeros(6)
    for i in range(model.nb - 1, 0, -1):
        k = sidx[i]
        tau[i - 1] = (f[i][k] if k is not None else S[i] @ f[i]) + model.armature[i] * qdd[i - 1]
        if parent[i] > 0:
            f[parent[i]] = f[parent[i]] + X[i].T @ f[i]
        else:
            on_vehicle -= X[i].T @ f[i]
    if not with_base:
        return None, tau, on_vehicle
    return model.IH[0] @ a[0] + data.p[0] - on_vehicle, tau, on_vehicle


def to_com(model, w):
    """A vehicle wrench at the frame origin referred to the CoM."""
    out = np.array(w, dtype=float)
    out[3:] -= cross(model.com0, out[:3])
    return out


def rnea(model: Model, data: Data, state, nu_dot=None, qdd=None, current=None, ee_wrench=None,
         base_only_reaction=False) -> InverseDynamics:
    """Inverse dynamics of the URVM at ``state`` for vehicle acceleration ``nu_dot`` (the plant's
    definition) and joint accelerations ``qdd``; same hydrodynamics, current and ee_wrench
    conventions as ``aba``. Thrusters are not modelled here: ``wrench`` is the total body wrench
    (thrust included) the vehicle needs.

    ``base_only_reaction=True`` (Newton-Euler comparator): only the arm is solved, the vehicle's
    own dynamics are skipped (``wrench`` is None); tau and coupling_wrench are the arm's.
    """
    if not isinstance(model, Model) or not isinstance(data, Data):
        raise ValueError(f"rnea needs a Model and its Data, got {type(model).__name__}, "
                         f"{type(data).__name__}")
    check_inputs(model, state)
    nu_dot = vector_input(nu_dot, 6, "nu_dot")
    qdd = vector_input(qdd, model.n_joints, "qdd")
    kinematics(model, data, state, current, base_bias=not base_only_reaction)
    tip = tip_force(model, data, ee_wrench) if ee_wrench is not None else None
    base, tau, on_vehicle = transmitted_wrenches(model, data, nu_dot, qdd, tip,
                                                 with_base=not base_only_reaction)
    passive = joint_passive_torque(model, state)
    if passive is not None:
        tau = tau + passive
    return InverseDynamics(wrench=None if base is None else to_com(model, base), tau=tau,
                           coupling_wrench=to_com(model, on_vehicle))
