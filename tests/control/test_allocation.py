"""Allocation reproduces the commanded wrench, Lambda tau = f, where feasible (eq 4.46, 6.4)."""
import numpy as np
import pytest

from urvm_mj.control import StationKeeper, allocator
from urvm_mj.model import URVM
from urvm_mj.plant import Plant
from urvm_mj.thrusters import thruster_map


@pytest.fixture(scope="module")
def Lam():
    return Plant().thruster_map()   # the MJCF layout (assumption A14)


def test_even_split_is_exact_in_the_horizontal_plane(Lam, rng):
    even = allocator("even", Lam)
    for _ in range(20):
        X, Y, N = rng.uniform(-10, 10, 3)
        f = np.array([X, Y, 0, 0, 0, N])
        tau = even(f)
        assert np.allclose(Lam @ tau, f, atol=1e-12)


def test_even_split_shares_as_the_thesis_says(Lam):
    even = allocator("even", Lam)
    tau = even([4.0, 0, 0, 0, 0, 0])
    assert np.allclose(tau, [2, 2, 0, 0], atol=1e-12)            # surge force over the surge pair
    tau = even([0, 6.0, 0, 0, 0, 0])
    assert np.allclose(tau, [0, 0, 3, 3], atol=1e-12)            # sway force over the sway pair
    tau = even([0, 0, 0, 0, 0, 1.2])
    Nz = Lam[5] * tau
    assert Nz[0] + Nz[1] == pytest.approx(0.6) and Nz[2] + Nz[3] == pytest.approx(0.6)  # half each pair
    assert np.allclose(Lam[:2] @ tau, 0, atol=1e-12)


def test_pinv_exact_where_feasible_and_least_squares_otherwise(Lam, rng):
    pinv = allocator("pinv", Lam)
    for _ in range(20):
        f = Lam @ rng.uniform(-5, 5, 4)                        # in the range of Lambda
        assert np.allclose(Lam @ pinv(f), f, atol=1e-12)
    f = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])               # heave, roll, pitch unreachable
    tau = pinv(f)
    assert np.allclose(Lam @ tau, Lam @ np.linalg.lstsq(Lam, f, rcond=None)[0], atol=1e-12)


def test_pinv_with_limits_redistributes(Lam):
    pinv = allocator("pinv", Lam, limits=5.0)
    f = np.array([8.0, 0, 0, 0, 0, 0.9])    # unlimited: port 4 + 3 = 7 N > 5 N
    assert np.max(np.abs(np.linalg.pinv(Lam) @ f)) > 5
    tau = pinv(f)
    assert np.max(np.abs(tau)) <= 5 + 1e-12
    assert np.allclose(Lam @ tau, f, atol=1e-9)   # still feasible: the sway pair takes more yaw


def test_general_layout_and_errors(rng):
    # six thrusters, full actuation: pinv is exact for any wrench
    P = rng.uniform(-0.3, 0.3, (6, 3))
    D = rng.normal(size=(6, 3))
    Lam = thruster_map(P, D)
    f = rng.normal(size=6)
    assert np.allclose(Lam @ allocator("pinv", Lam)(f), f, atol=1e-9)
    with pytest.raises(ValueError, match="pinv"):
        allocator("even", Lam)
    with pytest.raises(ValueError, match="allocation must be one of"):
        allocator("magic", Lam)


@pytest.mark.parametrize("bad, words", [(-20.0, "needs L > 0"), (0.0, "needs L > 0"),
                                        (float("nan"), "must not be NaN"), ("x", "array of numbers"),
                                        ((5.0, 5.0), "not below upper"), ((10.0, -10.0), "not below upper")])
def test_bad_thrust_limits_are_refused_naming_the_value(bad, words):
    """A negative limit was read as its absolute value and a NaN clipped every thrust to NaN."""
    with pytest.raises(ValueError, match=words):
        StationKeeper(URVM.thesis(), thrust_limit=bad)
