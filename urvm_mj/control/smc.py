"""SISO sliding-mode control of one vehicle degree of freedom (thesis 6.2, eq 6.1-6.39, after Slotine
& Li).

For a DOF with body-frame error e (position error R^T (p - p_d) for x, y, z; wrapped Euler-angle
error for phi, theta, psi) and velocity error e_dot = nu_j - nu_d,j, the model is
nu_dot_j = f + b u_c (eq 6.11) with f_hat the predicted acceleration at zero control (eq 6.9):

    s     = e_dot + lambda e                                                    (eq 6.12)
    b_hat = (b_min b_max)^(1/2),   beta = (b_max / b_min)^(1/2)                 (eq 6.15, 6.17)
    k     = beta (F + eta) + (beta - 1)(|f_hat| + |-a_d + lambda e_dot|)        (eq 6.35)
    u_c   = b_hat^-1 (-f_hat + a_d - lambda e_dot - k sat(s / Phi))             (eq 6.36-6.39)

Units (assumption A10). b is an inverse inertia (1/kg, 1/(kg m^2)). ``AxisGains`` stores the
bounds of the inertia 1/b (kg, kg m^2): the main study's E.4 numbers are written that way
(b_hat^-1 = sqrt(36 x 44.44) = 40 kg), the comparative study's as b itself
(1/sqrt(0.0208 x 0.03) = 40 kg); the presets convert, so the same law serves both.

Names: the thesis' reaching gain eta and boundary-layer width Phi are ``reaching_gain`` and
``boundary_layer`` here (eta and phi are the pose and the roll angle everywhere else).
"""
from dataclasses import dataclass, replace

import numpy as np

from ..checks import scalar
from ..model import ArticulatedBodyModel
from ..state import State

DOFS = ("x", "y", "z", "phi", "theta", "psi")   # the vehicle DOFs, in the order of eta and nu


def dof_index(name):
    """The column of DOF ``name`` in eta, nu and every body-frame 6-vector (wrench, error_body)."""
    if name not in DOFS:
        raise ValueError(f"unknown vehicle DOF {name!r}; DOFs are {DOFS}")
    return DOFS.index(name)


@dataclass(frozen=True)
class AxisGains:
    """Gains of one SISO controller. inertia_min/max bound 1/b (kg or kg m^2); F and the reaching
    gain eta (``reaching_gain``) in the DOF's acceleration units (m/s^2 or rad/s^2); the boundary
    layer Phi (``boundary_layer``) bounds s (m/s or rad/s); lam in 1/s.
    The model-error bound is F + F_rel |f_hat| (E.4: F = 1 in the main study, 0.6 |f_hat| in the
    comparative one, |f_hat - 1.6 f_hat|)."""
    inertia_min: float
    inertia_max: float
    lam: float = 3.14
    reaching_gain: float = 0.5     # eta of eq 6.35
    boundary_layer: float = 0.02   # Phi of eq 6.36-6.37
    F: float = 1.0
    F_rel: float = 0.0

    def __post_init__(self):
        for name in ("inertia_min", "inertia_max", "lam", "boundary_layer"):
            scalar(getattr(self, name), f"AxisGains.{name}", positive=True)
        for name in ("reaching_gain", "F", "F_rel"):
            scalar(getattr(self, name), f"AxisGains.{name}", nonneg=True)
        if self.inertia_max < self.inertia_min:
            raise ValueError(f"AxisGains: inertia_max {self.inertia_max} < inertia_min {self.inertia_min}")

    @classmethod
    def from_b(cls, b_min, b_max, **kw):
        """From bounds on b itself (1/kg, 1/(kg m^2)), as E.4 writes the comparative study's."""
        return cls(inertia_min=1.0 / b_max, inertia_max=1.0 / b_min, **kw)

    @property
    def inertia_hat(self):
        """b_hat^-1 = (m_min m_max)^(1/2) (eq 6.15)."""
        return float(np.sqrt(self.inertia_min * self.inertia_max))

    @property
    def beta(self):
        """Gain margin (b_max / b_min)^(1/2) (eq 6.17)."""
        return float(np.sqrt(self.inertia_max / self.inertia_min))


def sat(x):
    """sat(s/Phi) (eq 6.36-6.37)."""
    return float(np.clip(x, -1.0, 1.0))


def sliding_acceleration(g: AxisGains, e, e_dot, f_hat, a_d=0.0):
    """(a_c, s, k): the bracket of eq 6.39, a_c = -f_hat + a_d - lambda e_dot - k sat(s/Phi), i.e. the
    acceleration the control must add, with s (eq 6.12) and k (eq 6.35)."""
    s = e_dot + g.lam * e                                                          # eq 6.12
    F = g.F + g.F_rel * abs(f_hat)
    k = g.beta * (F + g.reaching_gain) + (g.beta - 1.0) * (abs(f_hat) + abs(-a_d + g.lam * e_dot))  # eq 6.35
    return -f_hat + a_d - g.lam * e_dot - k * sat(s / g.boundary_layer), s, k


def sliding_mode(g: AxisGains, e, e_dot, f_hat, a_d=0.0):
    """(u_c, s, k) of eq 6.12, 6.35, 6.39 for one DOF: error e, velocity error e_dot, model
    acceleration f_hat at zero control, desired acceleration a_d; u_c = b_hat^-1 a_c."""
    a_c, s, k = sliding_acceleration(g, e, e_dot, f_hat, a_d)
    return g.inertia_hat * a_c, s, k


class MissingGains(KeyError, ValueError):
    """No gains for a DOF: a KeyError to a mapping's caller, a ValueError (a wrong option value) to a
    controller's (the way numpy's AxisError is both a ValueError and an IndexError)."""

    def __str__(self):   # the message itself, not KeyError's repr of it
        return str(self.args[0]) if self.args else ""


class SMCGains:
    """Per-DOF AxisGains (a read-only mapping DOF name -> AxisGains)."""

    def __init__(self, axes):
        axes = dict(axes)
        for name, g in axes.items():
            dof_index(name)
            if not isinstance(g, AxisGains):
                raise TypeError(f"SMCGains[{name!r}] must be an AxisGains, got {type(g).__name__}")
        self._axes = axes

    def __getitem__(self, dof):
        if dof not in self._axes:
            raise MissingGains(f"no sliding-mode gains for DOF {dof!r} (have {sorted(self._axes)}); "
                           f"add them with gains.with_axis({dof!r}, AxisGains(...))")
        return self._axes[dof]

    def __contains__(self, dof):
        return dof in self._axes

    def __iter__(self):
        return iter(self._axes)

    def __repr__(self):
        return f"SMCGains({self._axes!r})"

    def with_axis(self, dof, gains):
        return SMCGains({**self._axes, dof: gains})

    def replace(self, dofs=None, **changes):
        """A copy with fields changed (e.g. boundary_layer=0.01), for all DOFs or for the DOFs named."""
        names = self._axes if dofs is None else ((dofs,) if isinstance(dofs, str) else dofs)
        return SMCGains({d: (replace(g, **changes) if d in names else g) for d, g in self._axes.items()})

    @classmethod
    def from_model(cls, descs, dofs=DOFS, margin=0.1, n_poses=40, seed=5, **axis):
        """Gains for any vehicle from its model: per DOF j, the inertia 1/b_j = 1 / (I0^-1)_jj the
        SISO law sees (the vehicle's articulated-body inertia at rest, ABA, eq 6.11), bounded over
        ``n_poses`` joint poses drawn uniformly in [-pi, pi] (seeded) for each description of
        ``descs`` (one ``URVM`` or several, e.g. the true and the estimated one) and widened by
        ``margin`` on both sides; ``axis`` sets the other AxisGains fields (lam, boundary_layer ...),
        the thesis' (E.4) by default. This is how E.4's bounds are made for the thesis vehicle."""
        descs = (descs,) if hasattr(descs, "links") else tuple(descs)
        margin = scalar(margin, "SMCGains.from_model: margin", nonneg=True)
        if margin >= 1:
            raise ValueError(f"SMCGains.from_model: margin must be < 1 (a fraction), got {margin}")
        rng = np.random.default_rng(seed)
        inertia = []
        for d in descs:
            model = ArticulatedBodyModel(d)
            n, h = len(d.links), len(d.thrusters)
            for _ in range(int(n_poses)):
                s = State(q=rng.uniform(-np.pi, np.pi, n), qd=np.zeros(n), omega=np.zeros(h), ua=np.zeros(h))
                inertia.append(1.0 / np.diag(np.linalg.inv(model.forward_dynamics(s).I0)))
        lo, hi = np.min(inertia, axis=0) * (1 - margin), np.max(inertia, axis=0) * (1 + margin)
        return cls({d: AxisGains(float(lo[dof_index(d)]), float(hi[dof_index(d)]), **axis) for d in dofs})

    @classmethod
    def thesis(cls):
        """Appendix E.4, main study (6.4): lambda 3.14, eta 0.5, Phi 0.02, F 1; inertia bounds
        36-44.44 kg for surge and sway, 1.287-1.5889 kg m^2 for yaw."""
        lin = AxisGains(36.0, 44.44)
        return cls({"x": lin, "y": lin, "psi": AxisGains(1.2870, 1.5889)})

    @classmethod
    def comparative(cls):
        """Appendix E.4, comparative study (6.5): b bounds 0.0208-0.03 1/kg (surge, sway) and
        0.5828-0.8392 1/(kg m^2) (yaw), Phi 0.015, F = |f_hat - 1.6 f_hat| = 0.6 |f_hat|."""
        kw = dict(lam=3.14, reaching_gain=0.5, boundary_layer=0.015, F=0.0, F_rel=0.6)
        lin = AxisGains.from_b(0.0208, 0.03, **kw)
        return cls({"x": lin, "y": lin, "psi": AxisGains.from_b(0.5828, 0.8392, **kw)})
