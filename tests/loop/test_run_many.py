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


@pytest.mark.parametrize("threads", [True, False, 1.0, 2.5, "2", -1])
def test_run_many_refuses_every_bad_thread_count_before_running(threads):
    with pytest.raises(ValueError, match=r"run_many: threads must be"):
        run_many([Scenario(duration=0.01)], threads=threads)


def test_run_many_refuses_what_is_not_a_scenario_before_running():
    with pytest.raises(ValueError, match=r"scenarios\[1\] must be a urvm_mj.loop.Scenario, got dict"):
        run_many([Scenario(duration=0.01), {"duration": 0.01}])
    with pytest.raises(ValueError, match="callback must be callable"):
        run_many([Scenario(duration=0.01)], callback="print")


# fields valid as values that fail only when the Plant or the StationKeeper is built from them
UNBUILDABLE = {
    "initial": (dict(initial={"eta": [1.0, 2.0]}), "ValueError: set_state: eta must have 6 entries"),
    "mjcf": (dict(mjcf="/no/such/urvm.xml"), "/no/such/urvm.xml"),
    "dofs": (dict(dofs=("x", "surge")), "StationKeeper: dofs"),
    "gains": (dict(gains="thesis"), "MissingGains: StationKeeper"),
    "allocation": (dict(allocation="bogus"), "allocation must be one of"),
}


@pytest.mark.parametrize("field", sorted(UNBUILDABLE))
def test_run_many_keeps_rows_when_a_scenario_fails_to_build(field):
    kw, words = UNBUILDABLE[field]
    good = Scenario(duration=0.02)
    for threads in (1, 2):
        outs = run_many([good, Scenario(duration=0.02, **kw), good], threads=threads)
        assert [o.status for o in outs] == ["ok", "error", "ok"], [o.message for o in outs]
        assert words in outs[1].message and outs[1].series == {}
        assert all(o.series["t"][-1] == pytest.approx(0.02) for o in (outs[0], outs[2]))
    kept = run(Scenario(duration=0.02, **kw), keep=True)
    assert kept.status == "error" and kept.keeper is None


@pytest.mark.parametrize("kw, words", [
    (dict(voltage_limit=-1.0), "Scenario.voltage_limit (V) must be > 0, got -1.0"),
    (dict(voltage_limit=float("nan")), "Scenario.voltage_limit (V) must be finite"),
    (dict(timestep=float("nan")), "Scenario.timestep (s) must be finite, got nan"),
    (dict(timestep=0.0), "Scenario.timestep (s) must be > 0"),
    (dict(timestep=5.0), "Scenario.timestep (s) must be <= 1 s"),
    (dict(integrator="bogus"), "Scenario.integrator must be one of ['euler', 'implicitfast', 'rk4']"),
    (dict(duration=1e-9), "Scenario.duration = 1e-09 s is less than one plant step (0.001 s)"),
    (dict(duration="10"), "Scenario.duration must be a real number, got str"),
    (dict(duration=1.7e308), "Scenario.duration = 1.7e+308 s is more than 2**62 plant steps of 0.001 s"),
    (dict(period=0.0), "Scenario.period (s) must be > 0"),
    (dict(estimate_scale=-1.6), "Scenario.estimate_scale must be > 0"),
    (dict(model="ne"), "Scenario.model must be one of ('aba', 'newton-euler')"),
    (dict(inertia="exact"), "Scenario.inertia must be one of ('gains', 'model')"),
    (dict(series="all"), "Scenario.series must be one of"),
    (dict(backend="c"), "Scenario.backend must be one of"),
    (dict(record_every=0), "Scenario.record_every must be >= 1, got 0"),
    (dict(record_every=True), "Scenario.record_every must be a whole number >= 1, got bool"),
    (dict(current_known=1), "Scenario.current_known must be True or False, got int 1"),
    (dict(seed=-1), "Scenario.seed must be >= 0"),
    (dict(seed=1 << 64), "Scenario.seed must be < 2**64"),
    (dict(seed=1.5), "Scenario.seed must be a whole number"),
    (dict(initial=[0.0] * 6), "Scenario.initial must be None or a dict"),
    (dict(initial={"position": [0.0] * 3}), "Scenario.initial: unknown State field(s) 'position'"),
])
def test_scenario_names_a_bad_field_when_it_is_made(kw, words):
    with pytest.raises(ValueError) as e:
        Scenario(**kw)
    assert words in str(e.value)
