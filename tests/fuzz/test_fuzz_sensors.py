"""Fuzz: ``Sensors`` channels with arbitrary fields, through both closed loops.

Contract: building ``Sensors(3, 4, channel=fields)`` either raises a ValueError naming the channel and
the field, or gives sensors with which the compiled loop (urvm_loop.c with urvm_sensors.c) and the
Python loop (loop/reference.py with sensors.py) have the same outcome: both ok with the same series
to rounding (the loops' Measurements agree to rounding: tests/loop/test_closed_loop.py), or both
failed at the same time with the same exception type and message (its numbers aside: those are
checked by tests/loop/test_backends_agree.py).
"""
import re

import numpy as np
import pytest
from fuzz_helpers import HUGE, SPECIAL, vectors
from hypothesis import event, given
from hypothesis import strategies as st
from native_build import require_native

from urvm_mj.control.sensors import CHANNELS, MAX_LATENCY, Sensors
from urvm_mj.loop import Scenario, run

pytestmark = pytest.mark.fuzz

N, H = 3, 4                  # the thesis URVM
DURATION = 0.008             # 8 plant steps, 8 controller updates: enough for rates, latencies, holds
_NUMBER = re.compile(r"-?(?:inf|nan|\d+(?:\.\d*)?(?:e[-+]?\d+)?)")
TINY = (5e-324, 1e-310, 1e-300, 1e-12)

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(SPECIAL + HUGE + TINY),
                    st.floats(-1.0, 1.0), st.just(0.0), st.just(-0.0))
rates = st.one_of(st.none(), numbers, st.integers(-3, 10 ** 6), st.sampled_from([True, "5", 1j, 10 ** 400]))
latencies = st.one_of(st.integers(-2, 12), st.sampled_from([MAX_LATENCY, MAX_LATENCY + 1, 1.5, True, None]))


@st.composite
def channels(draw):
    """(channel name, a dict of its fields): any subset of the fields, each any value a caller might
    write, now and then an unknown field."""
    name = draw(st.sampled_from(CHANNELS))
    size = {"joint_positions": N, "joint_rates": N, "propeller_rates": H}.get(name, 3)
    values = {"sigma": st.one_of(numbers, vectors(size, bound=1e3)),
              "bias": st.one_of(numbers, vectors(size, bound=1e3)),
              "quantum": st.one_of(numbers, vectors(size, bound=1e3)),
              "rate": rates, "latency": latencies, "noise": numbers}
    fields = draw(st.lists(st.sampled_from(sorted(values)), min_size=1, max_size=4, unique=True))
    if "noise" in fields and draw(st.booleans()):
        fields.remove("noise")
    return name, {f: draw(values[f]) for f in fields}


def _outcome(sensors, backend):
    o = run(Scenario(duration=DURATION, backend=backend, sensors=sensors, series="state"), keep=True)
    return o.status, o.message, o.series, o.plant.time


@given(spec=channels(), seed=st.integers(0, 2 ** 64 - 1))
def test_sensors_are_refused_by_name_or_both_loops_agree(spec, seed):
    require_native()
    name, fields = spec
    try:
        sensors = Sensors(N, H, seed=seed, **{name: fields})
    except ValueError as e:
        msg = str(e)
        assert msg.startswith(f"Sensors: {name}"), msg
        assert "unknown field" in msg or any(f"{name}.{f}:" in msg for f in fields), msg
        event("refused")
        return
    (sa, ma, xa, ta), (sb, mb, xb, tb) = (_outcome(sensors, b) for b in ("native", "python"))
    assert (sa, ta) == (sb, tb), (ma, mb)
    event(f"ran: {sb} {mb.split(':')[0]}")
    assert _NUMBER.sub("#", ma) == _NUMBER.sub("#", mb), (ma, mb)
    assert set(xa) == set(xb)
    for k in xb:
        a, b = np.asarray(xa[k], dtype=float), np.asarray(xb[k], dtype=float)
        assert np.all(np.abs(a - b) <= 1e-9 * max(float(np.max(np.abs(b), initial=0.0)), 1e-300)), k
