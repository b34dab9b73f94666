"""comparative (6.5): ABA vs Newton-Euler station keepers under the 1 m/s, 0.2 s current pulse.

Measured (10 s, README): the end-effector error areas differ by 0.2% (E.4 b_hat: ABA 0.16% worse;
inertia='model': ABA 0.22% better), not the thesis' 10%. These tests check the scenario and the
reporting on a 1 s run; they do not claim an ABA advantage the model does not show."""
import matplotlib
import numpy as np
import pytest

from urvm_mj.experiments.comparative import figures, simulate

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def result():
    return simulate(duration=1.0, progress=False)


@pytest.mark.slow
def test_pulse_displaces_the_vehicle_and_both_controllers_recover(result):
    for name in ("aba", "newton-euler"):
        e = result.case(name)["error_body"]
        peak = np.max(np.abs(e[:, :2]), axis=0)
        assert np.all(peak > 0.05), (name, peak)                # the impulsive load is felt
        assert np.all(np.abs(e[-1, :2]) < 0.8 * peak), name      # and is being corrected
        assert np.max(np.abs(result.case(name)["thrust_cmd"])) <= 20.0 + 1e-9   # thrust limit held


@pytest.mark.slow
def test_error_areas_and_ratio_are_reported(result, tmp_path):
    m = result.metrics
    a, n = m["ee_error_area_aba_m_s"], m["ee_error_area_newton-euler_m_s"]
    assert a > 0 and n > 0 and m["ee_error_area_ratio_aba_over_newton_euler"] == pytest.approx(a / n)
    assert 0.9 < a / n < 1.1       # measured: the two agree within 1% here (README)
    import matplotlib.pyplot as plt
    figures(result, tmp_path, plt)
    assert {p.name for p in tmp_path.iterdir()} == {"fig6_25_ee_error.png", "fig6_26_vehicle_error.png"}
