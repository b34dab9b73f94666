"""``NativeLayer``: the Plant's view of the urvm.hydro plugin acting on one (model, data).

The plugin computes the forces inside MuJoCo's own pipeline; this object writes the inputs a
scenario changes (current, external wrench) into the data's plugin state, and is the Python force
model (``forces.HydroForces``) of the same model for the Plant's diagnostics: ``hydro_wrenches``,
``coupling_wrench`` and ``kinetic_energy`` are **recomputed** in Python with the same laws and the
same annotations, not read from the plugin (tests/native/test_plugin.py checks that J^T of the
recomputed wrenches is the plugin's qfrc_passive, and J^T M_A J its change of M). No Python
callback ever acts on this model (it is not registered with ``dispatch``).
"""
import contextlib

import numpy as np

from .. import native
from ..hydro import as_current
from .forces import HydroForces


class NativeLayer(HydroForces):
    """Same interface as ``layer.HydroLayer``; the plugin computes, Python only diagnoses."""

    def __init__(self, m, d, spec, *, added_mass=True, drag=True, buoyancy=True, thrusters=True):
        self._m, self._d = m, d
        self._slice = native.state_slice(m)
        self._current = None
        super().__init__(m, spec, added_mass=added_mass, drag=drag, buoyancy=buoyancy, thrusters=thrusters)

    @property
    def current(self):
        return self._current

    @current.setter
    def current(self, c):
        c = as_current(c)
        native.set_current(self._m, self._d, c)   # a function current is kept alive with the data
        self._current = c

    @property
    def wrench(self):
        return self._d.plugin_state[self._slice.start:self._slice.start + 6].copy()

    @wrench.setter
    def wrench(self, w):
        self._d.plugin_state[self._slice.start:self._slice.start + 6] = np.asarray(w, dtype=float).reshape(6)

    @contextlib.contextmanager
    def callbacks(self):
        """The block MuJoCo calls on this model run in: no Python callbacks to install; raises, when it
        ends, an exception the data's current function raised inside it (the plugin cannot)."""
        try:
            yield
        finally:
            e = native.take_current_error(self._m, self._d)
            if e is not None:
                raise e

    def step_n(self, m, d, n):
        """n steps in C; the number of good steps (see urvm_mj.native.step_n)."""
        return native.step_n(m, d, n)

    def passive(self, m, d):  # pragma: no cover - the plugin computes this
        raise RuntimeError("NativeLayer.passive: the urvm.hydro plugin computes the passive stage")
