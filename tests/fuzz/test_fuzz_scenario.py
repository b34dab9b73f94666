"""Fuzz: ``loop.Scenario`` fields. For any value of any field, either the Scenario refuses it when made
(a ValueError naming ``Scenario.<field>``) or it is made, and then ``run_many`` returns an Outcome for
it -- "ok", "diverged" or "error" with a message -- without raising, and the valid Scenarios batched
with it still run to their end (docs/closed-loop.md, "Scenario and run_many")."""
import math

import numpy as np
import pytest
from fuzz_helpers import HUGE, SPECIAL, finite, finite_floats, vectors
from hypothesis import given
from hypothesis import strategies as st

from urvm_mj.control import SMCGains
from urvm_mj.control.sensors import Sensors
from urvm_mj.hydro import Constant, Pulse
from urvm_mj.loop import Scenario, run_many

pytestmark = pytest.mark.fuzz

DURATION = 0.02
JUNK = st.sampled_from((None, "x", "", 0, -1, 1.5, True, math.nan, math.inf, b"1", [1], {"a": 1}, (),
                        object()))


def _raises(t):
    raise RuntimeError("the user's pilot failed")


def _numbers(low, high):
    return st.one_of(st.floats(low, high), st.sampled_from(SPECIAL + HUGE + (0.0, -1.0)), JUNK)


FIELDS = {
    "duration": st.one_of(st.floats(1e-4, 0.03), st.sampled_from((0.0, -1.0, 1e-9, 0.0005)), _numbers(0, 0)),
    "tau": st.one_of(vectors(3), st.sampled_from((lambda t: np.ones(3), lambda t: np.ones(2), _raises,
                                                  lambda t: "x", lambda t: np.full(3, np.nan)))),
    "current": st.one_of(vectors(3, bound=2.0), st.sampled_from((Constant((0.2, 0.0, 0.0)), lambda t: 0.0,
                                                                 Pulse((1.0, 0.0, 0.0), duration=0.01),
                                                                 _raises)), JUNK),
    "current_known": st.one_of(st.booleans(), JUNK),
    "initial": st.one_of(st.none(), st.dictionaries(st.sampled_from(("eta", "nu", "q", "qd", "omega", "ua",
                                                                     "t", "x")), vectors(6), max_size=2),
                         JUNK),
    "desc": st.one_of(st.none(), JUNK),
    "estimate_scale": _numbers(0.5, 3.0),
    "gains": st.one_of(st.none(), st.just(SMCGains.comparative()), JUNK),
    "dofs": st.one_of(st.sampled_from((("x",), ("x", "y", "psi"), ("x", "x"), ("surge",), "xy", ())), JUNK),
    "model": st.one_of(st.sampled_from(("aba", "newton-euler", "ne", "ABA")), JUNK),
    "inertia": st.one_of(st.sampled_from(("gains", "model", "exact")), JUNK),
    "allocation": st.one_of(st.sampled_from(("even", "pinv", "bogus")), JUNK),
    "period": st.one_of(st.floats(1e-3, 0.05), _numbers(0, 0)),
    "voltage_limit": st.one_of(st.none(), st.floats(-10, 50), _numbers(0, 0)),
    "thrust_limit": st.one_of(st.none(), finite_floats(50), vectors(4, bound=50), JUNK),
    "sensors": st.one_of(st.none(), st.just(Sensors(3, 4, position={"sigma": 0.01})), JUNK),
    "mjcf": st.one_of(st.none(), st.sampled_from(("/no/such/urvm.xml", "<mujoco/>", "<mujoco", 5)), JUNK),
    "integrator": st.one_of(st.sampled_from(("rk4", "euler", "implicitfast", "RK4", "bogus")), JUNK),
    "timestep": st.one_of(st.sampled_from((0.001, 0.002, 0.0005, 0.02)), _numbers(0, 0)),
    "case": st.one_of(st.sampled_from(("controlled", "released", "fixed", "welded")), JUNK),
    "record_every": st.one_of(st.integers(-2, 30), JUNK),
    "series": st.one_of(st.sampled_from(("state", "full", "all")), JUNK),
    "backend": st.one_of(st.sampled_from(("native", "python", "c")), JUNK),
    "seed": st.one_of(st.integers(-5, 2 ** 64 + 5), JUNK),
}


@given(fields=st.lists(st.sampled_from(sorted(FIELDS)), min_size=1, max_size=3, unique=True), data=st.data())
def test_any_scenario_is_refused_by_name_or_becomes_an_outcome(fields, data):
    kw = {"duration": DURATION}
    for f in fields:
        kw[f] = data.draw(FIELDS[f], label=f)
    try:
        sc = Scenario(**kw)
    except ValueError as e:
        named = {f"Scenario.{f}" for f in fields} | ({"Scenario.duration"} if "timestep" in fields else set())
        assert any(n in str(e) for n in named), f"{e!r} names none of {sorted(named)}"
        return
    good = Scenario(duration=DURATION)
    outs = run_many([sc, good], threads=2)
    bad, fine = outs
    assert bad.scenario is sc and fine.scenario is good
    assert fine.status == "ok" and fine.series["t"][-1] == pytest.approx(DURATION), fine.message
    assert bad.status in ("ok", "diverged", "error")
    if bad.status == "ok":
        assert bad.message == ""
        if bad.series:
            finite(bad.series["eta"], bad.series["q"])
    else:
        assert bad.message and bad.series == {}
