"""The fixture that runs a Plant test on both backends.

To run another folder's Plant tests on both backends, add to that folder's conftest.py:

    import pytest
    from native_build import require_native   # tests/native_build.py
    from urvm_mj.plant import backends

    @pytest.fixture(params=["native", "python"], autouse=True)
    def plant_backend(request, monkeypatch):
        if request.param == "native":
            require_native()   # skip, or fail under CI
        monkeypatch.setenv(backends.ENV, request.param)   # every Plant() in the test uses it
        return request.param

or run the suite twice with the environment variable URVM_MJ_BACKEND=native / python.
"""
import pytest
from native_build import require_native

from urvm_mj.plant import backends


@pytest.fixture(params=["native", "python"])
def plant_backend(request, monkeypatch):
    """Every Plant() built in the test uses this backend (the default backend is patched); without
    a native build the native case is skipped (a failure under CI)."""
    if request.param == "native":
        require_native()
    monkeypatch.setenv(backends.ENV, request.param)
    return request.param
