"""The thesis' chapter 5 runs: fixed base (5.3.2) and released vehicle (5.3.3)."""
import numpy as np
import pytest

from urvm_mj.experiments import fixed_base, mobile_base


@pytest.mark.slow
def test_fixed_base_only_joint_one_moves_and_the_tip_stays_on_its_circle():
    r = fixed_base(duration=10.0, record_every=10, progress=False)
    c = r.case("fixed")
    assert c["t"][-1] == pytest.approx(10.0)
    assert np.max(np.abs(c["q"][:, 1:])) < 1e-9
    j1 = np.array([0.298, 0.0, 0.0])
    radius = np.linalg.norm(c["ee"] - j1, axis=1)
    np.testing.assert_allclose(radius, 3 * 0.298, atol=1e-9)
    assert np.max(np.abs(c["ee"][:, 2])) < 1e-9
    assert c["q"][-1, 0] > 3.0          # the arm went a long way round
    # after t = 2 s the torque drops to 0.01 N m and drag slows the arm: qd1 falls
    i2 = np.searchsorted(c["t"], 2.0)
    assert c["qd"][-1, 0] < c["qd"][i2, 0]


@pytest.mark.slow
def test_released_vehicle_moves_only_in_the_horizontal_plane():
    r = mobile_base(duration=3.0, record_every=10, progress=False)
    rel, ideal = r.case("released"), r.case("ideal")
    eta = rel["eta"]
    assert np.max(np.abs(eta[:, [2, 3, 4]])) < 1e-6
    assert np.max(np.abs(eta[:, 0])) > 1e-2
    assert np.max(np.abs(eta[:, 1])) > 1e-2
    assert np.max(np.abs(eta[:, 5])) > 1e-1
    dev = np.linalg.norm(rel["ee"] - ideal["ee"], axis=1)
    assert dev[0] < 1e-12 and dev.max() > 0.05   # the end-effector path departs from the ideal one
    # coupling: reaction to joint 1's 2.5 N m is a yaw moment on the vehicle of about -2.5 N m at t = 0
    assert rel["coupling_wrench"][0, 5] == pytest.approx(-2.5, rel=0.1)
