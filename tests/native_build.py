"""Whether the native plugin is built, and what a test that needs it does when it is not: skip on a
developer's machine, fail under CI (``CI`` set, as CI services do), where a missing build is a broken
install that skips would hide."""
import os

import pytest

from urvm_mj.plant import backends


def under_ci():
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def native_available():
    """(ok, why not) of the native plugin of the urvm_mj under test."""
    return backends.native_available()


def require_native():
    """Skip (fail under CI) the calling test when the native plugin is not built."""
    ok, why = native_available()
    if not ok:
        msg = f"native plugin unavailable: {why}"
        if under_ci():
            pytest.fail(f"{msg} (CI: a missing native build is a failure)", pytrace=False)
        pytest.skip(msg)
