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
