"""The hydrodynamic articulated-body algorithm of a URVM (thesis 5.2, eq 5.1-5.33).

``aba(model, data, state, ...)`` in the shape of spatial_v2's ``FDab`` and Pinocchio's ``aba``:
an outward pass (``kinematics``), an inward pass of articulated inertias and bias forces, an
outward pass of accelerations; it loops over ``model.parent``, so it works on any tree.

Names, thesis <-> Featherstone (this code uses Featherstone's):

    thesis                               here (Featherstone / spatial_v2)
    i_X_{i-1} (eq 3.1)                   X[i]                 parent-to-child motion transform
    s_i                                  S[i]                 joint motion subspace (any axis)
    zeta_i (eq 5.8a/b)                   c[i] = v_i x S_i qd_i  velocity-product acceleration
    beta_i, beta^H_i (eq 5.4-5.10)       p[i] = -beta^H_i     bias force (with gravity, fluid)
    I^H_i = I_i + I^A_i (eq 4.20)        IH[i]
    articulated inertia I^A (eq 5.15)    IA[i]
    articulated bias beta^A (eq 5.16)    pA[i] = -beta^A_i
    k_i = I^A_i s_i (eq 5.11)            U[i]
    m_i = s_i^T k_i (eq 5.12)            D[i]
    tau_s = tau_i + s_i^T beta^A_i (5.14)  u[i] = tau_i - S_i^T pA_i
    I^A - k k^T / m (eq 5.13)            Ia (local)
    a_i (eq 5.31-5.33)                   a[i]

Accelerations: Featherstone's spatial accelerations instead of the thesis' classical ones. For
a body frame moving with [v; w], the spatial acceleration [dv/dt|body; dw/dt] is what the plant
reports as nu_dot, so the vehicle's nu_dot comes straight out of eq 5.28. The thesis' bias
beta_i (eq 5.9, with the sign of eq 5.4, assumption A2) is -v_i x* I_i v_i; the recursion
(eq 5.11-5.16, 5.28-5.33) is unchanged.

Gravity: added mass multiplies the true acceleration, not the gravity-biased one, which is why
the thesis folds I^A a_g back into beta^A (eq 4.16-4.18). Here gravity is a force on each
body's own mass, I_i [g_i; 0], inside beta_i - the same thing, with no biased accelerations.

Hydrodynamics (eq 4.17-4.21, ``kinematics.hydrodynamic_bias``): I^H enters the articulated
inertias exactly like the plant's mass matrix; beta^H collects the velocity-dependent added-mass
terms, drag and buoyancy with fluid acceleration. Thrusters: the Healey functions
(``thruster_derivatives``, eq 5.17-5.26) and the thruster map (eq 5.27).
"""
from dataclasses import dataclass

import numpy as np

from ..spatial3 import cross
from ..thrusters import thruster_derivatives
from .kinematics import end_effector, frames, kinematics, world_rotation
from .model import Data, Model, check_inputs, joint_passive_torque, vector_input


@dataclass(frozen=True, eq=False)
class ForwardDynamics:
    """Result of ``aba`` (Fossen order throughout).

    ``I0``, ``beta0``: nu_dot = inv(I0) @ (f0 + beta0) for any additional body wrench f0 at the
    vehicle CoM (eq 5.28); beta0 already contains everything this call applied (thrust, wrench).
    """
    nu_dot: np.ndarray
    qdd: np.ndarray
    omega_dot: np.ndarray
    ua_dot: np.ndarray
    coupling_wrench: np.ndarray
    I0: np.ndarray
    beta0: np.ndarray
    thrust: np.ndarray


def thruster_rates(model, state, voltage, vf0):
    """(omega_dot, ua_dot, thrust) with u0 the shroud's axial speed relative to the water
    (eq 5.24, assumption A13): (v + w x r - R^T v_f) . d."""
    h = model.n_thrusters
    if voltage is None or not h:
        z = np.zeros(h)
        return z, z.copy(), z.copy()
    if model.fixed_base:
        u0 = -(model.thr_dir @ vf0)
    else:   # (v - v_f + w x r) . d = (v - v_f) . d + w . (r x d)
        nu = state.nu
        u0 = model.thr_dir @ (nu[:3] - vf0) + model.thr_moment @ nu[3:]
    return thruster_derivatives(model.healey, model.rho, state.omega, state.ua, voltage, u0)


def tip_force(model, data, ee_wrench):
    """A world-frame [F; M] at the end effector as a wrench on its body, at the body origin."""
    if model.n_joints == 0:
        raise ValueError("ee_wrench needs a manipulator; this model has no links")
    w = vector_input(ee_wrench, 6, "ee_wrench (world-frame [Fx Fy Fz Mx My Mz] at the end effector)")
    b = model.ee_body if model.ee_pos is not None else model.nb - 1
    R = world_rotation(model, data, b)
    f = R.T @ w[:3]
    pe = model.ee_pos if model.ee_pos is not None else np.zeros(3)
    return b, np.concatenate((f, R.T @ w[3:] + cross(pe, f)))


def _to_origin(model, f):
    """A vehicle wrench at the CoM referred to the frame origin."""
    out = np.array(f, dtype=float)
    out[3:] += cross(model.com0, f[:3])
    return out


def aba(model: Model, data: Data, state, tau=None, voltage=None, wrench=None, current=None,
        ee_wrench=None) -> ForwardDynamics:
    """Accelerations of the URVM at ``state`` (eq 5.1-5.33).

    tau: joint torques (revolute, N m) or forces (prismatic, N); voltage: thruster armature
    voltages (None: no thrust, omega_dot = ua_dot = 0); wrench: extra body-frame wrench at the
    vehicle CoM (as in ``Plant.step``); current: world-frame (v_f, a_f) or fn(t) -> (v_f, a_f);
    ee_wrench: world-frame [F; M] applied to the end effector by the environment, at it.
    """
    if len(data.v) != model.nb:
        raise ValueError(f"data has {len(data.v)} bodies, the model {model.nb}: use Data(model)")
    tau, voltage, wrench = check_inputs(model, state, tau, voltage, wrench)
    kinematics(model, data, state, current)                                        # eq 5.1-5.10
    omega_dot, ua_dot, thrust = thruster_rates(model, state, voltage, data.vf0)      # eq 5.17-5.26
    passive = joint_passive_torque(model, state)
    if passive is not None:
        tau = tau - passive                                        # the joints' damping and springs
    parent, S, sidx, X, c, arm = model.parent, model.S, model.s_index, data.X, data.c, model.armature
    IA, pA, U, D, u = data.IA, data.pA, data.U, data.D, data.u
    # IA, pA start as IH and p; every update below makes a new array, so model.IH and data.p stay
    IA[:] = model.IH
    pA[:] = data.p
    if ee_wrench is not None:
        b, f_tip = tip_force(model, data, ee_wrench)
        pA[b] = pA[b] - f_tip                                      # tip force (eq 5.11 "Given")
    for i in range(model.nb - 1, 0, -1):                           # eq 5.11-5.16
        k = sidx[i]
        if k is not None:   # S a basis vector: columns and entries instead of products
            Ui = IA[i][:, k].copy()                                # eq 5.11
            Di = Ui[k] + arm[i]                                    # eq 5.12 (+ joint armature)
            ui = tau[i - 1] - pA[i][k]                             # eq 5.14
        else:
            Ui = IA[i] @ S[i]
            Di = S[i] @ Ui + arm[i]
            ui = tau[i - 1] - S[i] @ pA[i]
        U[i], D[i], u[i] = Ui, Di, ui
        Ia = IA[i] - Ui[:, None] * (Ui / Di)                       # eq 5.13
        pa = pA[i] + Ia @ c[i] + Ui * (ui / Di)
        lam, Xi = parent[i], X[i]
        XiT = Xi.T
        IA[lam] = IA[lam] + XiT @ Ia @ Xi                          # eq 5.15
        pA[lam] = pA[lam] + XiT @ pa                               # eq 5.16
    f0 = wrench + (model.Lambda @ thrust if model.n_thrusters else 0.0)   # eq 5.27, at the CoM
    b0 = (f0 if model.com_at_origin else _to_origin(model, f0)) - pA[0]   # beta^A_0 + f0, at the origin
    a = data.a
    a[0] = np.zeros(6) if model.fixed_base else np.linalg.solve(IA[0], b0)   # eq 5.28
    qdd = np.zeros(model.n_joints)
    for i in range(1, model.nb):
        ai = X[i] @ a[parent[i]] + c[i]                                # eq 5.31
        k = sidx[i]
        qdd[i - 1] = (u[i] - U[i] @ ai) / D[i]                         # eq 5.32
        if k is not None:
            ai[k] += qdd[i - 1]                                        # eq 5.33
        else:
            ai += S[i] * qdd[i - 1]
        a[i] = ai
    coupling = np.zeros(6)                                         # eq 3.46-3.49, at the origin
    for i in model.children0:
        data.f[i] = IA[i] @ a[i] + pA[i]                           # what the vehicle exerts on link i
        coupling -= X[i].T @ data.f[i]
    if not model.com_at_origin:
        coupling[3:] -= cross(model.com0, coupling[:3])            # about the CoM
    # a[0] and IA[0] are new arrays of this call (IA[0] is model.IH[0] only without links)
    I0 = (IA[0] if model.nb > 1 else IA[0].copy()) if model.com_at_origin else model.Tinv @ IA[0]
    return ForwardDynamics(nu_dot=a[0], qdd=qdd, omega_dot=omega_dot, ua_dot=ua_dot,
                           coupling_wrench=coupling, I0=I0,
                           beta0=b0 if model.com_at_origin else model.Tinv @ b0, thrust=thrust)


class ArticulatedBodyModel:
    """Convenience: a ``Model`` with its own ``Data``; ``forward_dynamics`` is ``aba``.
    ``ArticulatedBodyModel(desc, fixed_base=False)``; attributes ``model``, ``data``, ``desc``.
    One instance is not for concurrent use from several threads (it owns one workspace)."""

    def __init__(self, desc, fixed_base=False):
        self.model = Model(desc, fixed_base=fixed_base)
        self.data = Data(self.model)
        self.desc = desc
        self.fixed_base = self.model.fixed_base

    @property
    def n_joints(self):
        return self.model.n_joints

    @property
    def n_thrusters(self):
        return self.model.n_thrusters

    def forward_dynamics(self, state, tau=None, voltage=None, wrench=None, current=None, ee_wrench=None):
        """``aba(self.model, self.data, ...)``."""
        return aba(self.model, self.data, state, tau=tau, voltage=voltage, wrench=wrench, current=current,
                   ee_wrench=ee_wrench)

    def frames(self, state):
        return frames(self.model, state)

    def end_effector(self, state):
        return end_effector(self.model, state)
