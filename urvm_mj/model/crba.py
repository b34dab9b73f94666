"""The dense alternative to the ABA: build the joint-space mass matrix (composite-rigid-body
algorithm, Featherstone ch. 6) and solve H [nu_dot; qdd] = [f0; tau] - C, with C from the RNEA
at zero acceleration. O(n^2) to build, O(n^3) to solve; same hydrodynamics (I^H = I + I^A,
eq 4.20). It exists as the second formulation the ABA is checked against, and for
``urvm-mj bench aba``.
"""
import numpy as np

from ..spatial3 import cross
from .aba import ArticulatedBodyModel, ForwardDynamics
from .rnea import _rnea_origin, _to_com


def mass_matrix(model: ArticulatedBodyModel, state, kin=None):
    """H, (6 + n) square for a floating base ([nu; qd] order, base rows at the vehicle frame
    origin), n square for a fixed base."""
    kin = model.kinematics(state) if kin is None else kin
    X = kin["X"]
    n = model.n
    nb = 0 if model.fixed_base else 6
    Ic = [b.IH.copy() for b in model.bodies]
    for i in range(n, 0, -1):
        Ic[i - 1] += X[i].T @ Ic[i] @ X[i]
    H = np.zeros((nb + n, nb + n))
    for i in range(1, n + 1):
        r = nb + i - 1
        F = Ic[i][:, model.bodies[i].s]
        H[r, r] = F[model.bodies[i].s]
        j = i
        while j > 1:
            F = X[j].T @ F
            j -= 1
            H[r, nb + j - 1] = H[nb + j - 1, r] = F[model.bodies[j].s]
        if nb:
            F = X[1].T @ F
            H[:6, r] = F
            H[r, :6] = F
    if nb:
        H[:6, :6] = Ic[0]
    return H


def dense_forward_dynamics(model: ArticulatedBodyModel, state, tau=None, voltage=None, wrench=None, current=None):
    """Forward dynamics by mass matrix and dense solve; same arguments and outputs (nu_dot, qdd,
    omega_dot, ua_dot, thrust; I0/beta0 not computed) as ``forward_dynamics``."""
    tau, voltage, wrench = model._check(state, tau, voltage, wrench)
    kin = model.kinematics(state, current)
    omega_dot, ua_dot, thrust = model.thruster_rates(state, voltage, kin["vf0"])
    H = mass_matrix(model, state, kin)
    base, ctau, _ = _rnea_origin(model, kin, np.zeros(6), np.zeros(model.n), with_base=not model.fixed_base)
    f0 = wrench + (model.Lambda @ thrust if model.h else 0.0)
    f0[3:] += cross(model.com0, f0[:3])
    rhs = tau - ctau if model.fixed_base else np.concatenate((f0 - base, tau - ctau))
    acc = np.linalg.solve(H, rhs)
    nb = 0 if model.fixed_base else 6
    nu_dot = np.zeros(6) if model.fixed_base else acc[:6]
    # the coupling wrench follows from the RNEA at the solved accelerations
    _, _, on_vehicle = _rnea_origin(model, kin, nu_dot, acc[nb:], with_base=False)
    return ForwardDynamics(nu_dot=nu_dot, qdd=acc[nb:], omega_dot=omega_dot, ua_dot=ua_dot,
                           coupling_wrench=_to_com(model, on_vehicle), I0=None, beta0=None, thrust=thrust)
