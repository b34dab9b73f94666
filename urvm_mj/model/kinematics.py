"""Forward kinematics of a ``Model`` (thesis eq 5.1-5.10): joint transforms, velocities, the
velocity-product accelerations and every body's hydrodynamic bias; world frames of the bodies
and the end effector (eq 2.22-2.24 for a DH chain, any placement here)."""
import math

import numpy as np

from ..hydro import box_drag, buoyancy_wrench, coriolis_wrench, cylinder_drag, relative_acceleration_bias
from ..state import euler_to_rotation
from .model import current_input
from .spatial import rigid_bias


def joint_transform(model, i, q, X):
    """Fill X = i_X_parent (eq 3.1) for joint value q of body i; return (E = i_R_parent, p), p
    the child origin in parent coordinates. Revolute: R = R_tree Rot(axis, q) about the anchor;
    prismatic: p = p_tree + R_tree axis q."""
    if model.revolute[i]:
        c = math.cos(q)
        E = (np.array((1.0, math.sin(q), 1.0 - c)) @ model.rodrigues[i]).reshape(3, 3)
        if model.anchor[i] is None:         # the origin is on the axis: p does not depend on q
            X[:3, :3] = E
            X[:3, 3:] = E @ model.minus_skew_p[i]
            X[3:, 3:] = E
            return E, model.p_tree[i]
        p = model.p_tree[i] + model.R0a[i] - E.T @ model.anchor[i]
    else:
        E = model.R0T[i]
        p = model.p_tree[i] + model.R0s[i] * q
    X[:3, :3] = E
    X[:3, 3:] = -E @ np.array(((0.0, -p[2], p[1]), (p[2], 0.0, -p[0]), (-p[1], p[0], 0.0)))
    X[3:, 3:] = E
    return E, p


def hydrodynamic_bias(model, i, v, g, v_f, a_f):
    """beta^H of body i (eq 4.18, 4.21; 5.4-5.5 for the vehicle, 5.9-5.10 for a link), such that
    (applied wrench) = I^H a - beta^H, body frame at its origin; Featherstone's bias force is
    p = -beta^H.

    v: spatial velocity [v; w]; g, v_f, a_f: gravity, current velocity and acceleration in body
    coordinates (eq 5.1-5.3, 5.7)."""
    beta = rigid_bias(model.I[i], v)                # -v x* I v (eq 5.4 / 5.9, assumption A2)
    beta += model.I_lin[i] @ g                      # gravity on the body's mass: I [g; 0] = [m g; m c x g]
    h = model.hydro[i]
    if h is None:
        return beta
    MA = h.added_mass
    nu_r = v.copy()
    nu_r[:3] -= v_f                                 # eq 4.4 / 5.1
    beta -= MA @ relative_acceleration_bias(v[3:], v_f, a_f)      # eq 4.18, current terms
    if model.coriolis:
        beta += coriolis_wrench(MA, nu_r)                         # eq 4.18, -C_A(nu_r) nu_r
    for X, d, box in model.drag_parts[i]:                         # eq 4.8-4.11
        nr = nu_r if X is None else X @ nu_r                      # a payload's drag in its own frame
        if box:
            w = box_drag(nr, d.size, d.area, d.coef, d.rot_coef, model.rho)
        else:
            w = cylinder_drag(nr, d.center, d.axis, d.half_length, d.radius, d.coef, model.rho)
        beta += w if X is None else X.T @ w
    beta += buoyancy_wrench(h.displaced_mass, h.buoyancy_center, a_f, g)   # eq 4.12-4.13
    return beta


def kinematics(model, data, state, current=None, base_bias=True):
    """Outward pass (eq 5.1-5.10): fills data.X, E, v, c, G and p (bias forces -beta^H; the
    vehicle's only with base_bias), data.R0 (vehicle to world) and data.vf0 (current velocity in
    vehicle coordinates). Returns data."""
    v_f_w, a_f_w = current_input(current, state.t)
    R0 = euler_to_rotation(state.eta[3:])
    # rows: gravity (eq 5.2), current velocity (eq 5.1) and acceleration (eq 5.3), body frame
    G = np.array((model.g_world, v_f_w, a_f_w)) @ R0
    v0 = np.zeros(6) if model.fixed_base else np.array(state.nu, dtype=float)
    data.R0, data.vf0 = R0, G[1]
    data.v[0], data.G[0] = v0, G
    if base_bias:
        data.p[0] = -hydrodynamic_bias(model, 0, v0, G[0], G[1], G[2])
    q, qd = state.q, state.qd
    X, V, C, P, GG, EE = data.X, data.v, data.c, data.p, data.G, data.E
    parent, S, St, sidx = model.parent, model.S, model.S_tuple, model.s_index
    for i in range(1, model.nb):
        lam = parent[i]
        E, _ = joint_transform(model, i, q[i - 1], X[i])
        G = GG[lam] @ E.T                                      # eq 5.7
        qdi = qd[i - 1]
        v = X[i] @ V[lam]                                      # eq 5.6
        # eq 5.8a/b: c = v x (S qd), in floats (one per body per call)
        a0, a1, a2, w0, w1, w2 = v.tolist()
        x, y, z, r0, r1, r2 = St[i]
        C[i] = np.array((qdi * (w1 * z - w2 * y + a1 * r2 - a2 * r1),
                         qdi * (w2 * x - w0 * z + a2 * r0 - a0 * r2),
                         qdi * (w0 * y - w1 * x + a0 * r1 - a1 * r0),
                         qdi * (w1 * r2 - w2 * r1), qdi * (w2 * r0 - w0 * r2), qdi * (w0 * r1 - w1 * r0)))
        k = sidx[i]
        if k is None:
            v += S[i] * qdi
        else:
            v[k] += qdi
        V[i], GG[i], EE[i] = v, G, E
        P[i] = -hydrodynamic_bias(model, i, v, G[0], G[1], G[2])
    return data


def world_rotation(model, data, i):
    """R of body i in the world from the last ``kinematics`` call."""
    R = data.R0
    chain = []
    while i > 0:
        chain.append(i)
        i = model.parent[i]
    for k in reversed(chain):
        R = R @ data.E[k].T
    return R


def frames(model, state):
    """World poses (R, p) of every body (index = body) and, if defined, the end effector last."""
    R = euler_to_rotation(state.eta[3:])
    out = [(R, np.array(state.eta[:3], dtype=float))]
    for i, link in enumerate(model.desc.links, start=1):
        Rl, pl = link.transform(state.q[i - 1])
        Rp, pp = out[model.parent[i]]
        out.append((Rp @ Rl, pp + Rp @ pl))
    if model.ee_pos is not None:
        R, p = out[model.ee_body]
        out.append((R, p + R @ model.ee_pos))
    return out


def end_effector(model, state):
    """World position of the end effector."""
    if model.ee_pos is None:
        raise ValueError("this description has no end effector")
    return frames(model, state)[-1][1]
