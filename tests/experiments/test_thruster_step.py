import numpy as np
import pytest

from urvm_mj.experiments import thruster_step


@pytest.mark.slow
def test_thruster_step_experiment():
    r = thruster_step(duration=1.5, advance_speeds=[0.0, 0.5, 1.0, 1.5], settle=1.5, progress=False)
    m = r.metrics
    assert m["overshoot_percent"] > 20            # the fluid-inertia overshoot of Fig 4.6
    assert 110 < m["steady_omega_rad_s"] < 130
    assert m["thrust_decreases_with_advance"]
    # the advance sweep starts where the step ends (same physics, u0 = 0)
    assert r.case("advance")["thrust"][0] == pytest.approx(m["steady_thrust_N"], rel=2e-3)
    assert np.all(np.isfinite(r.case("step")["thrust"]))
