"""The dense alternative to the ABA: build the joint-space mass matrix (composite-rigid-body
algorithm, Featherstone ch. 6, spatial_v2 ``HandC``) and solve H [nu_dot; qdd] = [f0; tau] - C,
with C from the RNEA at zero acceleration. O(n^2) to build, O(n^3) to solve; same hydrodynamics
(I^H = I + I^A, eq 4.20). It exists as the second formulation the ABA is checked against, and
for ``urvm-mj bench aba``.
"""
import numpy as np

from .aba import ForwardDynamics, _to_origin, thruster_rates
from .kinematics import kinematics
from .model import Data, Model, check_inputs, joint_passive_torque
from .rnea import to_com, transmitted_wrenches


def crba(model: Model, data: Data, state=None):
    """H, (6 + n) square for a floating base ([nu; qd] order, base rows at the vehicle frame
    origin), n square for a fixed base. With ``state``: runs ``kinematics`` first; without, uses
    the transforms already in ``data``."""
    if state is not None:
        kinematics(model, data, state, base_bias=False)
    X, S, parent = data.X, model.S, model.parent
    nb, n = model.nb, model.n_joints
    o = 0 if model.fixed_base else 6
    Ic = [I.copy() for I in model.IH]
    for i in range(nb - 1, 0, -1):
        Ic[parent[i]] += X[i].T @ Ic[i] @ X[i]
    H = np.zeros((o + n, o + n))
    for i in range(1, nb):
        r = o + i - 1
        F = Ic[i] @ S[i]
        H[r, r] = S[i] @ F + model.armature[i]
        j = i
        while parent[j] > 0:
            F = X[j].T @ F
            j = parent[j]
            H[r, o + j - 1] = H[o + j - 1, r] = S[j] @ F
        if o:
            F = X[j].T @ F
            H[:6, r] = H[r, :6] = F
    if o:
        H[:6, :6] = Ic[0]
    return H


def dense_forward_dynamics(model: Model, data: Data, state, tau=None, voltage=None, wrench=None,
                           current=None):
    """Forward dynamics by mass matrix and dense solve; same arguments and outputs (nu_dot, qdd,
    omega_dot, ua_dot, thrust, coupling_wrench; I0/beta0 not computed) as ``aba``."""
    tau, voltage, wrench = check_inputs(model, state, tau, voltage, wrench)
    floating = not model.fixed_base
    kinematics(model, data, state, current, base_bias=floating)
    omega_dot, ua_dot, thrust = thruster_rates(model, state, voltage, data.vf0)
    H = crba(model, data)
    zero = np.zeros(model.n_joints)
    base, ctau, _ = transmitted_wrenches(model, data, np.zeros(6), zero, with_base=floating)
    passive = joint_passive_torque(model, state)
    if passive is not None:
        ctau = ctau + passive
    f0 = _to_origin(model, wrench + (model.Lambda @ thrust if model.n_thrusters else 0.0))
    rhs = np.concatenate((f0 - base, tau - ctau)) if floating else tau - ctau
    acc = np.linalg.solve(H, rhs)
    o = 6 if floating else 0
    nu_dot = acc[:6] if floating else np.zeros(6)
    # the coupling wrench follows from the RNEA at the solved accelerations
    _, _, on_vehicle = transmitted_wrenches(model, data, nu_dot, acc[o:], with_base=False)
    return ForwardDynamics(nu_dot=nu_dot, qdd=acc[o:], omega_dot=omega_dot, ua_dot=ua_dot,
                           coupling_wrench=to_com(model, on_vehicle), I0=None, beta0=None, thrust=thrust)

