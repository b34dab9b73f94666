"""Backend selection for ``Plant``: ``"native"`` (the urvm.hydro MuJoCo plugin, C) or ``"python"``
(``urvm_mj.plant.layer``, the readable reference). Both read the same MJCF annotations.

``resolve(None)`` picks the environment variable ``URVM_MJ_BACKEND`` when set (to run a whole test
suite on one backend), else native when the plugin is built and matches the installed MuJoCo,
python otherwise; ``resolve("native")`` raises with the reason when it is not available.

Dependencies are one-way: the plant imports ``urvm_mj.native``; the native package never imports
the plant.
"""
import os

from .. import native
from .layer import HydroLayer
from .plugin_layer import NativeLayer

BACKENDS = ("native", "python")
ENV = "URVM_MJ_BACKEND"


def native_available():
    """(bool, reason) - whether the native plugin loads in this process."""
    return native.available()


def default_backend():
    env = os.environ.get(ENV)
    if env:
        if env not in BACKENDS:
            raise ValueError(f"environment variable {ENV}={env!r} must be one of {list(BACKENDS)}")
        return env
    return "native" if native_available()[0] else "python"


def resolve(backend=None):
    if backend is None:
        backend = default_backend()
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)} (or None for the default), "
                         f"got {backend!r}")
    if backend == "native":
        ok, why = native_available()
        if not ok:
            raise RuntimeError(f"Plant(backend='native'): {why}")
    return backend


def prepare_spec(backend, spec, **flags):
    """Before compiling: declare the plugin (native) or remove one the MJCF declares (python)."""
    if backend == "native":
        native.attach(spec, **flags)
    elif any(p.plugin_name == native.PLUGIN_NAME for p in spec.plugins):
        native.detach(spec)


def make_layer(backend, m, d, hydro, **flags):
    """The layer object the Plant talks to (same interface for both backends)."""
    if backend == "native":
        return NativeLayer(m, d, hydro, **flags)
    return HydroLayer(m, hydro, d, **flags)
