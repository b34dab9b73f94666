"""The ee_tracking task: the dm_env contract, its target, determinism, and the centralized baseline
against the zero policy."""
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils

from urvm_mj import env
from urvm_mj.env.baselines import average_return
from urvm_mj.env.ee_tracking_task import EE_TOLERANCE, CentralizedPolicy

SHORT = {"time_limit": 0.05}


class EETrackingContract(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return env.load("ee_tracking", task_kwargs={"random": 0}, environment_kwargs=SHORT)

    def make_action_sequence(self):
        spec = self.environment.action_spec()
        rng = np.random.RandomState(0)
        for _ in range(12):
            yield rng.uniform(spec.minimum, spec.maximum)


class EETrackingCurrentContract(EETrackingContract):
    def make_object_under_test(self):
        return env.load("ee_tracking", task_kwargs={"random": 1, "random_current": 0.3},
                        environment_kwargs=SHORT)


def test_registered_with_its_time_limit_and_action_spec():
    assert "ee_tracking" in env.TASKS
    e = env.load("ee_tracking")
    assert e._step_limit == pytest.approx(env.DEFAULT_TIME_LIMIT["ee_tracking"] / e.control_timestep())
    s = e.action_spec()
    np.testing.assert_array_equal(s.maximum, [5, 5, 5, 24, 24, 24, 24])


def test_the_target_starts_at_the_end_effector_and_moves_on_a_circle():
    e = env.load("ee_tracking", task_kwargs={"random": 4})
    ts = e.reset()
    o = ts.observation
    np.testing.assert_allclose(o["ee_desired"], o["end_effector"], atol=1e-12)
    np.testing.assert_allclose(o["ee_desired_velocity"], 0.0, atol=1e-12)
    path = e.task.path
    center = np.array(path.center)
    for _ in range(50):
        ts = e.step(np.zeros(e.action_spec().shape))
    p = ts.observation["ee_desired"]
    assert np.linalg.norm(p - center) == pytest.approx(path.radius)
    assert np.linalg.norm(p - o["ee_desired"]) > 0.005
    assert 0.0 <= ts.reward <= 1.0


def test_same_seed_same_episode():
    def run(seed):
        e = env.load("ee_tracking", task_kwargs={"random": seed}, environment_kwargs={"time_limit": 0.2})
        pol = CentralizedPolicy(e)
        ts, obs = e.reset(), []
        while not ts.last():
            ts = e.step(pol(ts))
            obs.append(np.concatenate([v.ravel() for v in ts.observation.values()]))
        return np.array(obs)
    a, b = run(3), run(3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, run(4))


def test_centralized_baseline_tracks_and_beats_the_zero_policy():
    kw = dict(task="ee_tracking", episodes=2, environment_kwargs={"time_limit": 2.0})
    smc = average_return(CentralizedPolicy, **kw)
    zero = average_return("zero", **kw)
    assert smc["mean_reward_per_step"] > 0.95
    assert zero["mean_reward_per_step"] < 0.6
    # and the reward is the end effector's distance to the target
    e = env.load("ee_tracking", task_kwargs={"random": 0}, environment_kwargs={"time_limit": 0.5})
    pol = CentralizedPolicy(e)
    ts = e.reset()
    while not ts.last():
        ts = e.step(pol(ts))
        assert np.linalg.norm(ts.observation["to_desired"]) < EE_TOLERANCE


def test_bad_q0_is_named():
    e = env.load("ee_tracking", task_kwargs={"q0": (0.0, 0.1)})
    with pytest.raises(ValueError, match="q0 has 2 entries; the plant has 3 joints"):
        e.reset()
