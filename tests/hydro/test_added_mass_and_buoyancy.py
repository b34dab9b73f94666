import numpy as np
import pytest

from urvm_mj.hydro import added_mass_matrix, buoyancy_wrench, coriolis_wrench, relative_acceleration_bias


def test_coriolis_does_no_work(rng):
    for _ in range(50):
        A = rng.normal(size=(6, 6))
        M = A @ A.T
        nu = rng.normal(size=6)
        assert coriolis_wrench(M, nu) @ nu == pytest.approx(0.0, abs=1e-12 * np.abs(M).max())


def test_coriolis_is_the_time_derivative_of_momentum_in_a_rotating_frame():
    """Kirchhoff: for body-frame momentum h = M nu, the force needed is d/dt h + [w x h_l; v x h_l + w x h_a];
    at constant nu the wrench on the body is minus that term."""
    M = np.diag([16.54, 18, 115.8, 2.654, 3.438, 0.249])
    nu = np.array([0.4, 0, 0, 0, 0, 0.5])     # surge + yaw: the Munk moment (Y_vdot - X_udot) u v pattern
    f = coriolis_wrench(M, nu)
    # -[w x (M v)]: force along y = -(r * X_udot * u)
    assert f[1] == pytest.approx(-0.5 * 16.54 * 0.4)
    assert f[5] == pytest.approx(0.0)


def test_relative_acceleration_bias():
    w = np.array([0, 0, 1.0])
    np.testing.assert_allclose(relative_acceleration_bias(w, np.array([1.0, 0, 0]), np.array([0, 0, 2.0])),
                               [0, 1.0, -2.0, 0, 0, 0])


def test_added_mass_matrix_forms():
    np.testing.assert_array_equal(added_mass_matrix([1, 2, 3, 4, 5, 6]), np.diag([1, 2, 3, 4, 5, 6.0]))
    full = np.eye(6) * 3 + 0.1
    np.testing.assert_array_equal(added_mass_matrix(full.ravel()), full)
    with pytest.raises(ValueError, match="non-finite"):
        added_mass_matrix([1, 2, np.nan, 4, 5, 6])


def test_neutral_buoyancy_restoring_moment():
    """Centre of buoyancy above the CoM (z up = negative): a rolled body gets a righting moment."""
    phi = 0.2
    g_body = 9.81 * np.array([0, np.sin(phi), np.cos(phi)])   # world +z gravity seen in a rolled body
    f = buoyancy_wrench(32.0, np.array([0, 0, -0.0254]), np.zeros(3), g_body)
    np.testing.assert_allclose(f[:3], -32 * g_body)
    assert f[3] == pytest.approx(-32 * 9.81 * 0.0254 * np.sin(phi))   # K opposes +phi
