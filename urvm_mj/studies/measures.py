"""Reductions of a run's series to a study's numbers: end-effector paths, error areas, saturation."""
import numpy as np

from ..state import euler_to_rotation


def trapz(y, t):
    """The trapezoidal integral of samples y(t) (time first)."""
    y, t = np.asarray(y, dtype=float), np.asarray(t, dtype=float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _rodrigues(axis, q):
    """(T, 3, 3) rotations by the angles q (T,) about the unit ``axis`` (``description.axis_rotation``)."""
    a = np.asarray(axis, dtype=float)
    K = np.array(((0.0, -a[2], a[1]), (a[2], 0.0, -a[0]), (-a[1], a[0], 0.0)))
    return np.eye(3) + np.sin(q)[:, None, None] * K + (1.0 - np.cos(q))[:, None, None] * (K @ K)


def ee_path(desc, eta, q):
    """World end-effector positions (T, 3) of description ``desc`` along the series eta (T, 6) and
    q (T, n): the kinematics of ``urvm_mj.model.frames``, vectorised over time (each link's
    placement R0, pos, anchor and axis, revolute or prismatic; tree parents)."""
    eta, q = np.atleast_2d(np.asarray(eta, dtype=float)), np.atleast_2d(np.asarray(q, dtype=float))
    if desc.end_effector is None:
        raise ValueError(f"description {desc.name!r} has no end effector")
    phi, theta, psi = eta[:, 3], eta[:, 4], eta[:, 5]
    R = np.moveaxis(euler_to_rotation((phi, theta, psi)), -1, 0)          # (T, 3, 3)
    frames = [(R, eta[:, :3])]
    for i, link in enumerate(desc.links, start=1):
        R0 = link.rotation
        qi = q[:, i - 1]
        if link.joint == "prismatic":
            Rl = np.broadcast_to(R0, (qi.size, 3, 3))
            pl = link.pos + (R0 @ link.axis)[None, :] * qi[:, None]
        else:
            Rq = _rodrigues(link.axis, qi)
            Rl = R0 @ Rq
            pl = link.pos + np.einsum("ij,tj->ti", R0, link.anchor - Rq @ link.anchor)
        Rp, pp = frames[link.parent]
        frames.append((Rp @ Rl, pp + np.einsum("tij,tj->ti", Rp, pl)))
    Rb, pb = frames[desc.end_effector_body]
    return pb + np.einsum("tij,j->ti", Rb, desc.end_effector)


def saturated_time(thrust_cmd, t, limit):
    """Seconds during which some thruster is commanded at its thrust limit (0 without a limit)."""
    if limit is None or not np.isfinite(limit):
        return 0.0
    at = np.any(np.abs(np.asarray(thrust_cmd, dtype=float)) >= limit * (1.0 - 1e-9), axis=1).astype(float)
    return trapz(at, t)
