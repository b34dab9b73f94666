"""Batched closed loops (loop.run_many): K different scenarios on 1 and 2 threads give the same bits as
each run alone; a failing scenario is a row, not a crash."""
import numpy as np
import pytest

from urvm_mj.control import SMCGains
from urvm_mj.hydro import Pulse
from urvm_mj.loop import Scenario, run, run_many
from urvm_mj.scenarios import PiecewiseTorque, SinusoidTorque


def scenarios():
    g = SMCGains.thesis()
    return [
        Scenario(duration=0.6, current=Pulse((0.5, -0.3, 0.0), duration=0.2, ramp=0.05), seed=1),
        Scenario(duration=0.6, tau=SinusoidTorque(amplitude=(2.0, 1.0, 0.5), frequency=(0.5, 1.0, 2.0)),
                 seed=2),
        Scenario(duration=0.6, initial={"eta": [0.1, -0.2, 0.3, 0.02, -0.01, 0.5], "q": [0.3, -0.2, 0.1]},
                 estimate_scale=1.0, seed=3),
        Scenario(duration=0.6, gains=g.replace("x", lam=2.0, boundary_layer=0.05),
                 model="newton-euler", thrust_limit=20.0, integrator="euler", seed=4),
        Scenario(duration=0.6, tau=lambda t: np.array([np.cos(t), 0.0, 0.2]), case="released", seed=5),
        Scenario(duration=0.6, case="fixed", tau=PiecewiseTorque(breaks=(0.3,), taus=((1, 0, 0), (0, 1, 0))),
                 series="full", seed=6),
    ]


def same(a, b):
    return a.status == b.status and set(a.series) == set(b.series) and all(
        np.array_equal(a.series[k], b.series[k]) for k in a.series)


def test_threads_and_single_runs_give_the_same_bits():
    scs = scenarios()
    alone = [run(s) for s in scs]
    assert all(o.ok for o in alone), [o.message for o in alone]
    one, two = run_many(scs, threads=1), run_many(scs, threads=2)
    for a, b, c in zip(alone, one, two):
        assert same(a, b) and same(a, c)
    # the scenarios differ: a batch of copies would pass the test above trivially
    finals = {tuple(o.series["eta"][-1]) for o in alone}
    assert len(finals) == len(scs)


def test_a_failing_scenario_is_a_row_and_the_others_run():
    bad = Scenario(duration=0.5, current=(10.0, 0.0, 0.0))        # thrust beyond Omega_max
    diverging = Scenario(duration=0.5, tau=lambda t: np.full(3, 1e12), case="released")
    good = Scenario(duration=0.2)
    seen = []
    outs = run_many([bad, good, diverging], threads=2, callback=lambda i, o: seen.append(i))
    assert [o.status for o in outs] == ["error", "ok", "diverged"]
    assert "ThrustUnreachable" in outs[0].message and "diverged" in outs[2].message
    assert sorted(seen) == [0, 1, 2] and outs[1].series["t"][-1] == pytest.approx(0.2)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="threads"):
        run_many([Scenario(duration=0.1)], threads=0)
    with pytest.raises(ValueError, match="case"):
        Scenario(case="welded")
