"""station-keeping (6.4): the claims of docs/experiments/station-keeping.md on the thesis torques and
on two other pilot profiles.

Durations are shortened (the thesis torque switches at 2 s; 3 s covers both phases); the 10 s
numbers come from ``urvm-mj experiment station-keeping`` (see the README section)."""
import matplotlib
import numpy as np
import pytest

from urvm_mj.experiments.station_keeping import figures, simulate
from urvm_mj.scenarios import THESIS_TORQUES, PiecewiseTorque, SinusoidTorque

matplotlib.use("Agg")
DOFS = ("x", "y", "psi")


@pytest.fixture(scope="module")
def thesis_run():
    return simulate(tau=THESIS_TORQUES, duration=3.0, progress=False)


@pytest.mark.slow
def test_control_cuts_every_horizontal_error_by_100x(thesis_run):
    m = thesis_run.metrics
    for d in DOFS:
        ratio = m[f"error_ratio_{d}_released_over_controlled"]
        assert ratio >= 100, (d, ratio)


@pytest.mark.slow
def test_s_stays_inside_the_boundary_layer(thesis_run):
    m = thesis_run.metrics
    for d in DOFS:
        assert m[f"reaching_time_{d}_s"] is not None and m[f"reaching_time_{d}_s"] <= 0.1
        assert m[f"max_abs_s_over_phi_{d}_after_reaching"] <= 1.0


@pytest.mark.slow
def test_commanded_wrench_does_not_chatter(thesis_run):
    """Total variation at every 1 ms control step vs at the 10 ms samples: ~1 for a smooth signal,
    >> 1 when it switches between samples (chattering)."""
    m = thesis_run.metrics
    for d in DOFS:
        assert m[f"wrench_tv_ratio_{d}_every_step_over_sampled"] < 1.05


@pytest.mark.slow
def test_end_effector_path_nearly_overlaps_the_ideal(thesis_run):
    m = thesis_run.metrics
    assert m["ee_deviation_rms_ratio_released_over_controlled"] >= 100
    assert m["ee_deviation_max_controlled_m"] < 0.005


@pytest.mark.slow
def test_series_and_figures(thesis_run, tmp_path):
    import matplotlib.pyplot as plt
    c = thesis_run.case("controlled")
    T = len(c["t"])
    assert c["s"].shape == c["boundary_layer"].shape == (T, 3) and thesis_run.info["dofs"] == list(DOFS)
    for name, width in (("wrench_cmd", 6), ("wrench_delivered", 6), ("thrust_cmd", 4), ("ua_est", 4),
                        ("error_body", 6), ("ee_ideal", 3), ("coupling_wrench", 6)):
        assert c[name].shape == (T, width), name
    assert np.array_equal(c["ee_ideal"], thesis_run.case("fixed")["ee"])
    figures(thesis_run, tmp_path, plt)
    assert len(list(tmp_path.glob("fig6_*.png"))) == 10


PROFILES = {
    "sinusoidal joint-1 torque": SinusoidTorque(amplitude=(1.5, 0, 0), frequency=(0.5, 0, 0)),
    "joints 2 and 3 out of the horizontal plane": PiecewiseTorque(breaks=(1.0,),
                                                                  taus=((0.8, 1.2, -0.8), (0.0, 0.05, 0.05))),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PROFILES))
def test_other_pilot_profiles_10x(name):
    r = simulate(tau=PROFILES[name], duration=3.0, cases=("released", "controlled"), progress=False)
    for d in DOFS:
        assert r.metrics[f"error_ratio_{d}_released_over_controlled"] >= 10, (name, d, r.metrics)
