"""The controller sees only what a Measurement carries (urvm_mj/control/measurement.py)."""
import dataclasses

import numpy as np
import pytest

from urvm_mj import Plant
from urvm_mj.control import Measurement
from urvm_mj.hydro import Pulse


def test_fields_are_exactly_the_allowed_ones():
    names = {f.name for f in dataclasses.fields(Measurement)}
    assert names == {"t", "eta", "nu", "q", "qd", "tau", "omega", "current"}


def test_from_plant_copies_state_and_never_ua():
    p = Plant()
    p.set_state(nu=[0.1, 0, 0, 0, 0, 0.2], qd=[0.3, 0, 0], omega=[10, 20, 30, 40], ua=[1, 2, 3, 4])
    m = Measurement.from_plant(p, tau=[2.5, 0, 0])
    s = p.state
    assert np.array_equal(m.nu, s.nu) and np.array_equal(m.omega, s.omega) and np.array_equal(m.qd, s.qd)
    assert not hasattr(m, "ua") and m.current is None
    assert np.array_equal(m.tau, [2.5, 0, 0])
    with pytest.raises(ValueError):
        m.nu[0] = 1.0                                   # read-only: no aliasing into the plant
    cur = Pulse((1, 1, 0), duration=0.2, ramp=0.05)
    m = Measurement.from_plant(p, current=cur)
    assert np.array_equal(m.current[0], cur(p.time)[0])
    with pytest.raises(ValueError, match="tau"):
        Measurement.from_plant(p, tau=[1.0])
