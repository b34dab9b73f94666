"""A current of your own: a wave-like oscillating current (a ``urvm_mj.hydro.Current`` subclass
returning the world-frame velocity *and* its acceleration, which drives the Froude-Krylov and
added-mass forces), acting on the thesis vehicle with the station keeper on and off.

    python examples/custom_current.py [--duration SECONDS]
"""
import argparse
from dataclasses import dataclass

import numpy as np

import urvm_mj
from urvm_mj.control import Measurement, SMCGains, StationKeeper
from urvm_mj.hydro import Current
from urvm_mj.model import URVM


@dataclass(frozen=True)
class Oscillating(Current):
    """v_f(t) = mean + amplitude sin(2 pi t / period), world frame."""
    mean: tuple = (0.1, 0.0, 0.0)
    amplitude: tuple = (0.2, 0.1, 0.0)
    period: float = 4.0

    def __call__(self, t):
        w = 2 * np.pi / self.period
        amp = np.asarray(self.amplitude)
        return np.asarray(self.mean) + amp * np.sin(w * t), amp * w * np.cos(w * t)


def run(current, duration, controlled):
    plant = urvm_mj.Plant(current=current)     # a Current of one's own is called every step
    keeper = None
    if controlled:
        est = URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)
        keeper = StationKeeper(est, gains=SMCGains.thesis(), dofs=("x", "y", "psi"))
    worst = np.zeros(3)
    for _ in range(max(1, round(duration / plant.timestep))):
        volts = None if keeper is None else keeper(Measurement.from_plant(plant, current=current))
        s = plant.step(voltage=volts)
        worst = np.maximum(worst, np.abs(s.eta[[0, 1, 5]]))
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=4.0, help="simulated seconds (default 4)")
    args = ap.parse_args(argv)
    current = Oscillating()
    # the acceleration must be the velocity's derivative (else the fluid forces are inconsistent)
    h, t = 1e-6, 0.7
    fd = (current(t + h)[0] - current(t - h)[0]) / (2 * h)
    assert np.allclose(fd, current(t)[1], atol=1e-6), (fd, current(t)[1])
    for controlled in (False, True):
        x, y, psi = run(current, args.duration, controlled)
        print(f"station keeping {'on ' if controlled else 'off'}: largest |x| {x:.4f} m, |y| {y:.4f} m, "
              f"|psi| {psi:.4f} rad over {args.duration} s")


if __name__ == "__main__":
    main()
