"""Which implementation a controller runs: its compiled update (C, in the plugin's library) or the
Python reference. The one place that decides, imported by the controllers (``station_keeper``,
``centralized``) and by their compiled twins (``compiled_keeper``, ``compiled_centralized``), and
importing neither: a leaf of ``urvm_mj.control``."""
from ..native import NativeUnavailable


class NativeRefused(ValueError):
    """The compiled controller cannot take this configuration (the message names what)."""


def select_backend(make, backend, who):
    """(the compiled controller ``make()`` or None, "native" | "python", why not native) for a
    controller ``who`` (its name in errors). backend None: native when the library is built and
    takes the configuration, else Python; "native": native or an error naming why not; "python":
    the reference implementation."""
    if backend not in (None, "native", "python"):
        raise ValueError(f"{who}: backend must be 'native', 'python' or None, got {backend!r}")
    if backend == "python":
        return None, "python", "backend='python' asked for"
    try:
        return make(), "native", ""
    except (NativeUnavailable, NativeRefused) as e:
        if backend == "native":
            raise
        return None, "python", str(e)
