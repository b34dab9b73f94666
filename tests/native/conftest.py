"""The fixture that runs a Plant test on both backends.

To run another folder's Plant tests on both backends, add to that folder's conftest.py:

    import pytest
    from urvm_mj.plant import backends

    @pytest.fixture(params=["native", "python"], autouse=True)
    def plant_backend(request, monkeypatch):
        if request.param == "native" and not backends.native_available()[0]:
            pytest.skip("native plugin unavailable")
        monkeypatch.setenv(backends.ENV, request.param)   # every Plant() in the test uses it
        return request.param

or run the suite twice with the environment variable URVM_MJ_BACKEND=native / python.
"""
import pytest

from urvm_mj.plant import backends


@pytest.fixture(params=["native", "python"])
def plant_backend(request, monkeypatch):
    """Every Plant() built in the test uses this backend (the default backend is patched)."""
    ok, why = backends.native_available()
    if request.param == "native" and not ok:
        pytest.skip(f"native plugin unavailable: {why}")
    monkeypatch.setenv(backends.ENV, request.param)
    return request.param
