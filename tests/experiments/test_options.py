"""Experiment options checked before stepping: durations that give no step,
thruster indices out of range, a constant pilot torque."""
import numpy as np
import pytest

from urvm_mj.experiments import fixed_base, mobile_base
from urvm_mj.experiments.arm_coupling import _ideal
from urvm_mj.experiments.comparative import simulate as comparative
from urvm_mj.experiments.station_keeping import simulate as station_keeping
from urvm_mj.experiments.thruster_control import simulate as thruster_control
from urvm_mj.experiments.thruster_step import simulate as thruster_step

SHORT = dict(progress=False)


@pytest.mark.parametrize("duration, match", [
    (0, "duration must be > 0, got 0.0"),
    (-1, "duration must be > 0, got -1.0"),
    (float("nan"), "duration must be finite"),
    ("1", "duration must be a real number, got str '1'"),
    (1e-5, r"duration = 1e-05 s is less than one plant step \(0.001 s\)"),
    (4e-4, r"duration = 0.0004 s is less than one plant step"),
])
def test_fixed_base_duration_refused_with_its_name(duration, match):
    with pytest.raises(ValueError, match=match):
        fixed_base(duration=duration, **SHORT)


@pytest.mark.parametrize("run, kw", [
    (mobile_base, {}), (thruster_step, {}), (thruster_control, {}), (station_keeping, {}), (comparative, {}),
    (thruster_step, {"settle": None}),
])
def test_every_experiment_checks_its_duration(run, kw):
    name = "settle" if "settle" in kw else "duration"
    with pytest.raises(ValueError, match=f"{name} = 0.0004 s is less than one plant step"):
        run(**{name: 4e-4}, **SHORT)


def test_one_step_is_enough():
    r = fixed_base(duration=1e-3, **SHORT)
    c = r.case("fixed")
    np.testing.assert_array_equal(c["t"], [0.0, 1e-3])       # the first and the last sample
    assert np.isfinite(r.metrics["q1_final_rad"]) and r.metrics["q1_final_rad"] > 0


@pytest.mark.parametrize("run", [thruster_step, thruster_control])
@pytest.mark.parametrize("bad", [7, 4, -1, 1.0, True, "bow"])
def test_thruster_index_out_of_range_is_refused(run, bad):
    with pytest.raises(ValueError, match=r"thruster (must be an index 0\.\.3|'bow' is not one)"):
        run(thruster=bad, duration=0.01, **SHORT)


def test_thruster_by_name_is_its_index():
    a = thruster_step(thruster="sway_fwd", duration=0.01, settle=0.01, advance_speeds=[0.0], **SHORT)
    b = thruster_step(thruster=2, duration=0.01, settle=0.01, advance_speeds=[0.0], **SHORT)
    assert a.metrics == b.metrics and a.metrics["thruster"] == "sway_fwd"


def test_mobile_base_takes_a_constant_torque():
    """tau=[1, 0, 0] is the constant profile, the same run as the callable t -> [1, 0, 0]."""
    a = mobile_base(tau=[1.0, 0.0, 0.0], duration=0.02, **SHORT)
    b = mobile_base(tau=lambda t: np.array([1.0, 0.0, 0.0]), duration=0.02, **SHORT)
    for case in a.cases:
        for k in a.cases[case]:
            np.testing.assert_array_equal(a.cases[case][k], b.cases[case][k])
    np.testing.assert_array_equal(a.case("released")["tau"][-1], [1.0, 0.0, 0.0])


def test_a_bad_constant_torque_names_tau():
    with pytest.raises(ValueError, match=r"tau .* must be 3 real numbers"):
        _ideal(None, "abc", 0.01, "rk4", 0.001, 10, False)
    with pytest.raises(ValueError, match="tau .*3 entries, got 2"):
        mobile_base(tau=[1.0, 0.0], duration=0.01, **SHORT)
