"""``NativeLayer``: the Plant's view of the urvm.hydro plugin acting on one (model, data).

The forces are computed by the plugin inside MuJoCo's own pipeline; this object only writes the
inputs a scenario changes (current, external wrench) into the data's plugin state, and keeps the
Python layer's kinematics helpers (``body_jacobian``, ``body_terms``, ...) that the Plant's
diagnostics (``hydro_wrenches``, ``coupling_wrench``, ``kinetic_energy``) evaluate.
"""
import numpy as np

from ..hydro import as_current
from ..plant.layer import _LAYERS, HydroLayer
from . import set_current, state_slice


class NativeLayer(HydroLayer):
    """Same interface as ``HydroLayer``; the Python callbacks never act on this model."""

    def __init__(self, m, d, spec, *, added_mass=True, drag=True, buoyancy=True, thrusters=True):
        self._m, self._d = m, d
        self._slice = state_slice(m)
        self._current = None
        self._callback = None   # keeps a ctypes current callback alive while the plugin uses it
        super().__init__(m, spec, added_mass=added_mass, drag=drag, buoyancy=buoyancy, thrusters=thrusters)
        # HydroLayer registers itself with the Python dispatcher; here the plugin does the work,
        # and a second, Python, copy of the forces must not be added.
        if _LAYERS.get(m._address) is self:
            del _LAYERS[m._address]

    @property
    def current(self):
        return self._current

    @current.setter
    def current(self, c):
        c = as_current(c)
        self._callback = set_current(self._m, self._d, c)
        self._current = c

    @property
    def wrench(self):
        return self._d.plugin_state[self._slice.start:self._slice.start + 6].copy()

    @wrench.setter
    def wrench(self, w):
        self._d.plugin_state[self._slice.start:self._slice.start + 6] = np.asarray(w, dtype=float).reshape(6)

    def callbacks(self):
        """The Python callbacks this layer needs while MuJoCo runs: none (cf. layer.callbacks())."""
        import contextlib
        return contextlib.nullcontext()

    def step_n(self, m, d, n):
        """n steps in C; the number of good steps (see urvm_mj.native.step_n)."""
        from . import step_n
        return step_n(m, d, n)

    def passive(self, m, d):  # pragma: no cover - the plugin computes this
        raise RuntimeError("NativeLayer.passive: the urvm.hydro plugin computes the passive stage")
