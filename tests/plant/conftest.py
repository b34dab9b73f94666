"""Every Plant test here runs on both backends: the native plugin and the Python reference layer."""
import os

import pytest

from urvm_mj.plant import backends


@pytest.fixture(params=["native", "python"], autouse=True)
def plant_backend(request, monkeypatch):
    ok, why = backends.native_available()
    if request.param == "native" and not ok:
        (pytest.fail if os.environ.get("CI") else pytest.skip)(f"native plugin unavailable: {why}")
    monkeypatch.setenv(backends.ENV, request.param)
    return request.param
