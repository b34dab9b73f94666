"""Thruster allocation: body wrench f (Fossen [X Y Z K M N]) -> thrusts tau with Lambda tau = f (eq 4.46).

``even``: the thesis' split (6.4): surge force shared equally by the two surge thrusters, sway
force by the two sway thrusters, and the yaw moment half by each pair (differentially).
``pinv``: minimum-norm least squares from Lambda, for any layout, with thrust limits handled by
redistribution (saturated thrusters are fixed at their limit and the rest re-solved).
"""
import numpy as np

X, Y, N = 0, 1, 5


class EvenSplit:
    """The thesis' even split (6.4). Needs two thrusters along +-x (surge pair) and two along +-y
    (sway pair), each pair with a yaw lever: per pair, [force; moment] = [F; N/2] is a 2x2 solve on
    the pair's columns of Lambda, so Lambda tau = f exactly for f in the X, Y, N directions."""

    def __init__(self, Lam, names=None, limits=None):
        Lam = np.asarray(Lam, dtype=float)
        names = names or [f"#{i}" for i in range(Lam.shape[1])]
        d = Lam[:3]
        surge = [i for i in range(Lam.shape[1]) if abs(abs(d[X, i]) - 1) < 1e-9]
        sway = [i for i in range(Lam.shape[1]) if abs(abs(d[Y, i]) - 1) < 1e-9]
        if len(surge) != 2 or len(sway) != 2 or len(surge) + len(sway) != Lam.shape[1]:
            raise ValueError(f"even allocation needs exactly two thrusters along +-x and two along +-y; "
                             f"thrusters {names} have directions {np.round(d.T, 6).tolist()} "
                             f"(use allocation='pinv' for other layouts)")
        self.pairs = []
        for row, ix in ((X, surge), (Y, sway)):
            A = Lam[[row, N]][:, ix]
            if abs(np.linalg.det(A)) < 1e-9:
                raise ValueError(f"even allocation: thrusters {[names[i] for i in ix]} have no differential "
                                 f"yaw lever (columns {A.tolist()})")
            self.pairs.append((row, np.array(ix), np.linalg.inv(A)))
        self.Lam, self.h = Lam, Lam.shape[1]
        self.limits = _limits(limits, self.h)

    def __call__(self, f):
        f = np.asarray(f, dtype=float).reshape(6)
        tau = np.zeros(self.h)
        for row, ix, Ainv in self.pairs:
            tau[ix] = Ainv @ np.array([f[row], 0.5 * f[N]])
        return tau if self.limits is None else np.clip(tau, *self.limits)


class PseudoInverse:
    """tau = pinv(Lambda) f (eq 4.46 solved in the least-squares, minimum-norm sense); with limits
    (lo, hi), thrusters that would exceed them are fixed at the limit and the others re-solved for
    the remaining wrench, until none exceeds (at most h rounds)."""

    def __init__(self, Lam, names=None, limits=None):
        self.Lam = np.asarray(Lam, dtype=float)
        self.h = self.Lam.shape[1]
        self.pinv = np.linalg.pinv(self.Lam)
        self.limits = _limits(limits, self.h)

    def __call__(self, f):
        f = np.asarray(f, dtype=float).reshape(6)
        tau = self.pinv @ f
        if self.limits is None:
            return tau
        lo, hi = self.limits
        free = np.ones(self.h, dtype=bool)
        fixed = np.zeros(self.h)
        for _ in range(self.h):
            over = free & ((tau < lo) | (tau > hi))
            if not over.any():
                break
            fixed[over] = np.clip(tau[over], lo[over], hi[over])
            free &= ~over
            tau = fixed.copy()
            if free.any():
                tau[free] = np.linalg.pinv(self.Lam[:, free]) @ (f - self.Lam[:, ~free] @ fixed[~free])
        return np.clip(tau, lo, hi)


def _limits(limits, h):
    """(lo, hi) per thruster from a limit |T| <= L (a number > 0), a pair (lo, hi) for every thruster
    or a 2 x h array; anything else refused naming the value (a NaN would clip every thrust to NaN,
    a negative number is not read as its absolute value)."""
    if limits is None:
        return None
    try:
        lim = np.asarray(limits, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"thrust limits must be a number, (lo, hi) or a 2 x {h} array of numbers (N), "
                         f"got {limits!r}") from None
    if np.any(np.isnan(lim)):
        raise ValueError(f"thrust limits must not be NaN, got {lim.tolist()}")
    if lim.ndim == 0:
        if not lim > 0:
            raise ValueError(f"a thrust limit |T| <= L needs L > 0 N, got {float(lim)}")
        lo, hi = -lim * np.ones(h), lim * np.ones(h)
    elif lim.shape == (2,):
        lo, hi = lim[0] * np.ones(h), lim[1] * np.ones(h)
    elif lim.shape == (2, h):
        lo, hi = lim
    else:
        raise ValueError(f"thrust limits must be a number, (lo, hi) or a 2 x {h} array, "
                         f"got shape {lim.shape}")
    if np.any(lo >= hi):
        raise ValueError(f"thrust limits: lower {lo.tolist()} not below upper {hi.tolist()}")
    return lo, hi


ALLOCATORS = {"even": EvenSplit, "pinv": PseudoInverse}


def allocator(kind, Lam, names=None, limits=None):
    """An allocation function f -> tau for Lambda: kind 'even' (thesis 6.4) or 'pinv'."""
    if kind not in ALLOCATORS:
        raise ValueError(f"allocation must be one of {sorted(ALLOCATORS)}, got {kind!r}")
    return ALLOCATORS[kind](Lam, names=names, limits=limits)
