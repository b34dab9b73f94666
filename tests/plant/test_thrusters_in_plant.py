"""The thrusters inside the plant: MuJoCo integrates (Omega, u_a); thrust acts along the site axis."""
import numpy as np
import pytest

from urvm_mj import Plant
from urvm_mj.thrusters import thruster_derivatives


def test_step_response_in_the_plant_matches_the_thruster_ode():
    p = Plant(fixed_base=True, timestep=0.001)
    v = np.array([10.0, 0, 0, 0])
    for _ in range(10):
        p.step(voltage=v, n=100)
    s = p.state
    assert 110 < s.omega[0] < 130 and 1.95 < s.ua[0] < 2.15
    assert np.all(s.omega[1:] == 0) and np.all(s.ua[1:] == 0)
    # what MuJoCo integrated is the Healey ODE: act_dot equals thruster_derivatives at this state
    acc = p.accelerations(voltage=v)
    od, uad, thrust = thruster_derivatives(p.hydro.thrusters[0].params, p.hydro.density,
                                           s.omega[0], s.ua[0], 10.0, 0.0)
    assert acc.omega_dot[0] == pytest.approx(od, rel=1e-12, abs=1e-9)
    assert acc.ua_dot[0] == pytest.approx(uad, rel=1e-12, abs=1e-12)
    assert p.thrust()[0] == pytest.approx(thrust, rel=1e-12)


def test_voltage_odd_symmetry_in_the_plant():
    runs = []
    for sign in (1, -1):
        p = Plant(fixed_base=True)
        p.step(voltage=sign * np.array([10.0, -4.0, 7.0, 2.0]), n=300)
        runs.append(p.state)
    np.testing.assert_array_equal(runs[0].omega, -runs[1].omega)
    np.testing.assert_array_equal(runs[0].ua, -runs[1].ua)


def test_thrust_is_applied_along_the_thruster_axis():
    p = Plant(buoyancy=False, drag=False, gravity=False)
    p.set_state(omega=[120.0, 120.0, 0, 0], ua=[2.0, 2.0, 0, 0])
    a = p.accelerations()
    f = p.thruster_map() @ p.thrust()
    assert f[0] > 1.0 and abs(f[1]) < 1e-12 and abs(f[5]) < 1e-12   # equal surge thrusters: no yaw
    assert a.nu_dot[0] > 0


def test_shroud_speed_is_relative_to_the_water():
    """A still vehicle in a current along +x sees the same inflow as one moving at -x in still water."""
    a = Plant(drag=False, buoyancy=False, gravity=False)
    b = Plant(drag=False, buoyancy=False, gravity=False)
    a.set_current([0.5, 0, 0])
    b.set_state(nu=[-0.5, 0, 0, 0, 0, 0])
    for p in (a, b):
        p.set_state(omega=[100.0] * 4, ua=[1.0] * 4)
    da, db = a.accelerations(voltage=[5.0] * 4), b.accelerations(voltage=[5.0] * 4)
    np.testing.assert_allclose(da.ua_dot, db.ua_dot, rtol=1e-12)
    assert abs(da.ua_dot[0] - db.ua_dot[2]) > 1e-3   # surge and sway thrusters differ
