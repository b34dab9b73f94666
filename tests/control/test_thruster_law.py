"""Thruster control (eq 6.40-6.45): g1^-1 round trip, observer, discrete feedback gain."""
import numpy as np
import pytest

from urvm_mj.control import ThrustController, ThrustUnreachable, thrust_inverse, zoh_feedback_gain
from urvm_mj.thrusters import HealeyParams, propeller_loads

P = HealeyParams()
RHO = 998.0


def test_g1_is_increasing_in_omega_over_the_operating_range():
    W = np.linspace(-1000, 1000, 4001)
    for ua in np.linspace(-4, 4, 17):
        T = propeller_loads(P, RHO, W, ua)[0]
        assert np.all(np.diff(T) > 0), ua


def test_inverse_round_trips_both_signs():
    W, UA = np.meshgrid(np.linspace(-300, 300, 61), np.linspace(-3, 3, 25))
    W, UA = W.ravel(), UA.ravel()
    T = propeller_loads(P, RHO, W, UA)[0]
    Wi = thrust_inverse(P, RHO, T, UA)
    assert np.all(np.abs(propeller_loads(P, RHO, Wi, UA)[0] - T) <= 1e-9 * (1 + np.abs(T)))
    assert np.max(np.abs(Wi - W)) < 1e-6
    assert np.any(T < -5) and np.any(T > 5)


def test_inverse_unreachable_is_a_clear_error():
    with pytest.raises(ThrustUnreachable, match=r"thruster 'sway_fwd': thrust 1e\+06 N is unreachable"):
        thrust_inverse(P, RHO, [1.0, 1e6], [0.0, 0.0], names=["surge_port", "sway_fwd"])
    with pytest.raises(ThrustUnreachable, match="reachable"):
        thrust_inverse(P, RHO, -50.0, 0.0, omega_max=100.0)


def test_observer_matches_the_analytic_solution():
    """u' = (tau - k4 u^2) / k3 from rest: u = sqrt(tau/k4) tanh(t sqrt(tau k4) / k3)."""
    c = ThrustController((P,), RHO, period=0.001)
    tau = 7.0
    for k in range(301):
        c(np.array([tau]), np.array([0.0]), k * 0.001)
    t = 0.3
    exact = np.sqrt(tau / P.k4) * np.tanh(t * np.sqrt(tau * P.k4) / P.k3)
    assert c.ua_est[0] == pytest.approx(exact, abs=1e-9)


def test_voltage_law_is_eq_6_44_6_45():
    c = ThrustController((P,), RHO, period=None)   # continuous-time gain: k_fb itself
    omega, cmd = 90.0, 5.0
    v = c(np.array([cmd]), np.array([omega]), 0.0)[0]
    wd = c.last["omega_d"][0]
    km = P.k2 / P.kh * 0.0381          # k_m = k2 r j_m with r = 0.0381 ohm (assumption A5)
    kb = P.k1 / P.k2
    g2 = propeller_loads(P, RHO, omega, 0.0)[1]
    i_a = g2 / km + (-1.0) * (omega - wd) / km                       # eq 6.44
    assert v == pytest.approx(0.0381 * i_a + kb * wd, rel=1e-12)     # eq 6.45
    assert kb == pytest.approx(0.0619, abs=1e-4)                     # Appendix E.3 lists k_b


def test_zoh_gain_limits_and_discrete_pole():
    assert zoh_feedback_gain(P, -1.0, 1e-9) == pytest.approx(-1.0, rel=1e-5)
    dt = 0.001
    g = -zoh_feedback_gain(P, -1.0, dt)
    pole = np.exp(-P.k1 * dt) - (1 - np.exp(-P.k1 * dt)) * P.kh * g / P.k1
    assert pole == pytest.approx(np.exp(-(P.k1 + P.kh) * dt), abs=1e-12)
    literal = np.exp(-P.k1 * dt) - (1 - np.exp(-P.k1 * dt)) * P.kh * 1.0 / P.k1
    assert literal < -10          # k_fb = -1 held for 1 ms would diverge


def test_voltage_limit_and_validation():
    c = ThrustController((P, P), RHO, voltage_limit=12.0)
    v = c(np.array([7.0, -7.0]), np.zeros(2), 0.0)
    assert np.allclose(np.abs(v), 12.0)
    with pytest.raises(ValueError, match="k_fb"):
        ThrustController((P,), RHO, k_fb=1.0)
