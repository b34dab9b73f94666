"""Helpers shared by the native-plugin tests."""
import pytest

from urvm_mj.plant import backends

native_ok, native_why = backends.native_available()
requires_native = pytest.mark.skipif(not native_ok, reason=f"native plugin unavailable: {native_why}")
