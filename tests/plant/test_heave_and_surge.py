"""Analytic one-degree-of-freedom solutions on the vehicle alone (no arm).

Heave under a constant force F from rest: (m + Z_wdot) w_dot = F - 1/2 rho C A w|w|, so
w(t) = w_inf tanh(t F / ((m + Z_wdot) w_inf)) with w_inf = sqrt(2F / (rho C A)). With the added
mass applied exactly in the mass matrix this holds even when Z_wdot = 10 x 115.8 kg >> m = 32 kg,
where a force from the previous step's acceleration would diverge.
"""
import numpy as np
import pytest

from urvm_mj import Plant, SimulationDiverged

RHO, C = 998.0, 1.07


def _tanh_speed(t, F, mass, area):
    w_inf = np.sqrt(2 * F / (RHO * C * area))
    return w_inf * np.tanh(t * F / (mass * w_inf)), w_inf


@pytest.mark.parametrize("scale", [1.0, 10.0])
def test_heave_step_matches_tanh(scale, vehicle_only):
    F = 20.0
    p = Plant(vehicle_only(added_mass_scale=scale), thrusters=False, buoyancy=True, timestep=0.001)
    mass = 32.0 + scale * 115.8
    area = 0.596 * 0.444
    ts, ws = [], []
    for _ in range(40):
        p.step(wrench=[0, 0, F, 0, 0, 0], n=50)
        ts.append(p.time)
        ws.append(p.state.nu[2])
    expect, w_inf = _tanh_speed(np.array(ts), F, mass, area)
    assert np.max(np.abs(np.array(ws) - expect) / expect) < 1e-4
    assert ws[-1] > 0.5 * w_inf * np.tanh(1.0 * F / (mass * w_inf))   # it really moved
    s = p.state
    assert np.max(np.abs(s.eta[[0, 1, 3, 4, 5]])) < 1e-12   # pure heave


def test_terminal_surge_speed_matches_eq_4_8(vehicle_only):
    X = 15.0
    area = 0.061
    p = Plant(vehicle_only(), thrusters=False, timestep=0.001, integrator="rk4")
    p.step(wrench=[X, 0, 0, 0, 0, 0], n=15000)
    u_inf = np.sqrt(2 * X / (RHO * C * area))
    assert p.state.nu[0] == pytest.approx(u_inf, rel=1e-3)
    assert abs(p.state.nu[1]) < 1e-9 and abs(p.state.nu[2]) < 1e-9


def test_lagged_added_mass_force_diverges_where_the_exact_one_does_not(vehicle_only):
    """The approach this plant avoids: apply -Z_wdot * w_dot(previous step) as a force on a dry body.
    With Z_wdot / m = 3.6 the recursion w_dot_k = (F - Z_wdot w_dot_{k-1}) / m has gain -3.6 and
    blows up within a few dozen steps at any time step; the exact mass matrix does not."""
    F = 20.0
    lagged = Plant(vehicle_only(), thrusters=False, added_mass=False, integrator="euler")
    wdot = 0.0
    amplitude = []
    with pytest.raises(SimulationDiverged, match=r"diverged at t = 0\.0"):
        for _ in range(100):
            w = [0, 0, F - 115.8 * wdot, 0, 0, 0]       # added-mass force from the last acceleration
            wdot = lagged.accelerations(wrench=w).nu_dot[2]
            amplitude.append(abs(wdot))
            lagged.step(wrench=w)
    assert amplitude[-1] > 1e6 * amplitude[0]
    exact = Plant(vehicle_only(), thrusters=False, integrator="euler")
    exact.step(wrench=[0, 0, F, 0, 0, 0], n=20)
    assert 0 < exact.state.nu[2] < 20 * 0.001 * F / (32 + 115.8) * 1.0001


@pytest.mark.parametrize("yaw", [0.0, np.pi / 4, 2.0])
def test_rotated_lone_vehicle_keeps_its_added_mass_couplings(yaw, vehicle_only):
    """At rest, a body-frame surge force gives u_dot = X / (m + X_udot) whatever the heading. MuJoCo
    stores only the diagonal of a lone free body's mass matrix; J^T M_A J of a yawed body is not
    diagonal in MuJoCo's world-frame coordinates, so the plant must keep the full pattern."""
    p = Plant(vehicle_only(), thrusters=False, buoyancy=False, drag=False, gravity=False)
    p.set_state(eta=[0, 0, 0, 0, 0, yaw])
    acc = p.accelerations(wrench=[10.0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(acc.nu_dot, [10.0 / (32 + 16.54), 0, 0, 0, 0, 0], atol=1e-12)
