"""BatchEnv: n copies stepped together give, row for row, the bits of the single envs (observations,
rewards, discounts, step types, auto-resets), whatever the thread count; bad input names the copy."""
import copy
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from dm_control.rl import control
from native_build import require_native

from urvm_mj import env
from urvm_mj.env import suite
from urvm_mj.env.batch_env import FIRST, LAST, MID, BatchEnv
from urvm_mj.plant.threads import ConcurrentUse, held_by_another_thread

SEEDS = (11, 12, 13)


def _singles(task, kw, ek, seeds=SEEDS):
    return [env.load(task, task_kwargs={**kw, "random": s}, environment_kwargs=ek) for s in seeds]


def _compare(b, singles, steps, rng):
    """Steps both with the same random actions; asserts every row equal bit for bit; returns the
    step types seen."""
    spec = b.action_spec()
    obs = b.reset()
    ts = [s.reset() for s in singles]
    for i, t in enumerate(ts):
        for k in t.observation:
            assert np.array_equal(obs[k][i], t.observation[k]), k
    seen = set()
    for _ in range(steps):
        a = rng.uniform(spec.minimum, spec.maximum, size=(b.n,) + spec.shape)
        r = b.step(a)
        ts = [s.step(a[i]) for i, s in enumerate(singles)]
        for i, t in enumerate(ts):
            assert r.step_type[i] == int(t.step_type)
            seen.add(int(t.step_type))
            if not t.first():
                assert r.reward[i] == t.reward and r.discount[i] == t.discount
            else:
                assert r.reward[i] == 0.0 and r.discount[i] == 1.0
            for k in t.observation:
                assert np.array_equal(r.observation[k][i], t.observation[k]), (k, i)
    return seen


@pytest.mark.parametrize("task, kw", [("station_keeping", {"pilot": "random", "random_current": 0.5}),
                                      ("station_keeping_wrench", {"pilot": "random", "random_current": 0.3})])
def test_batch_equals_single_envs_over_a_1000_step_episode(task, kw):
    """The whole 10 s episode (1000 control steps) and the auto-reset after it, 2 threads."""
    require_native()
    b = BatchEnv(task, 3, seeds=SEEDS, task_kwargs=kw, threads=2)
    singles = _singles(task, kw, None)
    seen = _compare(b, singles, 1002, np.random.RandomState(0))
    assert seen == {FIRST, MID, LAST}
    assert all(e.task._compiled for e in b.envs)     # the compiled loop, the GIL released
    moved = b.envs[0].physics.plant.state.eta
    assert np.any(moved != 0.0)
    b.close()


@pytest.mark.parametrize("task", ["reach", "ee_tracking", "station_keeping"])
def test_batch_equals_single_envs_short_episodes_any_thread_count(task):
    """Reach and ee_tracking (held inputs, Plant.step; ee_tracking the generic per-copy assembly),
    station_keeping with a user callable pilot (the Python loop): 1 and 2 threads, auto-resets."""
    kw = {"random_current": 0.2}
    if task == "station_keeping":
        kw = {"pilot": lambda t: [np.sin(3.0 * t), 0.0, 0.5]}
    ek = {"time_limit": 0.2}
    for threads in (1, 2):
        b = BatchEnv(task, 3, seeds=SEEDS, task_kwargs=kw, environment_kwargs=ek, threads=threads)
        if task == "station_keeping":
            b.reset()
            assert not any(e.task._compiled for e in b.envs)
        assert _compare(b, _singles(task, kw, ek), 45, np.random.RandomState(1)) == {FIRST, MID, LAST}
        b.close()


def test_flat_observations_and_one_seed_for_all():
    ek = {"time_limit": 0.1, "flat_observation": True}
    b = BatchEnv("station_keeping", 2, seeds=20, environment_kwargs=ek, threads=2)
    assert _compare(b, _singles("station_keeping", {}, ek, seeds=(20, 21)), 12,
                    np.random.RandomState(2)) == {FIRST, MID, LAST}
    assert list(b.reset()) == [control.FLAT_OBSERVATION_KEY]


def test_reset_with_seeds_reseeds_the_tasks():
    kw = {"pilot": "random", "random_current": 0.5}
    b = BatchEnv("station_keeping", 2, seeds=(1, 2), task_kwargs=kw)
    first = b.reset(seeds=(7, 8))
    again = b.reset(seeds=7)             # one seed: copy i gets 7 + i
    singles = [env.load("station_keeping", task_kwargs={**kw, "random": s}).reset().observation
               for s in (7, 8)]
    for k in first:
        assert np.array_equal(first[k], again[k])
        assert all(np.array_equal(first[k][i], singles[i][k]) for i in range(2))
    other = b.reset(seeds=(9, 10))
    assert not np.array_equal(first["pilot_torque"], other["pilot_torque"])


def test_bad_action_names_the_copy_before_any_physics():
    b = BatchEnv("station_keeping", 3, seeds=0)
    b.reset()
    states = [ph.get_state().copy() for ph in b.physics]
    a = np.zeros((3, 4))
    a[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"action\[1\].*not finite") as info:
        b.step(a)
    assert "BatchEnv: copy 2" in info.value.__notes__
    a[2, 1] = 30.0
    with pytest.raises(ValueError, match="outside the action spec"):
        b.step(a)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 4\)"):
        b.step(np.zeros(4))
    assert all(np.array_equal(ph.get_state(), s) for ph, s in zip(b.physics, states))


def test_a_diverging_copy_is_a_physics_error_naming_it():
    require_native()
    b = BatchEnv("station_keeping", 2, seeds=0, threads=2)
    b.reset()
    b.physics[1].plant.set_state(nu=[0, 0, 0, 0, 0, 1e150])
    with pytest.raises(control.PhysicsError, match="BatchEnv copy 1: .*diverged"):
        b.step(np.zeros((2, 4)))


@pytest.mark.parametrize("kw, words", [({"n": 0}, "n \\(number of copies\\) must be >= 1"),
                                       ({"seeds": (1, 2)}, "3 seeds, got 2"),
                                       ({"task_kwargs": {"random": 1}}, "seeds=..., not task_kwargs"),
                                       ({"threads": 0}, "threads must be >= 1")])
def test_arguments_are_checked(kw, words):
    args = {"n": 3, **kw}
    n = args.pop("n")
    with pytest.raises(ValueError, match=words):
        BatchEnv("station_keeping", n, **args)


def test_a_given_plant_is_copied_per_copy():
    import urvm_mj
    b = BatchEnv("reach", 2, seeds=0, task_kwargs={"plant": urvm_mj.Plant(integrator="euler")})
    assert b.physics[0].plant is not b.physics[1].plant
    assert b.physics[0].plant.integrator == "euler"


def _run(b, actions):
    return [b.reset()] + [b.step(a) for a in actions]


def _same(xs, ys):
    for x, y in zip(xs[1:], ys[1:]):
        assert np.array_equal(x.step_type, y.step_type) and x.reward.tobytes() == y.reward.tobytes()
        assert all(x.observation[k].tobytes() == y.observation[k].tobytes() for k in x.observation)
    assert all(xs[0][k].tobytes() == ys[0][k].tobytes() for k in xs[0])


@pytest.mark.parametrize("task", ["station_keeping", "station_keeping_wrench"])
def test_compiled_batch_is_bit_identical_for_any_thread_count(task):
    """5 copies on 1, 2, 3 and 5 threads of the C pool (uneven chunks included), through an episode
    end and its auto-reset."""
    require_native()
    kw, ek = {"pilot": "random", "random_current": 0.4}, {"time_limit": 0.3}
    rng = np.random.RandomState(4)
    runs = {}
    for th in (1, 2, 3, 5):
        b = BatchEnv(task, 5, seeds=30, task_kwargs=kw, environment_kwargs=ek, threads=th)
        spec = b.action_spec()
        if not runs:
            actions = rng.uniform(spec.minimum, spec.maximum, size=(40, 5) + spec.shape)
        runs[th] = _run(b, actions)
        assert b._compiled is not None          # the steps ran in the compiled batch
        b.close()
    for th in (2, 3, 5):
        _same(runs[1], runs[th])
    assert {int(s) for r in runs[1][1:] for s in r.step_type} == {FIRST, MID, LAST}


def test_copies_are_up_to_date_when_looked_at_and_step_on_alone():
    """After compiled steps each copy is what its own env would be: step count, held inputs, the
    pilot's torque; a copy then stepped alone continues exactly as a single env."""
    require_native()
    kw = {"pilot": "random", "random_current": 0.3}
    b = BatchEnv("station_keeping", 2, seeds=(3, 4), task_kwargs=kw, threads=2)
    single = env.load("station_keeping", task_kwargs={**kw, "random": 3})
    b.reset()
    single.reset()
    rng = np.random.RandomState(5)
    for _ in range(7):
        a = rng.uniform(-20, 20, size=(2, 4))
        last = b.step(a)
        single.step(a[0])
    e = b.envs[0]
    assert e._step_count == single._step_count == 7
    assert np.array_equal(e.physics.plant.inputs[1], a[0])
    assert np.array_equal(e.physics.plant.inputs[1], single.physics.plant.inputs[1])
    assert np.array_equal(e.physics.plant.inputs[0], single.physics.plant.inputs[0])
    assert np.array_equal(e.physics.pilot_torque(), last.observation["pilot_torque"][0])
    for _ in range(5):
        a0 = rng.uniform(-20, 20, size=4)
        x, y = e.step(a0), single.step(a0)
        assert x.reward == y.reward and all(np.array_equal(x.observation[k], y.observation[k])
                                            for k in y.observation)
    assert np.array_equal(e.physics.plant.data.qpos, single.physics.plant.data.qpos)


class _Counting(env.tasks.StationKeeping):
    """A subclass that acts after each step and observes more: the batch steps it compiled and then
    observes each copy itself."""
    calls = 0

    def after_step(self, physics):
        type(self).calls += 1

    def get_observation(self, physics):
        obs = super().get_observation(physics)
        obs["depth"] = physics.plant.data.qpos[2:3].copy()
        return obs


def test_a_subclass_acting_after_the_step_or_observing_more_is_observed_per_copy(monkeypatch):
    require_native()
    from urvm_mj.env import tasks as T

    def factory(random=None, environment_kwargs=None, **kw):
        return T._environment("station_keeping", _Counting(random=random), None, None, environment_kwargs)
    monkeypatch.setitem(suite._FACTORIES, "counting", factory)
    ek = {"time_limit": 0.2}
    b = BatchEnv("counting", 3, seeds=SEEDS, environment_kwargs=ek, threads=2)
    singles = [factory(random=s, environment_kwargs=ek) for s in SEEDS]
    assert _compare(b, singles, 25, np.random.RandomState(6)) == {FIRST, MID, LAST}
    assert b._compiled is not None and b._compiled[3] is None      # stepped compiled, observed per copy
    _Counting.calls = 0
    r = b.step(np.zeros((3, 4)))
    assert list(r.step_type) == [MID] * 3 and _Counting.calls == 3 and r.observation["depth"].shape == (3, 1)


def test_two_threads_stepping_two_batches_at_once_and_a_forked_child():
    """The C pool takes one dispatcher at a time (another runs its chunks itself: the same bits) and
    starts again with no workers in a fork()ed child."""
    require_native()
    import os
    import threading
    rng = np.random.RandomState(7)
    actions = rng.uniform(-20, 20, size=(30, 4, 4))
    ref = _run(BatchEnv("station_keeping", 4, seeds=50, threads=2), actions)
    out = {}

    def work(k):
        out[k] = _run(BatchEnv("station_keeping", 4, seeds=50, threads=2), actions)
    ts = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    _same(ref, out[0])
    _same(ref, out[1])
    pid = os.fork()
    if pid == 0:      # the child: a batch on two threads, then exit with whether it matched
        try:
            got = _run(BatchEnv("station_keeping", 4, seeds=50, threads=2), actions)
            _same(ref, got)
            os._exit(0)
        except BaseException:
            os._exit(1)
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0


def test_the_batch_buffers_are_checked():
    require_native()
    from urvm_mj.loop import compiled_loop as cl
    b = BatchEnv("station_keeping", 2, seeds=0)
    b.reset()
    b.step(np.zeros((2, 4)))
    batch, out, refs, _ = b._compiled
    with pytest.raises(ValueError, match="does not fit"):
        batch.run(1, 1, np.zeros((2, 5)))
    with pytest.raises(ValueError, match="does not fit"):
        batch.run(1, 0)
    with pytest.raises(ValueError, match="C-contiguous float64"):
        batch.run(1, 1, np.zeros((2, 4), dtype=np.float32))
    with pytest.raises(ValueError, match="does not fit"):
        batch.run(1, 1, None, out, None, None)
    assert cl.WHY_OK == 0


def test_a_batch_env_used_by_another_thread_refuses_naming_itself():
    """While one thread is inside a BatchEnv call, another thread's step, reset, look inside or copy
    raises ConcurrentUse naming the BatchEnv, and leaves the copies as they were."""
    b = BatchEnv("station_keeping", 2, seeds=0, threads=2)
    b.reset()
    b.step(np.zeros((2, 4)))
    states = [ph.get_state().copy() for ph in b.physics]
    with held_by_another_thread(b._guard):
        for call in (lambda: b.step(np.zeros((2, 4))), b.reset, lambda: b.envs, lambda: copy.deepcopy(b)):
            with pytest.raises(ConcurrentUse, match=r"^BatchEnv: called from thread .* while thread "
                                                    r"'holder'"):
                call()
    assert all(np.array_equal(ph.get_state(), s) for ph, s in zip(b.physics, states))
    b.step(np.zeros((2, 4)))     # handed back: it steps


def test_one_batch_env_stepped_by_two_threads_is_an_error_not_a_crash():
    """The race itself (a segfault before), in a fresh interpreter: each thread finishes or gets
    ConcurrentUse; nothing else happens."""
    code = textwrap.dedent("""
        import threading
        import numpy as np
        from urvm_mj.env.batch_env import BatchEnv
        from urvm_mj.plant.threads import ConcurrentUse
        b = BatchEnv("station_keeping", 4, seeds=0, threads=2); b.reset()
        got = []
        def w():
            try:
                for _ in range(50):
                    b.step(np.zeros((4, 4)))
                got.append("done")
            except ConcurrentUse as e:
                got.append("refused" if "same BatchEnv" in str(e) else repr(e))
        ts = [threading.Thread(target=w) for _ in range(2)]; [t.start() for t in ts]; [t.join() for t in ts]
        assert len(got) == 2 and set(got) <= {"done", "refused"}, got
        print("ok")
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and r.stdout.strip() == "ok", (r.returncode, r.stdout, r.stderr)


def _continue(b, actions):
    out = []
    for a in actions:
        st = b.step(a)
        out.append((st.step_type.copy(), st.reward.copy(), st.discount.copy(),
                    {k: v.copy() for k, v in st.observation.items()}))
    return out


def _same_steps(x, y):
    for (t1, r1, d1, o1), (t2, r2, d2, o2) in zip(x, y, strict=True):
        assert np.array_equal(t1, t2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        assert o1.keys() == o2.keys() and all(np.array_equal(o1[k], o2[k]) for k in o1)


@pytest.mark.parametrize("task, kw", [("station_keeping", {"pilot": "random", "random_current": 0.5}),
                                      ("station_keeping_wrench", {"pilot": "random"}),
                                      ("reach", {})])
def test_a_copied_or_unpickled_batch_env_steps_on_bit_identically(task, kw):
    """After some steps (the compiled batch built, for the station-keeping tasks), deepcopy and pickle
    give independent BatchEnvs that go on, across an auto-reset, exactly as the original does."""
    ek = {"time_limit": 0.3}
    b = BatchEnv(task, 3, seeds=SEEDS, task_kwargs=kw, environment_kwargs=ek, threads=2)
    b.reset()
    rng = np.random.RandomState(3)
    spec = b.action_spec()
    actions = rng.uniform(spec.minimum, spec.maximum, size=(40, 3) + spec.shape)
    _continue(b, actions[:5])
    copies = [copy.deepcopy(b), pickle.loads(pickle.dumps(b))]
    assert all(c.physics[0].plant is not b.physics[0].plant for c in copies)
    ref = _continue(b, actions[5:])
    for c in copies:
        _same_steps(ref, _continue(c, actions[5:]))
        c.close()
    b.close()


@pytest.mark.parametrize("seeds, words", [(-1, r" must be None or a whole number in \[0, 2\*\*32 - 1\], "
                                                r"got int -1"),
                                          (2**32 - 2, r" \+ 2 \(copy 2's seed\) .*got int 4294967296"),
                                          (1.5, " must be None, one whole number .* got float 1.5"),
                                          ("7", ".*got str '7'"), (True, ".*got bool True"),
                                          ([1, 2, np.nan], r"\[2\] must be None or a whole number"),
                                          ([1, 2], ".*3 seeds, got 2")])
def test_seeds_are_checked_naming_the_argument_before_any_copy_is_reset(seeds, words):
    b = BatchEnv("station_keeping", 3, seeds=0)
    first = b.reset(seeds=5)
    with pytest.raises(ValueError, match="BatchEnv: reset seeds" + words):
        b.reset(seeds=seeds)
    with pytest.raises(ValueError, match="BatchEnv: seeds" + words):
        BatchEnv("station_keeping", 3, seeds=seeds)
    again = b.step(np.zeros((3, 4))).observation   # the batch was not reset: it steps on from `first`
    assert not np.array_equal(again["propeller_rates"], first["propeller_rates"])
