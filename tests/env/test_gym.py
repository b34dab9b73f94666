"""The Gymnasium adapter (shimmy and gymnasium are in the ``test`` extra)."""
import copy
import pickle

import gymnasium
import numpy as np
import pytest
import shimmy  # noqa: F401  (the adapter's dependency: a missing one fails here, not as a skip)

from urvm_mj.env.gym import make


def test_gymnasium_env_checker_and_seeding():
    from gymnasium.utils.env_checker import check_env
    g = make("station_keeping", task_kwargs={"pilot": "random"}, environment_kwargs={"time_limit": 0.05})
    check_env(g, skip_render_check=True)   # includes reset(seed) determinism
    assert isinstance(g.observation_space, gymnasium.spaces.Dict)
    np.testing.assert_array_equal(g.action_space.high, [24.0] * 4)
    o1, _ = g.reset(seed=3)
    a = np.full(4, 12.0)
    r1 = [g.step(a) for _ in range(5)]
    o2, _ = g.reset(seed=3)
    r2 = [g.step(a) for _ in range(5)]
    assert all(np.array_equal(x[0]["position"], y[0]["position"]) and x[1] == y[1] for x, y in zip(r1, r2))
    assert r1[-1][3] and not r1[-1][2]   # time limit: truncated, not terminated
    g.close()


def test_vector_env_is_gymnasium_vector_api_and_equals_single_gym_envs():
    """make_vec: Gymnasium 1.x VectorEnv (spaces, next-step autoreset declared and done), every
    copy bit for bit the single gym env seeded with seed + i."""
    from gymnasium.vector import AutoresetMode, VectorEnv

    from urvm_mj.env.gym import make_vec
    kw, ek = {"pilot": "random", "random_current": 0.3}, {"time_limit": 0.05}
    v = make_vec("station_keeping", 3, task_kwargs=kw, environment_kwargs=ek, threads=2)
    assert isinstance(v, VectorEnv) and v.num_envs == 3
    assert v.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert v.action_space.shape == (3, 4) and v.single_action_space.shape == (4,)
    singles = [make("station_keeping", task_kwargs=kw, environment_kwargs=ek) for _ in range(3)]
    obs, info = v.reset(seed=10)
    assert v.observation_space.contains(obs)
    ref = [g.reset(seed=10 + i)[0] for i, g in enumerate(singles)]
    for i in range(3):
        assert all(np.array_equal(obs[k][i], ref[i][k]) for k in obs)
    v.action_space.seed(0)
    ended = np.zeros(3, dtype=bool)
    for step in range(12):
        a = v.action_space.sample()
        obs, rew, term, trunc, info = v.step(a)
        for i, g in enumerate(singles):
            if ended[i]:            # next-step autoreset: this step reset the copy
                o, r, te, tr = g.reset(seed=None)[0], 0.0, False, False
            else:
                o, r, te, tr, _ = g.step(a[i])
            assert all(np.array_equal(obs[k][i], o[k]) for k in obs)
            assert rew[i] == r and term[i] == te and trunc[i] == tr
        ended = term | trunc
        if step == 4:
            assert np.all(trunc) and not np.any(term)       # the time limit: truncated
    v.close()


def test_vector_env_reset_takes_one_seed_per_copy_one_int_or_none():
    """seed=[s0, s1, s2] seeds copy i with s_i (the single gym env reset with s_i), seed=s with s + i,
    seed=None reseeds nothing; a bad seed is refused naming it, before any copy is reset."""
    from urvm_mj.env.gym import make_vec
    kw = {"pilot": "random", "random_current": 0.5}
    v = make_vec("station_keeping", 3, task_kwargs=kw)
    obs, info = v.reset(seed=[4, 9, 2])
    assert info == {}
    for i, s in enumerate((4, 9, 2)):
        ref = make("station_keeping", task_kwargs=kw).reset(seed=s)[0]
        assert all(np.array_equal(obs[k][i], ref[k]) for k in obs)
    listed = v.reset(seed=[7, 8, 9])[0]
    counted = v.reset(seed=7)[0]
    assert all(np.array_equal(listed[k], counted[k]) for k in listed)
    assert v.np_random_seed == 7
    nothing = v.reset()[0]           # None: the copies' random states go on (a new episode)
    assert not np.array_equal(nothing["pilot_torque"], counted["pilot_torque"])
    for bad in ([1, 2], [1, 2, -3], "1", 2.0):
        with pytest.raises(ValueError, match="BatchEnv: reset seeds"):
            v.reset(seed=bad)
    with pytest.raises(ValueError, match="options are not supported"):
        v.reset(seed=1, options={"reset_mask": np.ones(3, dtype=bool)})
    v.close()


def test_vector_env_copies_and_pickles_before_and_after_stepping_and_steps_on_identically():
    from urvm_mj.env.gym import make_vec
    v = make_vec("station_keeping", 2, task_kwargs={"random_current": 0.3}, threads=2)
    v.reset(seed=3)
    v.action_space.seed(1)
    actions = [v.action_space.sample() for _ in range(8)]
    for stepped in (0, 3):
        for a in actions[:stepped]:
            v.step(a)
        twins = [copy.deepcopy(v), pickle.loads(pickle.dumps(v))]
        ref = [v.step(a) for a in actions[stepped:]]
        for w in twins:
            assert w.batch is not v.batch
            got = [w.step(a) for a in actions[stepped:]]
            for r, g in zip(ref, got):
                assert all(np.array_equal(r[0][k], g[0][k]) for k in r[0])
                assert all(np.array_equal(x, y) for x, y in zip(r[1:4], g[1:4]))
            w.close()
        v.reset(seed=3)
    v.close()


def test_vector_env_refuses_a_second_thread_naming_itself():
    from urvm_mj.env.gym import make_vec
    from urvm_mj.plant.threads import ConcurrentUse, held_by_another_thread
    v = make_vec("station_keeping", 2)
    v.reset(seed=0)
    with held_by_another_thread(v._guard):
        with pytest.raises(ConcurrentUse, match=r"^make_vec env \(URVMVectorEnv\): called from thread"):
            v.step(np.zeros((2, 4)))
        with pytest.raises(ConcurrentUse, match=r"^make_vec env"):
            v.reset(seed=1)
    v.step(np.zeros((2, 4)))
    v.close()
