"""The Gymnasium adapter (shimmy and gymnasium are in the ``test`` extra)."""
import gymnasium
import numpy as np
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
