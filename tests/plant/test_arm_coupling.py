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
    # By t = 2 s the straight arm spins at its drag-limited speed: 2.5 N m = int_0^L 1/2 rho C 2r
    # (w l)^2 l dl = 1/2 rho C 2r w^2 L^4 / 4 with L = 0.894 m (strip drag, eq 4.11, exact here).
    i2 = int(np.argmin(np.abs(c["t"] - 1.99)))   # the last sample before the torque drops
    w_term = np.sqrt(2.5 / (0.5 * 998 * 1.1 * 2 * 0.0327 * 0.894 ** 4 / 4))
    assert c["qd"][i2, 0] == pytest.approx(w_term, rel=1e-3)
    # then the torque drops to 0.01 N m and drag slows the arm
    assert c["qd"][-1, 0] < 0.5 * c["qd"][i2, 0]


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
    # coupling at rest (t = 0): the mount at p01 = (0.298, 0, 0) passes a force f and, about the hinge
    # axis, only the motor's reaction -2.5 N m, so N = -2.5 + (p01 x f)_z = -2.5 + 0.298 f_y
    X, Y, Z, K, M, N = rel["coupling_wrench"][0]
    assert N == pytest.approx(-2.5 + 0.298 * Y, abs=1e-9)
    assert Y < -0.5          # the arm is pushed sideways as it starts to turn: the vehicle is pushed back
