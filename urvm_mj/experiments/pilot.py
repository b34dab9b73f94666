"""The pilot's joint-torque profiles (what drives the arm in every scenario): data, not code paths."""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PiecewiseTorque:
    """tau(t) = taus[k] for breaks[k-1] < t <= breaks[k] (and the last value after the last break).

    The thesis' profile (5.3.2): PiecewiseTorque(breaks=(2.0,), taus=((2.5, 0, 0), (0.01, 0, 0))).
    """
    breaks: tuple
    taus: tuple

    def __post_init__(self):
        taus = np.asarray(self.taus, dtype=float)
        if taus.ndim != 2 or len(taus) != len(self.breaks) + 1:
            raise ValueError(f"PiecewiseTorque needs len(taus) == len(breaks) + 1 torque vectors, "
                             f"got {len(self.taus)} for {len(self.breaks)} breaks")
        if not np.all(np.isfinite(taus)) or np.any(np.diff(self.breaks) <= 0):
            raise ValueError("PiecewiseTorque: torques must be finite and breaks increasing")

    def __call__(self, t):
        k = int(np.searchsorted(np.asarray(self.breaks, dtype=float), t, side="left"))
        return np.array(self.taus[k], dtype=float)


@dataclass(frozen=True)
class SinusoidTorque:
    """tau_j(t) = offset_j + amplitude_j sin(2 pi frequency_j t + phase_j)."""
    amplitude: tuple
    frequency: tuple
    phase: tuple = None
    offset: tuple = None

    def __call__(self, t):
        a = np.asarray(self.amplitude, dtype=float)
        f = np.asarray(self.frequency, dtype=float)
        ph = np.zeros_like(a) if self.phase is None else np.asarray(self.phase, dtype=float)
        off = np.zeros_like(a) if self.offset is None else np.asarray(self.offset, dtype=float)
        return off + a * np.sin(2 * np.pi * f * t + ph)


THESIS = PiecewiseTorque(breaks=(2.0,), taus=((2.5, 0.0, 0.0), (0.01, 0.0, 0.0)))
