"""Buoyancy and fluid-acceleration (Froude-Krylov) force (thesis eq 4.12-4.13)."""
import numpy as np

from ..spatial3 import cross


def buoyancy_wrench(displaced_mass, center, a_f, g):
    """m_f (a_f - a_g) applied at the centre of buoyancy, as [f; b x f] (Fossen order).

    ``a_f``, ``g``: fluid acceleration and gravity (world [0, 0, +9.81] in a z-down
    world), both in body coordinates; ``center``: centre of buoyancy in the body frame.
    Gravity itself (on the body's own mass) is applied by MuJoCo, not here.
    """
    f = displaced_mass * (np.asarray(a_f) - np.asarray(g))
    return np.concatenate((f, cross(center, f)))
