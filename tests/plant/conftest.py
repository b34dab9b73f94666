"""Every Plant test here runs on both backends: the native plugin and the Python reference layer."""
import pytest
from native_build import require_native

from urvm_mj.plant import backends


@pytest.fixture(params=["native", "python"], autouse=True)
def plant_backend(request, monkeypatch):
    if request.param == "native":
        require_native()   # skip on a developer's machine without a build, fail under CI
    monkeypatch.setenv(backends.ENV, request.param)
    return request.param
