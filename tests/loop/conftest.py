import pytest

from urvm_mj.loop import compiled_loop as cl


@pytest.fixture(autouse=True, scope="package")
def _need_compiled_loop():
    from urvm_mj.native import NativeUnavailable
    try:
        cl.library()
    except NativeUnavailable as e:
        from native_build import under_ci
        if under_ci():
            pytest.fail(f"compiled closed loop unavailable: {e}", pytrace=False)
        pytest.skip(f"compiled closed loop unavailable: {e}")
