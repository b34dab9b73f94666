"""The coupling wrench two ways: the plant computes it from the arm's Newton-Euler balance; here it
is checked against the vehicle's own Newton-Euler balance (a second formulation)."""
import numpy as np

from urvm_mj import Plant
from urvm_mj.hydro import coriolis_wrench
from urvm_mj.plant.plant import rigid_inertia


def test_vehicle_balance_closes_with_the_coupling_wrench(rng):
    p = Plant()
    p.set_current(lambda t: (np.array([0.3, -0.2, 0.1]), np.array([0.5, 0.2, -0.1])))
    for _ in range(5):
        p.set_state(eta=np.r_[rng.normal(0, 0.3, 3), rng.uniform(-0.8, 0.8, 3)],
                    nu=rng.normal(0, 0.5, 6), q=rng.uniform(-2, 2, 3), qd=rng.normal(0, 1, 3),
                    omega=rng.uniform(-100, 100, 4), ua=rng.uniform(-1, 1, 4))
        tau, volt, w = rng.normal(0, 2, 3), rng.uniform(-10, 10, 4), rng.normal(0, 3, 6)
        acc = p.accelerations(tau=tau, voltage=volt, wrench=w)
        fc = p.coupling_wrench()
        s = p.state
        vb = p.hydro.vehicle_body_id
        M = rigid_inertia(p.model, vb)
        inertial = M @ acc.nu_dot - coriolis_wrench(M, s.nu)
        R = s.rotation
        fg = 32.0 * (R.T @ p.model.opt.gravity)
        hydro = p.hydro_wrenches()["vehicle"]
        thr = p.thruster_map() @ p.thrust()
        applied = np.r_[fg, 0, 0, 0] + sum(hydro.values()) + thr + w
        np.testing.assert_allclose(inertial, applied + fc, atol=1e-9 * (1 + np.abs(inertial).max()))
