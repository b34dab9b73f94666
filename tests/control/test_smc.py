"""The sliding-mode law (eq 6.12-6.39) against hand-computed values and the sliding condition."""
import numpy as np
import pytest

from urvm_mj.control import AxisGains, SMCGains, sliding_mode


def test_thesis_preset_numbers():
    g = SMCGains.thesis()
    assert g["x"].inertia_hat == pytest.approx(39.998, abs=1e-3)        # sqrt(36 x 44.44)
    assert g["psi"].inertia_hat == pytest.approx(1.430005, abs=1e-6)    # sqrt(1.287 x 1.5889)
    assert g["y"].beta == pytest.approx(1.111056, abs=1e-6)             # sqrt(44.44 / 36)
    c = SMCGains.comparative()                                           # b bounds, assumption A10
    assert c["x"].inertia_hat == pytest.approx(40.032, abs=1e-3)        # 1 / sqrt(0.0208 x 0.03)
    assert c["psi"].inertia_hat == pytest.approx(1.429906, abs=1e-6)     # 1 / sqrt(0.5828 x 0.8392)
    assert c["x"].boundary_layer == 0.015 and c["x"].F_rel == 0.6 and c["x"].F == 0.0
    with pytest.raises(KeyError, match="'z'"):
        g["z"]


def test_law_inside_boundary_layer_hand_computed():
    g = SMCGains.thesis()["x"]
    # e = 1 mm, e_dot = 2 mm/s, f_hat = 0.3 m/s^2:
    # s = 0.002 + 3.14 * 0.001 = 0.00514
    # k = 1.1110556 * (1 + 0.5) + 0.1110556 * (0.3 + 3.14 * 0.002) = 1.7005974
    # u = 39.997999 * (-0.3 - 0.00628 - 1.7005974 * 0.00514 / 0.02) = -29.731855
    u, s, k = sliding_mode(g, 0.001, 0.002, 0.3)
    assert s == pytest.approx(0.00514, abs=1e-15)
    assert k == pytest.approx(1.7005974, abs=1e-6)
    assert u == pytest.approx(-29.731855, abs=1e-5)


def test_law_outside_boundary_layer_hand_computed():
    g = SMCGains.thesis()["psi"]
    # e = -0.1 rad, e_dot = 0.05 rad/s, f_hat = -2 rad/s^2: s = 0.05 - 0.314 = -0.264 < -Phi, sat = -1
    # beta = sqrt(1.5889 / 1.287) = 1.1111150; k = 1.1111150 * 1.5 + 0.1111150 * (2 + 0.157) = 1.9063475
    # u = 1.4300050 * (2 - 0.157 + 1.9063475) = 5.3615857
    u, s, k = sliding_mode(g, -0.1, 0.05, -2.0)
    assert s == pytest.approx(-0.264, abs=1e-12)
    assert k == pytest.approx(1.9063475, abs=1e-6)
    assert u == pytest.approx(5.3615857, abs=1e-5)


def test_comparative_bound_scales_with_f_hat():
    g = SMCGains.comparative()["y"]
    # F = 0.6 |f_hat| = 0.6; beta = sqrt(0.03 / 0.0208) = 1.2009612
    _, _, k = sliding_mode(g, 0.0, 0.0, 1.0)
    assert k == pytest.approx(1.2009612 * (0.6 + 0.5) + 0.2009612 * 1.0, abs=1e-6)


def test_sliding_condition_holds_for_any_plant_within_the_bounds(rng):
    """Outside the boundary layer, s s_dot <= -eta |s| for every f, b within the bounds (eq 6.8, 6.35)."""
    g = AxisGains(36.0, 44.44, boundary_layer=0.02, F=1.0, reaching_gain=0.5)
    worst = -np.inf
    for _ in range(2000):
        e, e_dot = rng.uniform(-0.5, 0.5, 2)
        f_hat = rng.uniform(-5, 5)
        f = f_hat + rng.uniform(-1, 1) * g.F
        b = 1.0 / rng.uniform(g.inertia_min, g.inertia_max)
        u, s, _ = sliding_mode(g, e, e_dot, f_hat)
        if abs(s) <= g.boundary_layer:
            continue
        s_dot = f + b * u + g.lam * e_dot                                 # eq 6.20 with a_d = 0
        worst = max(worst, s * s_dot + g.reaching_gain * abs(s))
    assert worst <= 1e-12


def test_gains_overridable_and_validated():
    g = SMCGains.thesis().replace(boundary_layer=0.01).replace("psi", lam=2.0)
    assert g["x"].boundary_layer == 0.01 and g["psi"].boundary_layer == 0.01
    assert g["psi"].lam == 2.0 and g["x"].lam == 3.14
    g = g.with_axis("z", AxisGains(100.0, 200.0))
    assert "z" in g
    with pytest.raises(ValueError, match="boundary_layer"):
        AxisGains(1.0, 2.0, boundary_layer=0.0)
    with pytest.raises(ValueError, match="inertia_max"):
        AxisGains(2.0, 1.0)
    with pytest.raises(ValueError, match="unknown vehicle DOF"):
        SMCGains({"surge": AxisGains(1.0, 2.0)})
