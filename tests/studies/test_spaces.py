"""Scenario spaces (studies/spaces.py): deterministic samples, stable ids and seeds, clear errors."""
import math

import numpy as np
import pytest

from urvm_mj.control import sensors as sn
from urvm_mj.studies.spaces import (
    Choice,
    Grid,
    LogUniform,
    Normal,
    Space,
    Uniform,
    index_of,
    sample_id,
    sample_seed,
)


def space():
    return Space(Grid("a", (1, 2, 3)), Grid("b", ("x", "y")), Uniform("u", -1.0, 2.0),
                 LogUniform("l", 1e-3, 10.0), Normal("n", 5.0, 0.5), Choice("c", (0.1, 0.2, 0.4)),
                 points=[{"a": 9, "b": "z", "u": 0.0, "l": 1.0, "n": 5.0, "c": 0.2}])


def test_samples_are_deterministic_and_independent_of_the_count():
    s, t = space(), space()
    assert [s.sample(i, 7) for i in range(40)] == [t.sample(i, 7) for i in reversed(range(40))][::-1]
    assert s.sample(13, 7) != s.sample(13, 8)               # the seed matters
    assert s.sample(0, 7) == s.points[0]                     # explicit points come first
    assert s.size is None


def test_grid_order_last_fastest_and_the_grid_repeats_under_random_dimensions():
    s = space()
    combos = [(s.sample(i, 0)["a"], s.sample(i, 0)["b"]) for i in range(1, 13)]
    assert combos == [(1, "x"), (1, "y"), (2, "x"), (2, "y"), (3, "x"), (3, "y")] * 2
    g = Space(Grid("a", (1, 2)), Grid("b", (5, 6, 7)))
    assert g.size == 6 and [tuple(g.sample(i).values()) for i in range(6)] == [
        (1, 5), (1, 6), (1, 7), (2, 5), (2, 6), (2, 7)]
    with pytest.raises(ValueError, match="beyond this grid's 6 samples"):
        g.sample(6)


def test_random_dimensions_follow_their_distributions():
    s = Space(Uniform("u", -1.0, 2.0), LogUniform("l", 1e-3, 10.0), Normal("n", 5.0, 0.5),
              Choice("c", (1, 2, 4)))
    xs = [s.sample(i, 3) for i in range(20000)]
    u, n = np.array([x["u"] for x in xs]), np.array([x["n"] for x in xs])
    lg = np.log10([x["l"] for x in xs])
    assert u.min() >= -1.0 and u.max() < 2.0 and abs(u.mean() - 0.5) < 0.03
    assert lg.min() >= -3.0 and lg.max() <= 1.0 and abs(lg.mean() - (-1.0)) < 0.05
    assert abs(n.mean() - 5.0) < 0.02 and abs(n.std() / 0.5 - 1.0) < 0.03
    counts = np.bincount([x["c"] for x in xs])
    assert set(np.nonzero(counts)[0]) == {1, 2, 4}
    assert np.all(np.abs(counts[[1, 2, 4]] / 20000 - 1 / 3) < 0.02)
    assert np.corrcoef(u, n)[0, 1] ** 2 < 1e-3                # the dimensions are drawn independently


def test_a_dimension_draws_from_its_own_counter_stream():
    # the draw is splitmix64 of (study seed, crc32 of the name, sample index): adding a dimension
    # moves no other, and the value is the documented transform of sensors.uniforms
    import zlib
    a = Space(Uniform("u", 0.0, 1.0))
    b = Space(Choice("first", (1, 2)), Uniform("u", 0.0, 1.0), Uniform("w", 0.0, 1.0))
    for i in range(50):
        assert a.sample(i, 11)["u"] == b.sample(i, 11)["u"]
        _, u2 = sn.uniforms(sn.stream_key(11, zlib.crc32(b"u"), 0), i)
        assert a.sample(i, 11)["u"] == u2


def test_ids_and_seeds_are_stable():
    assert sample_id(42) == "s000042" and index_of("s000042") == 42
    assert sample_seed(5, 3) == sample_seed(5, 3) != sample_seed(5, 4) != sample_seed(6, 3)
    assert all(0 <= sample_seed(2 ** 64 - 1, i) < 2 ** 63 for i in range(100))
    with pytest.raises(ValueError, match="s000042"):
        index_of("42")


def test_product_and_bad_spaces_are_named():
    p = Space(Grid("a", (1, 2))).product(Space(Grid("b", (3, 4, 5))))
    assert p.size == 6 and p.names == ("a", "b")
    with pytest.raises(ValueError, match="named twice.*'a'"):
        Space(Grid("a", (1,)), Uniform("a", 0, 1))
    with pytest.raises(ValueError, match="need low < high"):
        Uniform("u", 1.0, 1.0)
    with pytest.raises(ValueError, match="0 < low < high"):
        LogUniform("l", 0.0, 1.0)
    with pytest.raises(ValueError, match="sd > 0"):
        Normal("n", 0.0, 0.0)
    with pytest.raises(ValueError, match="finite number"):
        Uniform("u", 0.0, math.inf)
    with pytest.raises(ValueError, match="non-empty"):
        Choice("c", ())
    with pytest.raises(ValueError, match="identifier"):
        Grid("not a name", (1,))
    with pytest.raises(ValueError, match=r"points\[0\].*missing \['b'\]"):
        Space(Grid("a", (1,)), Uniform("b", 0, 1), points=[{"a": 1}])
