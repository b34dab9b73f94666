"""The compiled station-keeping observation and reward (env/observe.py, native/src/urvm_env.c) against
the reference formulas of env/tasks.py: the arithmetic entries bit for bit, the angles and what
follows from them within a few ulps (libm's atan2/hypot/sin/cos/acos/exp against numpy's SIMD loops);
the envs observe through it, and without it through the formulas."""
import numpy as np
import pytest
from native_build import require_native

import urvm_mj
from urvm_mj import env
from urvm_mj.env import observe
from urvm_mj.env import tasks as T

EPS = np.finfo(float).eps
EXACT = ("position", "orientation", "body_velocity", "joint_positions", "joint_velocities", "propeller_rates",
         "pilot_torque")


def _reference(task, physics, tau):
    p = physics.plant
    obs = task._observe(p, T.raw_state(physics), task._eta0, tau)
    return obs, task._reward(p, p.data.qpos, task._eta0, task._quat0)


def _set_episode(task, eta0, quat0):
    task._eta0, task._quat0 = np.asarray(eta0, float), np.asarray(quat0, float)
    task._ref = np.concatenate((task._eta0, task._quat0))


def _rows(task, physics, tau):
    """(compiled observation, its reward, reference observation, its reward) at the physics' state."""
    ob = observe.observer(physics, T.OBSERVE_PARAMS)
    got, reward = observe.split(ob.row(task._ref, tau), ob.keys)
    ref, ref_reward = _reference(task, physics, tau)
    return got, reward, ref, ref_reward


def _check(task, got, reward, ref, ref_reward):
    """Asserts a compiled row against the formulas' row: the arithmetic entries bit for bit, the angles
    and what carries them within the bounds below."""
    assert list(got) == list(ref)
    for k in EXACT:
        assert got[k].tobytes() == np.asarray(ref[k], dtype=float).tobytes(), k
    # an angle: a few ulps of max(|angle|, 1); the body-frame position error carries that angle
    # error times the distance; the wrapped angle errors and the reward a few ulps of pi and 1
    assert np.all(np.abs(got["euler"] - ref["euler"]) <= 4 * EPS * np.maximum(np.abs(ref["euler"]), 1.0))
    dist = np.linalg.norm(got["position"] - task._eta0[:3])
    assert np.all(np.abs(got["pose_error"][:3] - ref["pose_error"][:3]) <= 16 * EPS * (dist + 1.0))
    assert np.all(np.abs(got["pose_error"][3:] - ref["pose_error"][3:]) <= 16 * EPS)
    assert abs(reward - ref_reward) <= 4 * EPS


def _compare(task, physics, tau):
    """Asserts the compiled row against the formulas at the physics' state."""
    _check(task, *_rows(task, physics, tau))


def _random_state(p, rng, i):
    q = rng.normal(size=4)
    if i % 5 == 0:
        q = np.array([1.0, 0.0, 0.0, 0.0]) + 1e-9 * rng.normal(size=4)       # near the identity
    elif i % 5 == 1:
        th = rng.choice([-1.0, 1.0]) * np.pi / 2                                 # gimbal lock
        q = np.array([np.cos(th / 2), 0.0, np.sin(th / 2), 0.0]) * rng.uniform(0.5, 2.0)
    p.data.qpos[:3] = rng.normal(size=3) * rng.choice([1e-6, 1.0, 30.0])
    p.data.qpos[3:7] = q
    p.data.qpos[p.qpos_adr] = rng.uniform(-4, 4, size=p.n_joints)
    p.data.qvel[:] = rng.normal(size=p.data.qvel.size) * 3
    p.data.act[:] = rng.normal(size=p.data.act.size) * 100


def test_compiled_row_is_the_reference_formulas_at_random_states():
    require_native()
    e = env.load("station_keeping", task_kwargs={"random": 0})
    e.reset()
    rng = np.random.default_rng(3)
    for i in range(3000):
        _random_state(e.physics.plant, rng, i)
        q0 = rng.normal(size=4)
        _set_episode(e.task, np.r_[rng.normal(size=3), rng.uniform(-3, 3, size=3)], q0 / np.linalg.norm(q0))
        _compare(e.task, e.physics, rng.normal(size=3))


def _edge(ref, bound, up):
    """The float farthest from ref within |x - ref| <= bound (up: above ref, else below), and the next
    one beyond it: the last value the check accepts and the first it rejects."""
    step = np.inf if up else -np.inf
    x = ref + (bound if up else -bound)
    while abs(x - ref) > bound:
        x = np.nextafter(x, ref)
    while abs(np.nextafter(x, step) - ref) <= bound:
        x = np.nextafter(x, step)
    return x, np.nextafter(x, step)


def test_the_check_accepts_a_row_just_within_each_bound_and_rejects_one_just_beyond():
    """The bounds of the random-state test bite on every machine: whatever libm and numpy give there
    (equal on a CPU where numpy's kernels are libm's), a compiled row moved to the last float within a
    bound passes and one float further fails, for every bounded entry and each direction; one ulp off
    an exact entry fails."""
    require_native()
    e = env.load("station_keeping", task_kwargs={"random": 0})
    e.reset()
    rng = np.random.default_rng(8)
    _random_state(e.physics.plant, rng, 3)
    _set_episode(e.task, np.r_[rng.normal(size=3), 0.5, -0.4, 2.0], [1.0, 0.0, 0.0, 0.0])
    task, tau = e.task, rng.normal(size=3)
    got, reward, ref, ref_reward = _rows(task, e.physics, tau)
    _check(task, got, reward, ref, ref_reward)
    dist = np.linalg.norm(got["position"] - task._eta0[:3])
    bounds = {("euler", i): 4 * EPS * max(abs(ref["euler"][i]), 1.0) for i in range(3)}
    bounds.update({("pose_error", i): 16 * EPS * (dist + 1.0) for i in range(3)})
    bounds.update({("pose_error", i): 16 * EPS for i in range(3, 6)})
    for (key, i), bound in bounds.items():
        for up in (True, False):
            within, beyond = _edge(float(ref[key][i]), bound, up)
            for value, ok in ((within, True), (beyond, False)):
                moved = {k: np.array(v, dtype=float) for k, v in ref.items()}
                moved[key][i] = value
                if ok:
                    _check(task, moved, ref_reward, ref, ref_reward)
                else:
                    with pytest.raises(AssertionError):
                        _check(task, moved, ref_reward, ref, ref_reward)
    for up in (True, False):
        within, beyond = _edge(ref_reward, 4 * EPS, up)
        _check(task, ref, within, ref, ref_reward)
        with pytest.raises(AssertionError):
            _check(task, ref, beyond, ref, ref_reward)
    for k in EXACT:
        moved = {key: np.array(v, dtype=float) for key, v in ref.items()}
        moved[k][0] = np.nextafter(moved[k][0], np.inf)
        with pytest.raises(AssertionError, match=k):
            _check(task, moved, ref_reward, ref, ref_reward)


def test_wrapped_angle_errors_at_the_edges_are_numpys_mod():
    """pose_error wraps eta - eta0 + pi into [0, 2 pi) as numpy.mod does (signed zeros, exact pi)."""
    require_native()
    e = env.load("station_keeping", task_kwargs={"random": 0})
    e.reset()
    p = e.physics.plant
    p.set_state(eta=[0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    euler = observe.split(observe.observer(e.physics, T.OBSERVE_PARAMS).row(e.task._ref, np.zeros(3)),
                          observe.layout(3, 4)[0])[0]["euler"]
    for d in (np.pi, -np.pi, 0.0, -0.0, 3 * np.pi, -2 * np.pi, 1e-300):
        _set_episode(e.task, np.r_[0.0, 0.0, 0.0, euler - d], [1.0, 0.0, 0.0, 0.0])
        _compare(e.task, e.physics, np.zeros(3))
        got = observe.split(observe.observer(e.physics, T.OBSERVE_PARAMS).row(e.task._ref, np.zeros(3)),
                            observe.layout(3, 4)[0])[0]["pose_error"][3:]
        ref = np.mod(euler - (euler - d) + np.pi, 2 * np.pi) - np.pi
        assert got.tobytes() == ref.tobytes(), d


def test_fixed_base_plant_observes_the_identity_pose():
    require_native()
    e = env.load("station_keeping", task_kwargs={"random": 1, "plant": urvm_mj.Plant(fixed_base=True)})
    ts = e.reset()
    assert not e.physics.plant.floating
    for _ in range(5):
        ts = e.step(np.full(4, 3.0))
    _compare(e.task, e.physics, ts.observation["pilot_torque"])
    assert np.array_equal(ts.observation["orientation"], [1.0, 0.0, 0.0, 0.0]) and ts.reward == 1.0


@pytest.mark.parametrize("task", ["station_keeping", "station_keeping_wrench"])
def test_envs_observe_through_the_compiled_row_and_without_it_through_the_formulas(task, monkeypatch):
    """An episode observed compiled and one observed by the formulas (observer unavailable): the same
    physics bit for bit, observations within the bounds above (rewards included)."""
    require_native()
    kw = {"random": 5, "pilot": "random", "random_current": 0.4}
    runs = []
    for compiled in (True, False):
        if not compiled:
            monkeypatch.setattr(observe, "observer", lambda physics, params: None)
        e = env.load(task, task_kwargs=kw)
        spec = e.action_spec()
        rng = np.random.RandomState(0)
        steps = [e.reset()] + [e.step(rng.uniform(spec.minimum, spec.maximum)) for _ in range(60)]
        runs.append((steps, e.physics.plant.data.qpos.copy()))
    (a, qa), (b, qb) = runs
    assert np.array_equal(qa, qb)
    for x, y in zip(a, b):
        for k in EXACT:
            assert np.array_equal(x.observation[k], y.observation[k]), k
        for k in ("euler", "pose_error"):
            np.testing.assert_allclose(x.observation[k], y.observation[k], rtol=0, atol=64 * EPS)
        if not x.first():
            assert abs(x.reward - y.reward) <= 4 * EPS
