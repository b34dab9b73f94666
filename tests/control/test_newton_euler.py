"""The Newton-Euler comparator against independent references (MuJoCo, Appendix E numbers)."""
import numpy as np
import pytest

from urvm_mj import Plant
from urvm_mj.control import Measurement, NewtonEulerPredictor
from urvm_mj.model import URVM, ArticulatedBodyModel


@pytest.fixture(scope="module")
def ne():
    return NewtonEulerPredictor(ArticulatedBodyModel(URVM.thesis()))


def test_vehicle_inertia_is_rigid_plus_added_mass(ne):
    p = Plant(thrusters=False)
    ne.acceleration(Measurement.from_plant(p))
    # Appendix E.1: m0 = 32 kg, I0 = diag(0.498, 0.878, 1.254),
    # I_A = diag(16.54, 18, 115.8 | 2.654, 3.438, 0.249)
    expected = np.diag([48.54, 50.0, 147.8, 3.152, 4.316, 1.503])
    assert np.allclose(ne.Mv, expected, atol=1e-9)


def test_on_a_still_vehicle_it_is_the_fixed_base_arm_and_its_reaction(ne):
    """nu = 0: the comparator's arm is MuJoCo's welded arm (qdd), and f_hat = M_v^-1 (coupling)."""
    q, qd, tau = [0.3, 0.4, -0.2], [1.0, 0.5, -0.3], np.array([2.5, 0.4, 0.1])
    fixed = Plant(fixed_base=True, thrusters=False)
    fixed.set_state(q=q, qd=qd)
    acc = fixed.accelerations(tau=tau)
    c = fixed.coupling_wrench()
    free = Plant(thrusters=False)
    free.set_state(q=q, qd=qd)
    f_hat = ne.acceleration(Measurement.from_plant(free, tau=tau))
    assert np.allclose(ne.last["qdd"], acc.qdd, atol=1e-8)
    assert np.allclose(f_hat, np.linalg.solve(ne.Mv, c), atol=1e-8)


def test_under_a_fluid_acceleration_only_the_aba_predicts_the_vehicle(ne):
    """The comparator's premise (6.5): with the vehicle accelerated by the current, the arm's load
    depends on that acceleration. ABA f_hat equals MuJoCo's nu_dot; the Newton-Euler one does not."""
    from urvm_mj.control import ABAPredictor
    from urvm_mj.hydro import Pulse
    cur = Pulse((1, 1, 0), duration=0.2, ramp=0.05)
    p = Plant(thrusters=False, current=cur)
    p.set_state(t=0.03, nu=[0.3, 0.2, 0, 0, 0, 0.1], q=[0.3, 0.1, 0], qd=[0.5, 0, 0])
    tau = np.array([2.5, 0, 0])
    truth = p.accelerations(tau=tau).nu_dot
    m = Measurement.from_plant(p, tau=tau, current=cur)
    assert np.allclose(ABAPredictor(ne.model).acceleration(m), truth, atol=1e-8)
    f_ne = ne.acceleration(m)
    assert abs(f_ne[5] - truth[5]) > 1.0           # yaw: the arm's reaction on a non-accelerating base
