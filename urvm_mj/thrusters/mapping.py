"""The thruster map Lambda (thesis eq 4.46): body wrench = Lambda @ thrusts."""
import numpy as np

from ..spatial3 import cross


def thruster_map(positions, directions):
    """6 x h matrix whose column k is the wrench [d_k; r_k x d_k] of unit thrust of thruster k.

    positions, directions: (h, 3) arrays in the vehicle body frame about its CoM (Fossen order
    of the wrench, [X Y Z K M N]); directions are normalised here.
    """
    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    D = np.asarray(directions, dtype=float).reshape(-1, 3)
    n = np.linalg.norm(D, axis=1)
    if np.any(n == 0) or not np.all(np.isfinite(D)):
        raise ValueError(f"thruster directions must be finite non-zero vectors, got {D.tolist()}")
    D = D / n[:, None]
    return np.array([np.concatenate((d, cross(r, d))) for r, d in zip(P, D)]).T.reshape(6, len(P))
