"""Shared test helpers: variants of the shipped MJCF built with MjSpec (never copies of the file).

The suite tests the *installed* urvm_mj. ``python -m pytest`` (unlike the ``pytest`` script) puts the
working directory first on sys.path, so from a checkout it would import the source folder instead: no
compiled plugin (every native test skipped), no ``urvm_mj.viz``/``urvm_mj.mjcf`` (the build maps the
top-level viz/ and mjcf/ into the package). So before anything imports urvm_mj, the checkout is taken
off sys.path when urvm_mj is installed from somewhere else (``pip install .``); with an editable
install (``pip install -e .``) the installed package *is* the checkout and nothing changes. Under CI
(``CI`` set) a missing native build fails the run instead of skipping its tests.
"""
import importlib.util
import os
import sys
from pathlib import Path

import pytest

CHECKOUT = Path(__file__).resolve().parent.parent


def _is_checkout(entry):
    return Path(entry or ".").resolve() == CHECKOUT


def _installed_origin(path):
    """Where ``import urvm_mj`` would load from with ``path`` as sys.path (None: nowhere)."""
    saved = sys.path[:]
    sys.path[:] = path
    try:
        spec = importlib.util.find_spec("urvm_mj")
    finally:
        sys.path[:] = saved
    return None if spec is None or spec.origin is None else Path(spec.origin).resolve()


def _test_the_installed_package():
    others = [p for p in sys.path if not _is_checkout(p)]
    origin = _installed_origin(others)
    if origin is None:
        raise pytest.UsageError(f"urvm_mj is not installed; the tests run against the installed package: "
                                f"pip install -e '{CHECKOUT}[test]' (or pip install '{CHECKOUT}[test]')")
    source = CHECKOUT / "urvm_mj" / "__init__.py"
    if origin == source:
        return   # editable install: the installed package is this checkout
    loaded = sys.modules.get("urvm_mj")
    if loaded is not None and Path(loaded.__file__).resolve() == source:
        raise pytest.UsageError(f"urvm_mj was imported from the checkout {CHECKOUT} before the test "
                                f"configuration could select the installed one at {origin.parent}")
    sys.path[:] = others
    # Subprocesses the tests start (``python -c ...``, ``python -m urvm_mj.cli``) would put the
    # working directory - this checkout - first on their sys.path in the same way; Python >= 3.11
    # leaves it off with PYTHONSAFEPATH, so they test the installed package too.
    os.environ["PYTHONSAFEPATH"] = "1"


_test_the_installed_package()

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from native_build import native_available, under_ci  # noqa: E402

import urvm_mj  # noqa: E402
from urvm_mj.plant.model_io import default_mjcf  # noqa: E402


def pytest_report_header(config):
    ok, why = native_available()
    return [f"urvm_mj: {Path(urvm_mj.__file__).parent} (native plugin: {'built' if ok else why})"]


def pytest_sessionstart(session):
    ok, why = native_available()
    if not ok and under_ci():
        pytest.exit(f"CI: the native plugin is not built ({why}); every native test would be skipped",
                    returncode=1)


def thesis_spec():
    return mujoco.MjSpec.from_file(str(default_mjcf()))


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
