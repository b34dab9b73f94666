"""What a scenario asks of the vehicle: the pilot's joint-torque profiles (what drives the arm),
shared by the thesis experiments (``urvm_mj.experiments``) and the tasks (``urvm_mj.env``).
Data, not code paths: a profile is a frozen callable t -> tau (N m per joint).
"""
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


THESIS_TORQUES = PiecewiseTorque(breaks=(2.0,), taus=((2.5, 0.0, 0.0), (0.01, 0.0, 0.0)))
"""The thesis' pilot (5.3.2): 2.5 N m on joint 1 until t = 2 s, then 0.01 N m (a 3-joint arm)."""

# Randomised pilot ("random"): per joint, tau_j = a_j sin(2 pi f_j t + phase_j) with
RANDOM_PILOT_AMPLITUDE = (2.5, 1.0, 1.0)   # N m, a_j ~ U(0, max_j)  (joint 1: the thesis' 2.5)
RANDOM_PILOT_FREQUENCY = (0.1, 1.0)        # Hz, f_j ~ U(lo, hi); phase_j ~ U(0, 2 pi)
PILOTS = ("thesis", "random", "none")


def check_pilot(option):
    """``option`` if it names a pilot (one of PILOTS or a callable t -> tau), else ValueError."""
    if not (callable(option) or (isinstance(option, str) and option in PILOTS)):
        raise ValueError(f"pilot must be 'thesis', 'random', 'none' or a callable t -> tau, got {option!r}")
    return option


def pilot(option, n_joints, random=None):
    """The profile named ``option`` for an arm of ``n_joints``: "thesis" (``THESIS_TORQUES``),
    "none" (zero torques), "random" (one sinusoid per joint drawn from ``random``, a
    ``numpy.random.RandomState``: see RANDOM_PILOT_*), or a callable t -> tau, returned as is."""
    if callable(check_pilot(option)):
        return option
    if option == "thesis":
        if n_joints != 3:
            raise ValueError(f"pilot='thesis' drives a 3-joint arm; this plant has {n_joints} joints")
        return THESIS_TORQUES
    if option == "none":
        return PiecewiseTorque(breaks=(), taus=(np.zeros(n_joints),))
    if random is None:
        raise ValueError("pilot='random' needs a random generator (numpy.random.RandomState)")
    amax = np.resize(np.asarray(RANDOM_PILOT_AMPLITUDE, dtype=float), n_joints)
    return SinusoidTorque(amplitude=tuple(random.uniform(0.0, amax)),
                          frequency=tuple(random.uniform(*RANDOM_PILOT_FREQUENCY, size=n_joints)),
                          phase=tuple(random.uniform(0.0, 2.0 * np.pi, size=n_joints)))


def profile(x):
    """An input of the run as a function of t: a callable as it is, None (zero) as None, anything
    else a constant held for the whole run (``tau=[1, 0, 0]``; the Plant checks its values)."""
    if x is None or callable(x):
        return x
    value = np.array(x)     # a copy: the caller's list may change while we run

    def constant(t):
        return value
    return constant
