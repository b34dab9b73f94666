"""The hydrodynamic articulated-body algorithm of a URVM (thesis 5.2, eq 5.1-5.33).

Written like spatial_v2: one short function per step, beside its equations. Spatial vectors
are in Fossen order (linear first, see ``spatial.py``), in each body's own frame.

Accelerations: Featherstone's spatial accelerations instead of the thesis' classical ones.
For a body frame moving with [v; w], the spatial acceleration [dv/dt|body; dw/dt] is what
the plant reports as nu_dot, so the vehicle's nu_dot comes straight out of eq 5.28. The
thesis' Coriolis/centripetal vector zeta_i (eq 5.8a/b) becomes c_i = v_i x (S_i qd_i) and its
bias beta_i (eq 5.9, with the sign of eq 5.4, READING-NOTES #2) becomes -v_i x* I_i v_i; the
recursion (eq 5.11-5.16, 5.28-5.33) is unchanged.

Gravity: added mass multiplies the true acceleration, not the gravity-biased one, which is why
the thesis folds I^A a_g back into beta^A (eq 4.16-4.18). Here gravity is a force on each
body's own mass, I_i [g_i; 0], inside beta_i - the same thing, with no biased accelerations.

Hydrodynamics (eq 4.17-4.21): I^H = I + I^A enters the articulated inertias exactly like the
plant's mass matrix; beta^H collects the velocity-dependent added-mass terms (shared laws
``relative_acceleration_bias`` and ``coriolis_wrench``), drag (``box_drag``, ``cylinder_drag``)
and buoyancy with fluid acceleration (``buoyancy_wrench``). Thrusters: the Healey functions
(``thruster_derivatives``, eq 5.17-5.26) and the thruster map (eq 5.27).
"""
import math
from dataclasses import dataclass

import numpy as np

from ..hydro import (box_drag, buoyancy_wrench, coriolis_wrench, cylinder_drag,
                     relative_acceleration_bias)
from ..spatial3 import cross, skew
from ..state import State, euler_to_rotation
from ..thrusters import HealeyParams, thruster_derivatives
from .description import URVM, BoxDrag
from .spatial import rigid_bias, rigid_inertia

LIN_Z, ANG_Z = 2, 5   # Fossen-order index of the joint axis: prismatic (linear z), revolute (angular z)


@dataclass(frozen=True, eq=False)
class ForwardDynamics:
    """Result of ``ArticulatedBodyModel.forward_dynamics`` (Fossen order throughout).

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


class _Body:
    """Precomputed constants of one body (link 0 = vehicle)."""

    def __init__(self, body, joint=None, link=None, coriolis=True, rho=0.0):
        self.I = rigid_inertia(body.mass, body.com, body.inertia)
        self.mass, self.h = body.mass, body.mass * np.asarray(body.com)   # h: first mass moment (eq 3.11)
        h = body.hydro
        self.hydro = h
        self.IH = self.I + h.added_mass if h is not None else self.I.copy()   # eq 4.20
        self.coriolis = coriolis
        self.rho = rho
        self.box = h is not None and isinstance(h.drag, BoxDrag)
        self.link = link
        if link is not None:
            self.s = ANG_Z if link.joint == "revolute" else LIN_Z
            self.revolute = link.joint == "revolute"
            self.ca, self.sa = np.cos(link.alpha), np.sin(link.alpha)
            if self.revolute:   # p_{i-1 -> i} does not depend on q: keep -p~
                self.minus_skew_p = -skew(np.array((link.a, -self.sa * link.d, self.ca * link.d)))


def hydrodynamic_bias(b, v, g, v_f, a_f):
    """beta^H of one body (eq 4.18, 4.21; 5.4-5.5 for the vehicle, 5.9-5.10 for a link), such
    that (applied wrench) = I^H a - beta^H, body frame at its origin.

    v: spatial velocity [v; w]; g, v_f, a_f: gravity, current velocity and acceleration in body
    coordinates (eq 5.1-5.3, 5.7)."""
    beta = rigid_bias(b.I, v)                      # -v x* I v (eq 5.4 / 5.9, READING-NOTES #2)
    beta[:3] += b.mass * g                         # gravity on the body's mass: I [g; 0]
    beta[3:] += cross(b.h, g)
    h = b.hydro
    if h is None:
        return beta
    MA = h.added_mass
    nu_r = v.copy()
    nu_r[:3] -= v_f                                # eq 4.4 / 5.1
    beta -= MA @ relative_acceleration_bias(v[3:], v_f, a_f)      # eq 4.18, current terms
    if b.coriolis:
        beta += coriolis_wrench(MA, nu_r)                         # eq 4.18, -C_A(nu_r) nu_r
    d = h.drag
    if d is not None:                                             # eq 4.8-4.11
        if b.box:
            beta += box_drag(nu_r, d.size, d.area, d.coef, d.rot_coef, b.rho)
        else:
            beta += cylinder_drag(nu_r, d.center, d.axis, d.half_length, d.radius, d.coef, b.rho)
    beta += buoyancy_wrench(h.displaced_mass, h.buoyancy_center, a_f, g)   # eq 4.12-4.13
    return beta


def joint_transform(b, q, X):
    """Fill X = i_X_{i-1} (eq 3.1, 2.23) for joint value q; return E = i_R_{i-1}."""
    lk = b.link
    if b.revolute:
        th, dd = lk.theta + q, lk.d
    else:
        th, dd = lk.theta, lk.d + q
    ct, st = np.cos(th), np.sin(th)
    ca, sa = b.ca, b.sa
    # E = (R_x(alpha) R_z(theta))^T: rows are frame i's axes in frame i-1 (eq 2.23 transposed)
    E = np.array(((ct, st * ca, st * sa), (-st, ct * ca, ct * sa), (0.0, -sa, ca)))
    X[:3, :3] = E
    X[:3, 3:] = E @ (b.minus_skew_p if b.revolute else -skew((lk.a, -sa * dd, ca * dd)))
    X[3:, 3:] = E
    return E


class ArticulatedBodyModel:
    """The hydrodynamic ABA of a ``URVM`` description (thesis 5.2; fixed base: 5.3.2).

    ``forward_dynamics(state, tau=, voltage=, wrench=, current=, ee_wrench=)`` -> ForwardDynamics.
    The model is immutable; every call is a pure function of its arguments.
    """

    def __init__(self, desc: URVM, fixed_base=False):
        if not isinstance(desc, URVM):
            raise ValueError(f"ArticulatedBodyModel needs a urvm_mj.model.URVM description, got {type(desc).__name__}")
        self.desc = desc
        self.fixed_base = bool(fixed_base)
        co, rho = desc.added_mass_coriolis, desc.density
        self.bodies = [_Body(desc.vehicle, coriolis=co, rho=rho)] + \
                      [_Body(l, link=l, coriolis=co, rho=rho) for l in desc.links]
        self.n = desc.n_joints
        self.h = desc.n_thrusters
        self.com0 = np.array(desc.vehicle.com)
        self.g_world = np.array((0.0, 0.0, desc.gravity))
        self.Lambda = desc.thruster_map()                      # eq 4.46, at the CoM
        if self.h:
            self._thr_pos = np.array([t.position for t in desc.thrusters]) + self.com0   # about the origin
            self._thr_dir = np.array([t.direction for t in desc.thrusters])
            vec = np.array([t.params.as_vector() for t in desc.thrusters])
            self._healey = HealeyParams(*vec.T)                # array fields broadcast over thrusters
            self._thr_moment = np.cross(self._thr_pos, self._thr_dir)
        self._ee = None if desc.end_effector is None else np.array(desc.end_effector)
        # CoM <-> origin wrench shift T = [[1, 0], [c~, 1]] (f_origin = T f_com) and its inverse
        self._Tinv = np.eye(6)
        self._Tinv[3:, :3] = -skew(self.com0)
        self._com_at_origin = not np.any(self.com0)

    # -- inputs -----------------------------------------------------------------------------
    def _check(self, state, tau, voltage, wrench):
        if not isinstance(state, State):
            raise ValueError(f"state must be a urvm_mj.State, got {type(state).__name__}")
        if state.q.size != self.n:
            raise ValueError(f"state.q has {state.q.size} entries; the model has {self.n} joints")
        if self.fixed_base and np.any(state.nu):
            raise ValueError(f"fixed-base model: the base is at rest, but state.nu = {state.nu.tolist()}")
        tau = _input(tau, self.n, "tau (joint torques/forces)")
        wrench = _input(wrench, 6, "wrench (body-frame [X Y Z K M N] at the vehicle CoM)")
        if voltage is not None:
            if not self.desc.thruster_dynamics:
                raise ValueError("this description has no thruster dynamics (estimated(thrusters=False)): "
                                 "pass voltage=None and the thrust as wrench=")
            voltage = _input(voltage, self.h, "voltage (thruster armature voltages, V)")
            if state.omega.size != self.h:
                raise ValueError(f"state.omega has {state.omega.size} entries; the model has {self.h} thrusters")
        return tau, voltage, wrench

    def _current(self, current, t):
        if current is None:
            return np.zeros(3), np.zeros(3)
        if callable(current):
            current = current(t)
        try:
            v_f, a_f = current
        except (TypeError, ValueError):
            raise ValueError(f"current must be (v_f, a_f) world-frame 3-vectors, got {current!r}") from None
        return _input(v_f, 3, "current v_f (world, m/s)"), _input(a_f, 3, "current a_f (world, m/s^2)")

    # -- eq 5.1-5.10: forward kinematics ----------------------------------------------------
    @property
    def n_joints(self):
        return self.n

    @property
    def n_thrusters(self):
        return self.h

    def kinematics(self, state, current=None, base_bias=True):
        """Velocities, transforms and velocity-dependent terms from the base out (eq 5.1-5.10).

        Returns a dict of per-body lists (index 0 = vehicle): X (i_X_{i-1}), E (i_R_{i-1}),
        v (spatial velocities), c (velocity-product accelerations, the thesis' zeta), beta
        (beta^H; the vehicle's is None with base_bias=False), and R0 (vehicle to world), vf0
        (current velocity in vehicle coordinates)."""
        v_f_w, a_f_w = self._current(current, state.t)
        R0 = euler_to_rotation(state.eta[3:])
        # rows: gravity (eq 5.2), current velocity (eq 5.1) and acceleration (eq 5.3), body frame
        G = np.array((self.g_world, v_f_w, a_f_w)) @ R0
        v = np.zeros(6) if self.fixed_base else np.array(state.nu, dtype=float)
        b0 = self.bodies[0]
        X, V, C = [None], [v], [None]
        B = [hydrodynamic_bias(b0, v, G[0], G[1], G[2]) if base_bias else None]
        E_list = [None]
        q, qd = state.q, state.qd
        for i in range(1, self.n + 1):
            b = self.bodies[i]
            Xi = np.zeros((6, 6))
            E = joint_transform(b, q[i - 1], Xi)
            G = G @ E.T                                          # eq 5.7
            vJ = qd[i - 1]
            v = Xi @ v                                           # eq 5.6
            c = np.zeros(6)
            w = v[3:]
            if b.revolute:   # c = v x (S qd): [v_lin x z qd; w x z qd]
                c[:3] = (v[1] * vJ, -v[0] * vJ, 0.0)
                c[3:] = (w[1] * vJ, -w[0] * vJ, 0.0)
                v[5] += vJ
            else:            # c = [w x z qd; 0] (eq 5.8b in spatial form)
                c[:3] = (w[1] * vJ, -w[0] * vJ, 0.0)
                v[2] += vJ
            X.append(Xi)
            E_list.append(E)
            V.append(v)
            C.append(c)
            B.append(hydrodynamic_bias(b, v, G[0], G[1], G[2]))
        return {"X": X, "E": E_list, "v": V, "c": C, "beta": B, "R0": R0, "vf0": R0.T @ v_f_w}

    # -- eq 5.11-5.16: backward dynamics ----------------------------------------------------
    def _backward(self, kin, tau, ee_force):
        X, C, B = kin["X"], kin["c"], kin["beta"]
        n = self.n
        IA = [b.IH.copy() for b in self.bodies]
        bA = list(B)   # kin is private to this call: accumulate in place
        if ee_force is not None:
            bA[n] += ee_force                                     # tip force (eq 5.11 "Given")
        K, M, TS = [None] * (n + 1), np.zeros(n + 1), np.zeros(n + 1)
        for i in range(n, 0, -1):
            s = self.bodies[i].s
            k = IA[i][:, s].copy()                                # eq 5.11
            m = k[s]                                              # eq 5.12
            N = IA[i] - np.outer(k, k) / m                        # eq 5.13
            ts = tau[i - 1] + bA[i][s]                            # eq 5.14
            Xi = X[i]
            IA[i - 1] += Xi.T @ N @ Xi                            # eq 5.15
            bA[i - 1] += Xi.T @ (bA[i] - N @ C[i] - k * (ts / m))  # eq 5.16
            K[i], M[i], TS[i] = k, m, ts
        return IA, bA, K, M, TS

    # -- eq 5.17-5.27: thrusters -------------------------------------------------------------
    def thruster_rates(self, state, voltage, vf0):
        """(omega_dot, ua_dot, thrust) with u0 the shroud's axial speed relative to the water
        (eq 5.24, READING-NOTES #13): (v + w x r - R^T v_f) . d."""
        if voltage is None or not self.h:
            z = np.zeros(self.h)
            return z, z.copy(), z.copy()
        if self.fixed_base:
            u0 = -(self._thr_dir @ vf0)
        else:   # (v - v_f + w x r) . d = (v - v_f) . d + w . (r x d)
            nu = state.nu
            u0 = self._thr_dir @ (nu[:3] - vf0) + self._thr_moment @ nu[3:]
        return thruster_derivatives(self._healey, self.desc.density, state.omega, state.ua, voltage, u0)

    # -- eq 5.28-5.33: forward accelerations --------------------------------------------------
    def forward_dynamics(self, state, tau=None, voltage=None, wrench=None, current=None, ee_wrench=None):
        """Accelerations of the URVM at ``state`` (eq 5.1-5.33).

        tau: joint torques (revolute, N m) or forces (prismatic, N); voltage: thruster armature
        voltages (None: no thrust, omega_dot = ua_dot = 0); wrench: extra body-frame wrench at the
        vehicle CoM (as in ``Plant.step``); current: world-frame (v_f, a_f) or fn(t) -> (v_f, a_f);
        ee_wrench: world-frame [F; M] applied to the end effector by the environment, at it.
        """
        tau, voltage, wrench = self._check(state, tau, voltage, wrench)
        kin = self.kinematics(state, current)
        omega_dot, ua_dot, thrust = self.thruster_rates(state, voltage, kin["vf0"])
        IA, bA, K, M, TS = self._backward(kin, tau, self._tip_force(kin, ee_wrench))
        f0 = wrench + (self.Lambda @ thrust if self.h else 0.0)          # eq 5.27, at the CoM
        f0o = f0.copy()
        f0o[3:] += cross(self.com0, f0[:3])                              # to the frame origin
        b0 = bA[0] + f0o
        a = np.zeros(6) if self.fixed_base else np.linalg.solve(IA[0], b0)   # eq 5.28
        nu_dot = a.copy()
        X, C = kin["X"], kin["c"]
        qdd = np.zeros(self.n)
        f1 = None
        for i in range(1, self.n + 1):
            s = self.bodies[i].s
            ab = X[i] @ a + C[i]                                         # eq 5.31
            qdd[i - 1] = (TS[i] - K[i] @ ab) / M[i]                      # eq 5.32
            a = ab
            a[s] += qdd[i - 1]                                           # eq 5.33
            if i == 1:
                f1 = IA[1] @ a - bA[1]                                   # eq 3.46
        coupling = np.zeros(6) if f1 is None else -(X[1].T @ f1)         # eq 3.47-3.49, at the origin
        coupling[3:] -= cross(self.com0, coupling[:3])                   # about the CoM
        return ForwardDynamics(nu_dot=nu_dot, qdd=qdd, omega_dot=omega_dot, ua_dot=ua_dot,
                               coupling_wrench=coupling, I0=IA[0] if self._com_at_origin else self._Tinv @ IA[0],
                               beta0=b0 if self._com_at_origin else self._Tinv @ b0,
                               thrust=thrust)

    # -- frames ------------------------------------------------------------------------------
    def _tip_force(self, kin, ee_wrench):
        if ee_wrench is None:
            return None
        if self.n == 0:
            raise ValueError("ee_wrench needs a manipulator; this model has no links")
        w = _input(ee_wrench, 6, "ee_wrench (world-frame [Fx Fy Fz Mx My Mz] at the end effector)")
        R = kin["R0"]
        for E in kin["E"][1:]:
            R = R @ E.T
        f = R.T @ w[:3]
        pe = self._ee if self._ee is not None else np.zeros(3)
        return np.concatenate((f, R.T @ w[3:] + cross(pe, f)))

    def frames(self, state):
        """World poses (R, p) of the vehicle frame, every link frame and (if defined) the end
        effector, from the state (eq 2.22-2.24)."""
        R = euler_to_rotation(state.eta[3:])
        p = np.array(state.eta[:3], dtype=float)
        out = [(R, p)]
        for lk, q in zip(self.desc.links, state.q):
            Ri, pi = lk.transform(q)
            p = p + R @ pi
            R = R @ Ri
            out.append((R, p))
        if self._ee is not None:
            out.append((R, p + R @ self._ee))
        return out

    def end_effector(self, state):
        """World position of the end effector."""
        if self._ee is None:
            raise ValueError("this description has no end effector")
        return self.frames(state)[-1][1]


def _input(x, n, name):
    if x is None:
        return np.zeros(n)
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        a = a.reshape(-1)
        if a.shape != (n,):
            raise ValueError(f"{name} must have {n} entries, got {a.size}: {np.asarray(x).tolist()}")
    # fast path: a . a is finite iff every entry is (bar overflow beyond 1e154, checked exactly)
    if not math.isfinite(a @ a) and not np.isfinite(a).all():
        raise ValueError(f"{name} is not finite: {a.tolist()}")
    return a
