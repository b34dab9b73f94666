"""Action bounds: the steady thrust against a direct integration of the thruster ODE, the
wrench box against the allocation it promises."""
import itertools

import numpy as np
import pytest

import urvm_mj
from urvm_mj.env.limits import VOLTAGE_LIMIT, steady_thrust, wrench_bounds
from urvm_mj.thrusters import HealeyParams, thruster_derivatives


def _integrated_steady_thrust(p, rho, voltage, dt=2e-4, duration=3.0):
    w = ua = 0.0
    for _ in range(int(duration / dt)):   # RK4 on (Omega, u_a) from rest, vehicle still
        def f(w, ua):
            wd, uad, _ = thruster_derivatives(p, rho, w, ua, voltage, 0.0)
            return float(wd), float(uad)
        k1 = f(w, ua)
        k2 = f(w + 0.5 * dt * k1[0], ua + 0.5 * dt * k1[1])
        k3 = f(w + 0.5 * dt * k2[0], ua + 0.5 * dt * k2[1])
        k4 = f(w + dt * k3[0], ua + dt * k3[1])
        w += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        ua += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return float(thruster_derivatives(p, rho, w, ua, voltage, 0.0)[2])


@pytest.mark.parametrize("voltage", [10.0, VOLTAGE_LIMIT])
def test_steady_thrust_matches_integrated_thruster(voltage):
    p = HealeyParams()
    expected = _integrated_steady_thrust(p, 998.0, voltage)
    assert steady_thrust(p, 998.0, voltage) == pytest.approx(expected, rel=1e-6)


def test_steady_thrust_reading_notes_reference_and_odd():
    p = HealeyParams()
    # docs/assumptions.md: 10 V from rest settles near 3.9 N
    assert 3.8 < steady_thrust(p, 998.0, 10.0) < 4.0
    assert steady_thrust(p, 998.0, -VOLTAGE_LIMIT) == -steady_thrust(p, 998.0, VOLTAGE_LIMIT)
    assert steady_thrust(p, 998.0, 0.0) == 0.0
    with pytest.raises(ValueError, match="voltage"):
        steady_thrust(p, 998.0, np.nan)


def test_wrench_box_is_deliverable_and_largest():
    L = urvm_mj.Plant().thruster_map()
    tmax = 14.0
    b = wrench_bounds(L, tmax)
    P = np.linalg.pinv(L[[0, 1, 5]])
    worst = max(np.max(np.abs(P @ (np.array(s) * b))) for s in itertools.product((-1, 1), repeat=3))
    assert worst == pytest.approx(tmax, rel=1e-12)           # every corner feasible, one saturates
    np.testing.assert_allclose(b, [tmax, tmax, tmax / 3.2], rtol=1e-12)   # thesis layout, by hand


def test_wrench_bounds_rejects_unactuated_axis():
    L = urvm_mj.Plant().thruster_map()
    with pytest.raises(ValueError, match=r"axes \[2\]"):
        wrench_bounds(L, 10.0, axes=(0, 2))


def test_wrench_box_for_a_given_linear_allocation():
    L = urvm_mj.Plant().thruster_map()
    # the thesis' even split on this layout: each pair takes half the yaw moment
    def even(w):
        X, Y, N = w[0], w[1], w[5]
        return np.array([X / 2 + N / 0.6, X / 2 - N / 0.6, Y / 2 + N / 0.8, Y / 2 - N / 0.8])
    b = wrench_bounds(L, 10.0, allocate=even)
    np.testing.assert_allclose(b, [10.0, 10.0, 3.0], rtol=1e-12)
    np.testing.assert_allclose(L[[0, 1, 5]] @ even(np.r_[b[0], b[1], 0, 0, 0, b[2]]), b, rtol=1e-12)
