"""thruster-control (Fig 6.7-6.9): 7 N from rest is delivered within 1% and stays; u_a^e follows u_a."""
import matplotlib
import pytest

from urvm_mj.experiments.thruster_control import figures, settling_time, simulate

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def result():
    return simulate(duration=0.6, record_every=1, progress=False)


def test_thrust_reaches_7N_within_1_percent_and_stays(result):
    m = result.metrics
    assert m["settling_time_1pct_s"] is not None and m["settling_time_1pct_s"] <= 0.01
    assert m["max_abs_thrust_error_after_settling_N"] <= 0.07
    assert m["max_abs_thrust_other_thrusters_N"] == 0.0


def test_observer_follows_the_plants_inflow(result):
    c = result.case("control")
    m = result.metrics
    assert c["ua"][-1, 0] > 2.0                                  # the inflow built up (toward ~2.77 m/s)
    assert m["max_abs_ua_observer_error_m_s"] < 0.01             # < 0.5% of the final inflow


def test_literal_kfb_diverges_at_1ms_and_is_why_the_gain_is_zoh_matched():
    from urvm_mj import SimulationDiverged
    from urvm_mj.control import ThrustUnreachable
    with pytest.raises((SimulationDiverged, ThrustUnreachable)):
        simulate(duration=0.02, discrete_gain=False, progress=False)


def test_settling_time_helper():
    import numpy as np
    t = np.arange(5.0)
    assert settling_time(t, np.array([0, 5, 7.2, 7.0, 7.01]), 7.0) == 3.0
    assert settling_time(t, np.array([0, 7, 7, 7, 5]), 7.0) is None


def test_figures(result, tmp_path):
    import matplotlib.pyplot as plt
    figures(result, tmp_path, plt)
    assert {p.name for p in tmp_path.iterdir()} == {"fig6_7_thrust.png", "fig6_8_omega.png", "fig6_9_ua.png"}
