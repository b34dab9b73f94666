"""Fuzz: ``BatchEnv`` and ``make_vec`` actions and seeds.

Contract in fuzz_helpers.py: every input either works (finite observations and rewards) or raises
ValueError naming the argument (``action``/``actions``, ``seed``/``seeds``) before any copy moves
(the copies' states unchanged); nothing on stderr, no warning, no crash, no silent NaN. The oracle of
validity is the documented one: actions of shape (n, 4), real numbers within the action spec;
seeds None, one whole number s (copy i gets s + i) or n seeds, each None or a whole number, all in
[0, 2**32 - 1].
"""
import math

import numpy as np
import pytest
from fuzz_helpers import HUGE, SPECIAL, Quiet, assert_names, finite
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from urvm_mj.env.batch_env import BatchEnv
from urvm_mj.env.gym import make_vec

pytestmark = pytest.mark.fuzz

N = 3
MAX_SEED = 2**32 - 1


@pytest.fixture(scope="module", params=["station_keeping", "reach"])
def batch(request):
    """The compiled batch (station_keeping) and the per-copy path (reach), short episodes."""
    b = BatchEnv(request.param, N, seeds=0, environment_kwargs={"time_limit": 0.2}, threads=2)
    b.reset()
    yield b
    b.close()


@pytest.fixture(scope="module")
def vector_env():
    v = make_vec("station_keeping", N, environment_kwargs={"time_limit": 0.2})
    v.reset(seed=0)
    yield v
    v.close()


def _states(b):
    return [ph.get_state().copy() for ph in b.physics]


# -- actions ---------------------------------------------------------------------------------
entries = st.one_of(st.floats(-30.0, 30.0, allow_nan=False), st.sampled_from(SPECIAL + HUGE))
actions = st.one_of(
    hnp.arrays(np.float64, (N, 4), elements=st.floats(-1.0, 1.0)),                  # within any spec
    hnp.arrays(np.float64, (N, 4), elements=entries),                                # NaN, inf, huge, out
    hnp.arrays(st.sampled_from([np.float32, np.int64, np.int8, np.bool_, np.uint16]), (N, 4)),
    hnp.arrays(np.complex128, (N, 4), elements=st.complex_numbers(max_magnitude=2, allow_nan=False)),
    hnp.arrays(np.float64, st.sampled_from([(4,), (N,), (N, 3), (N, 5), (N + 1, 4), (N, 4, 1), (),
                                            (1, N, 4)])),
    st.lists(st.lists(st.sampled_from(["0", "x", None, 1.0]), min_size=4, max_size=4), min_size=N,
             max_size=N),
    st.sampled_from([None, "zeros", {"a": 1}, 0.0, math.nan, [[0.0] * 4] * N]),
)


def _valid_action(a, spec):
    try:
        arr = np.asarray(a)
    except Exception:       # noqa: BLE001 - ragged or odd objects: not a valid action
        return False
    if arr.shape != (N,) + spec.shape or arr.dtype.kind not in "biuf":
        return False
    f = arr.astype(float)
    return bool(np.all(np.isfinite(f)) and np.all(f >= spec.minimum) and np.all(f <= spec.maximum))


@given(a=actions)
def test_batch_env_actions(batch, a, capfd):
    spec = batch.action_spec()
    valid = _valid_action(a, spec)
    before = _states(batch)
    with Quiet(capfd):
        try:
            st_ = batch.step(a)
        except (ValueError, TypeError) as e:
            assert not valid, f"a valid action refused: {e}"
            assert_names(e, "action")
            assert all(np.array_equal(x, y) for x, y in zip(before, _states(batch))), "a refused step moved"
            return
    assert valid, f"an invalid action accepted: {a!r}"
    finite(st_.reward, st_.discount, *st_.observation.values())


@given(a=actions)
def test_make_vec_actions(vector_env, a, capfd):
    valid = _valid_action(a, vector_env.batch.action_spec())
    with Quiet(capfd):
        try:
            obs, reward, term, trunc, info = vector_env.step(a)
        except (ValueError, TypeError) as e:
            assert not valid, f"a valid action refused: {e}"
            assert_names(e, "action")
            return
    assert valid, f"an invalid action accepted: {a!r}"
    finite(reward, *obs.values())


# -- seeds -----------------------------------------------------------------------------------
one_seed = st.one_of(st.none(), st.integers(0, MAX_SEED), st.integers(-2**40, 2**70),
                     st.integers(0, 50).map(np.int64), st.sampled_from([True, 1.0, 2.5, math.nan, "3", b"1"]))
seeds = st.one_of(one_seed,
                  st.lists(one_seed, min_size=N, max_size=N),
                  st.lists(one_seed, min_size=0, max_size=N + 2).filter(lambda s: len(s) != N),
                  st.lists(st.integers(0, 100), min_size=N, max_size=N).map(np.array),
                  st.sampled_from([{"a": 1}, "123", (1, 2, 3), range(N)]))


def _seed_ok(s, last_offset=0):
    return s is None or (isinstance(s, (int, np.integer)) and not isinstance(s, bool)
                         and 0 <= s and s + last_offset <= MAX_SEED)


def _valid_seeds(s):
    if s is None or (isinstance(s, (int, np.integer)) and not isinstance(s, bool)):
        return _seed_ok(s, N - 1)
    if isinstance(s, (str, bytes, dict, float, bool)):
        return False
    s = list(s)
    return len(s) == N and all(_seed_ok(x) for x in s)


@given(s=seeds)
def test_batch_env_seeds(batch, s, capfd):
    valid = _valid_seeds(s)
    with Quiet(capfd):
        try:
            obs = batch.reset(seeds=s)
        except (ValueError, TypeError) as e:
            assert not valid, f"valid seeds refused: {e}"
            assert_names(e, "seed")
            return
    assert valid, f"invalid seeds accepted: {s!r}"
    finite(*obs.values())


@given(s=seeds)
def test_make_vec_seeds(vector_env, s, capfd):
    valid = _valid_seeds(s)
    with Quiet(capfd):
        try:
            obs, info = vector_env.reset(seed=s)
        except (ValueError, TypeError) as e:
            assert not valid, f"valid seeds refused: {e}"
            assert_names(e, "seed")
            return
    assert valid, f"invalid seeds accepted: {s!r}"
    finite(*obs.values())
