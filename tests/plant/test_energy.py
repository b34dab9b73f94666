"""Conservation of 1/2 nu^T (M_RB + M_A) nu: the exact added mass (in MuJoCo's mass matrix) and
the added-mass Coriolis terms (eq 4.5) together must do no work."""
import numpy as np
import pytest

from urvm_mj import Plant

INITIAL = dict(eta=[0.1, -0.2, 0.3, 0.3, -0.2, 0.1], nu=[0.2, -0.1, 0.3, 0.5, -0.4, 0.7],
               q=[0.3, -0.5, 0.8], qd=[1.0, -1.5, 2.0])


@pytest.mark.slow
def test_tumbling_vehicle_with_moving_arm_conserves_kinetic_energy():
    p = Plant(drag=False, buoyancy=False, gravity=False, thrusters=False, integrator="rk4", timestep=0.001)
    p.set_state(**INITIAL)
    e0 = p.kinetic_energy()
    drift = 0.0
    for _ in range(30):
        p.step(n=100)
        drift = max(drift, abs(p.kinetic_energy() - e0) / e0)
    assert p.time == pytest.approx(3.0)
    assert drift <= 1e-8
    # the motion is not trivial: the arm and the vehicle exchanged energy
    assert np.linalg.norm(p.state.qd - INITIAL["qd"]) > 0.1


def test_added_mass_inertia_matters():
    """Same initial state, with and without added mass: the motion differs (the term is active)."""
    a = Plant(drag=False, buoyancy=False, gravity=False, thrusters=False)
    b = Plant(drag=False, buoyancy=False, gravity=False, thrusters=False, added_mass=False)
    for p in (a, b):
        p.set_state(**INITIAL)
        p.step(n=50)
    assert np.max(np.abs(a.state.nu - b.state.nu)) > 1e-2


def test_energy_is_relative_to_the_water():
    """A vehicle drifting with a uniform current has no added-mass kinetic energy."""
    p = Plant(drag=False, buoyancy=False, gravity=False, thrusters=False)
    p.set_current([0.4, 0.0, 0.0])
    p.set_state(nu=[0.4, 0, 0, 0, 0, 0], qd=[0, 0, 0])
    rigid = 0.5 * (32 + 3) * 0.4 ** 2
    assert p.kinetic_energy() == pytest.approx(rigid, rel=1e-12)
