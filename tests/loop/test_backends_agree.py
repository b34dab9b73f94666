"""The compiled loop (urvm_loop.c) and the Python loop (loop/reference.py) fail alike on bad input
through the sensors, the measurement, the keeper and the voltages: the same exception type and
message (``raise_failure`` gives the Python loop's exception for each failure of the C loop).

A failure at the first update (t = 0, the plant's initial state) is compared character for character.
A later one names a measurement the loops formed from states that agree to rounding (the module
docstring of tests/loop/test_closed_loop.py: numpy's arctan2 may differ from the C library's in the
last bit), so its numbers are compared to 1e-12 relative and everything else exactly."""
import math
import re

import numpy as np
import pytest

from urvm_mj import Plant
from urvm_mj.control import StationKeeper
from urvm_mj.control.sensors import Channel, Sensors
from urvm_mj.loop import Drive, Scenario, closed_loop, run
from urvm_mj.model import URVM
from urvm_mj.scenarios import THESIS_TORQUES

BACKENDS = ("native", "python")
_NUMBER = re.compile(r"-?(?:inf|nan|\d+(?:\.\d*)?(?:e[-+]?\d+)?)")


def _outcomes(duration=0.05, **sensor_channels):
    """{backend: (status, message, time the run stopped)} of the thesis scenario seen through
    Sensors(3, 4, **sensor_channels)."""
    out = {}
    for b in BACKENDS:
        o = run(Scenario(duration=duration, backend=b, sensors=Sensors(3, 4, **sensor_channels)), keep=True)
        out[b] = (o.status, o.message, o.plant.time)
    return out


def _same_to_rounding(a, b):
    """Messages equal but for their numbers, and those equal to 1e-12 relative (inf and nan exactly)."""
    assert _NUMBER.split(a) == _NUMBER.split(b), (a, b)
    for x, y in zip(_NUMBER.findall(a), _NUMBER.findall(b)):
        x, y = float(x), float(y)
        if math.isfinite(x) and math.isfinite(y):
            assert abs(x - y) <= 1e-12 * max(abs(x), abs(y)), (a, b)
        else:
            assert str(x) == str(y), (a, b)


def _agree(out, start):
    """Both runs failed at the same time with a message starting with ``start``, the same message
    (exactly at t = 0, else to rounding of its numbers)."""
    (sa, ma, ta), (sb, mb, tb) = out["native"], out["python"]
    assert (sa, ta) == (sb, tb) == ("error", tb), out
    assert mb.startswith(start), mb
    if tb == 0.0:
        assert ma == mb
    else:
        _same_to_rounding(ma, mb)


@pytest.mark.parametrize("channels, start", [
    (dict(position=Channel(sigma=1e308)), "ValueError: Measurement.eta is not finite: [-inf, inf, "),
    (dict(joint_positions=Channel(sigma=1e308)), "ValueError: Measurement.q is not finite: [-inf, "),
    (dict(propeller_rates=Channel(bias=1e308, quantum=1e-10, latency=2)),
     "ValueError: Measurement.omega is not finite: [inf, inf, inf, inf]"),
], ids=["position", "joint_positions", "propeller_rates"])
def test_sensors_that_make_the_measurement_non_finite_raise_the_measurement_error_on_both_loops(channels,
                                                                                              start):
    _agree(_outcomes(**channels), start)


def test_a_quantum_too_fine_for_the_value_gives_a_non_finite_measurement_on_both_loops():
    """y / quantum overflows: the C floor keeps inf, and so does the Python one (no OverflowError)."""
    out = _outcomes(position=Channel(bias=1e308, quantum=1e-10))
    _agree(out, "ValueError: Measurement.eta is not finite: [inf, inf, inf, 0.0, -0.0, 0.0]")
    out = _outcomes(joint_rates=Channel(quantum=1e-310))         # a joint rate of 1e-2 rad/s / 1e-310
    _agree(out, "ValueError: Measurement.qd is not finite: [inf, ")


@pytest.mark.parametrize("channels, start", [
    (dict(linear_velocity=Channel(bias=1e11)),
     "ValueError: StationKeeper: Measurement.nu = [100000000000.0, "),
    (dict(joint_rates=Channel(sigma=1e200)), "ValueError: StationKeeper: Measurement.qd = ["),
    (dict(attitude=Channel(sigma=1e308)), "ValueError: StationKeeper: Measurement.eta = ["),
    (dict(propeller_rates=Channel(bias=-1e308)), "ValueError: StationKeeper: Measurement.omega = [-1e+308, "),
], ids=["nu-thrust-unreachable", "qd-nan-thrust", "eta-nan-thrust", "omega-nan-voltages"])
def test_a_sensed_value_beyond_the_state_bound_is_named_by_the_keeper_on_both_loops(channels, start):
    """The keeper's update fails (unreachable or NaN thrust, NaN voltages) on a measurement beyond
    STATE_BOUND: both loops raise StationKeeper's error naming the sensed field, not the failure."""
    out = _outcomes(**channels)
    _agree(out, start)
    assert "is beyond 1e+10 (a diverged state); no control is computed from it" in out["python"][1]


def test_finite_voltages_beyond_the_bound_are_the_plants_refusal_on_both_loops():
    """A propeller-rate bias of 1e9 rad/s: the thruster feedback asks for ~3e14 V, finite: the plant
    refuses it (MuJoCo's bound on controls), on both loops (the compiled one said 'non-finite')."""
    out = _outcomes(propeller_rates=Channel(bias=1e9))
    _agree(out, "ValueError: voltage = [")
    assert "is beyond STATE_BOUND = 1e+10 (MuJoCo's bound on controls)" in out["python"][1]


@pytest.mark.parametrize("n, h", [(2, 4), (3, 5)])
def test_sensors_of_another_size_raise_the_python_error_on_both_loops(n, h):
    sensors = Sensors(n, h, position=Channel(sigma=0.1))
    msgs = {b: run(Scenario(duration=0.02, backend=b, sensors=sensors)).message for b in BACKENDS}
    assert msgs["native"] == msgs["python"]
    assert msgs["python"].startswith(f"ValueError: Sensors.apply: truth must be [eta 6, nu 6, q {n}, qd {n}, "
                                     f"omega {h}]")


def _desc():
    return URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)


def test_sensors_used_again_without_reset_raise_time_went_backwards_on_both_loops():
    """The compiled loop's sensors (the C twin) refuse what the Python ones refuse, in their words: the
    time of the twin's own last update, not a bare 'the sensors failed'."""
    errors = {}
    for b in BACKENDS:
        s = Sensors(3, 4, position=Channel(sigma=0.01))
        closed_loop(Plant(), 0.02, THESIS_TORQUES, keeper=StationKeeper(_desc()), backend=b, sensors=s)
        with pytest.raises(ValueError) as e:
            closed_loop(Plant(), 0.02, THESIS_TORQUES, keeper=StationKeeper(_desc()), backend=b, sensors=s)
        errors[b] = str(e.value)
    assert errors["native"] == errors["python"]
    assert re.fullmatch(r"Sensors\.apply: time went backwards \(0\.02\d* -> 0\.0\); call reset\(\)",
                        errors["python"]), errors


@pytest.mark.parametrize("first, second", [("native", "native"), ("native", "python"), ("python", "native")])
def test_a_sensed_run_continued_on_either_loop_is_the_python_loops_continuation(first, second):
    """A run continued (same plant, keeper and sensors) on the compiled loop starts with the keeper's
    held voltages (it started from zeros on the steps before the next update), and the sensors go on
    where the other loop left them (their Python and C twins share the run)."""
    channels = dict(position=Channel(sigma=0.01, rate=300.0), propeller_rates=Channel(sigma=1.0, latency=3),
                    joint_rates=Channel(quantum=1e-3, latency=1, rate=150.0))
    out = {}
    for a, b in ((first, second), ("python", "python")):
        plant, keeper, sensors = Plant(), StationKeeper(_desc()), Sensors(3, 4, seed=5, **channels)
        closed_loop(plant, 0.023, THESIS_TORQUES, keeper=keeper, backend=a, sensors=sensors)
        out[a, b] = closed_loop(plant, 0.031, THESIS_TORQUES, keeper=keeper, backend=b, sensors=sensors,
                                series="state")
    got, want = out[first, second], out["python", "python"]
    for key in ("eta", "nu", "q", "qd", "voltage", "s"):
        scale = float(np.max(np.abs(want[key])))
        assert float(np.max(np.abs(got[key] - want[key]))) <= 1e-9 * scale, key


@pytest.mark.filterwarnings("ignore:invalid value encountered")   # the allocation on its way to the error
@pytest.mark.parametrize("kind", ["thrust", "wrench"])
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_a_non_finite_drive_demand_raises_the_same_error_on_both_loops(kind, value):
    """A demand written past ``Drive.set_demand`` is checked by ``closed_loop`` as ``set_demand`` checks it,
    before either loop runs."""
    errors = {}
    for b in BACKENDS:
        d = Drive(URVM.thesis(), kind=kind)
        d.demand = np.full(d.size, value)
        with pytest.raises(ValueError) as e:
            closed_loop(Plant(), 0.02, None, drive=d, backend=b)
        errors[b] = (type(e.value), str(e.value))
    assert errors["native"] == errors["python"]
    assert errors["python"][1].startswith(f"Drive: the {kind} demand must be {d.size} finite numbers")


@pytest.mark.parametrize("backend", ["native", "python"])
def test_a_drive_demand_of_the_wrong_length_is_refused_before_running_on_both_loops(backend):
    drive = Drive(URVM.thesis(), [7.0, 0, -3.0, 0], kind="thrust")
    drive.demand = np.array([1.0, 2.0, 3.0])         # assigned past set_demand: 3 numbers for 4 thrusters
    with pytest.raises(ValueError, match="Drive: the thrust demand must be 4 finite numbers"):
        closed_loop(Plant(fixed_base=True), 0.01, None, drive=drive, backend=backend)
