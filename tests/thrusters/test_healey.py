"""Healey's thruster model (eq 4.22-4.45): against the thesis' own quadrant formulas, docs/assumptions.md
reference numbers, exact odd symmetry and finiteness everywhere."""
import numpy as np
import pytest

from urvm_mj.thrusters import HealeyParams, propeller_loads, thruster_derivatives

P = HealeyParams()
RHO = 998.0


def thesis_loads(omega, ua):
    """Eq 4.31-4.40 exactly as printed (arctan, two quadrant branches); undefined at Omega = 0."""
    up = 0.7 * P.prop_radius * omega / P.gear_ratio
    v2 = up ** 2 + ua ** 2
    base = np.pi / 2 - P.pitch if omega > 0 else 3 * np.pi / 2 - P.pitch
    alpha = base - np.arctan(ua / up)
    lift = 0.5 * RHO * v2 * P.tunnel_area * P.cl_max * np.sin(2 * alpha)
    drag = 0.5 * RHO * v2 * P.tunnel_area * P.cd_max * (1 - np.cos(2 * alpha))
    th = np.pi / 2 - P.pitch - alpha
    thrust = np.cos(th) * lift - np.sin(th) * drag
    fp = np.sin(th) * lift + np.cos(th) * drag
    return thrust, 0.7 * P.prop_radius * fp


@pytest.mark.parametrize("omega", [-150.0, -20.0, -0.5, 0.5, 20.0, 150.0])
@pytest.mark.parametrize("ua", [-2.5, -0.3, 0.0, 0.3, 2.5])
def test_matches_the_thesis_four_quadrant_formulas(omega, ua):
    thrust, tl = propeller_loads(P, RHO, omega, ua)
    t_ref, tl_ref = thesis_loads(omega, ua)
    assert thrust == pytest.approx(t_ref, rel=1e-12, abs=1e-12)
    assert tl == pytest.approx(tl_ref, rel=1e-12, abs=1e-12)


def _step(volts, duration=2.0, dt=1e-4):
    om, ua, thrust = 0.0, 0.0, []
    for _ in range(int(duration / dt)):
        od, uad, th = thruster_derivatives(P, RHO, om, ua, volts, 0.0)
        # classic RK4 on the two states
        k1 = np.array([od, uad])
        o2 = thruster_derivatives(P, RHO, om + dt / 2 * k1[0], ua + dt / 2 * k1[1], volts, 0.0)
        k2 = np.array(o2[:2])
        o3 = thruster_derivatives(P, RHO, om + dt / 2 * k2[0], ua + dt / 2 * k2[1], volts, 0.0)
        k3 = np.array(o3[:2])
        o4 = thruster_derivatives(P, RHO, om + dt * k3[0], ua + dt * k3[1], volts, 0.0)
        k4 = np.array(o4[:2])
        inc = dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        om, ua = om + inc[0], ua + inc[1]
        thrust.append(th)
    return om, ua, np.array(thrust)


def test_ten_volt_step_reference_numbers():
    om, ua, thrust = _step(10.0)
    # docs/assumptions.md: steady state near Omega = 120 rad/s, u_a = 2.06 m/s, thrust 3.9 N,
    # overshoot to about 6.8 N some 50 ms after the step (a sanity range, not a target)
    assert 110 < om < 130
    assert 1.95 < ua < 2.15
    assert 3.6 < thrust[-1] < 4.2
    assert 6.0 < thrust.max() < 7.5
    assert 0.03 < np.argmax(thrust) * 1e-4 < 0.08
    # at steady state u_a_dot = 0, i.e. thrust = k4 u_a |u_a| (2 s is ~40 time constants of u_a)
    final = propeller_loads(P, RHO, om, ua)[0]
    assert final == pytest.approx(P.k4 * ua * abs(ua), rel=1e-4)


def test_exact_odd_symmetry():
    rng = np.random.default_rng(1)
    om = rng.uniform(-300, 300, 200)
    ua = rng.uniform(-4, 4, 200)
    v = rng.uniform(-24, 24, 200)
    u0 = rng.uniform(-2, 2, 200)
    a = thruster_derivatives(P, RHO, om, ua, v, u0)
    b = thruster_derivatives(P, RHO, -om, -ua, -v, -u0)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, -y)


def test_finite_everywhere_including_zero_rate():
    om, ua = np.meshgrid(np.concatenate((np.linspace(-400, 400, 81), [0.0, 1e-300, -1e-300])),
                         np.concatenate((np.linspace(-5, 5, 41), [0.0, 1e-300])))
    for out in thruster_derivatives(P, RHO, om, ua, 10.0, 0.3):
        assert np.all(np.isfinite(out))
    thrust, tl = propeller_loads(P, RHO, 0.0, 0.0)
    assert thrust == 0.0 and tl == 0.0


def test_continuous_through_zero_rate():
    for ua in (-1.0, 0.5, 2.0):
        lo = propeller_loads(P, RHO, -1e-9, ua)
        hi = propeller_loads(P, RHO, 1e-9, ua)
        at = propeller_loads(P, RHO, 0.0, ua)
        for a, b, c in zip(lo, hi, at):
            assert a == pytest.approx(c, abs=1e-9) and b == pytest.approx(c, abs=1e-9)


def test_thrust_falls_as_the_propeller_advances():
    om = 120.0
    thrusts = [propeller_loads(P, RHO, om, ua)[0] for ua in np.linspace(1.0, 3.0, 9)]
    assert np.all(np.diff(thrusts) < 0)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="kh"):
        HealeyParams.from_vector([70.15, 1133.2, -1, 0.954, 0.91, 0.0381, 2, 0.52, 0.00445, 1.75, 1.2])
    with pytest.raises(ValueError, match="expected 11 numbers"):
        HealeyParams.from_vector([1, 2, 3])
