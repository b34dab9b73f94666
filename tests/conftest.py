"""Shared test helpers: variants of the shipped MJCF built with MjSpec (never copies of the file)."""
import mujoco
import numpy as np
import pytest

import urvm_mj.mjcf


def thesis_spec():
    return mujoco.MjSpec.from_file(str(urvm_mj.mjcf.path("urvm.xml")))


def vehicle_only_spec(added_mass_scale=1.0):
    """The thesis vehicle without its arm (and without the arm's annotations)."""
    s = thesis_spec()
    s.delete(s.body("link1"))
    for n in list(s.numerics):
        if n.name.startswith("urvm:link"):
            s.delete(n)
    am = s.numeric("urvm:vehicle:added_mass")
    am.data = [added_mass_scale * x for x in am.data]
    return s


@pytest.fixture
def thesis():
    """Factory: a fresh MjSpec of the shipped thesis model, to edit in a test."""
    return thesis_spec


@pytest.fixture
def vehicle_only():
    """Factory: the thesis vehicle without its arm (``vehicle_only(added_mass_scale=...)``)."""
    return vehicle_only_spec


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
