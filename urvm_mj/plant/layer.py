"""The Python backend: the force model (``forces.HydroForces``) wired into MuJoCo's callbacks.

``HydroLayer`` registers its model with ``dispatch``, which routes MuJoCo's process-global
``mjcb_passive`` / ``mjcb_act_dyn`` / ``mjcb_act_bias`` by model to it (and to nothing else), and
attaches the ``MjData`` it computes on (the Plant's; ``attach`` more of them). ``callbacks()`` is
the block every MuJoCo call on a Python-backend model runs in: it raises, when the block ends, an
exception a callback raised (see ``dispatch``).

Threads: separate Plants may be built, stepped and freed in any threads at once (the dispatcher is
safe to call from any thread and the scratch is per MjData); one Plant, like one MjData, belongs
to one thread at a time.
"""
from . import dispatch
from .dispatch import callbacks
from .forces import HydroForces

__all__ = ["HydroLayer", "callbacks"]


class HydroLayer(HydroForces):
    """The force model of one compiled model, acting through MuJoCo's callbacks on the datas
    attached to it; unregistered when freed."""

    def __init__(self, m, spec, d=None, *, added_mass=True, drag=True, buoyancy=True, thrusters=True):
        super().__init__(m, spec, added_mass=added_mass, drag=drag, buoyancy=buoyancy, thrusters=thrusters)
        self._datas = {}
        if d is not None:
            self.attach(d)
        dispatch.register(self)

    def attach(self, d):
        """Let the callbacks act on this MjData of the layer's model (the Plant's own is attached)."""
        if d.model._address != self.model._address:
            raise ValueError("HydroLayer.attach: the MjData belongs to another model")
        self._datas[d._address] = d

    def data_at(self, address):
        """The attached MjData at this address (the C dispatcher passes raw pointers)."""
        d = self._datas.get(address)
        if d is None:
            raise RuntimeError(f"urvm_mj Python layer: MuJoCo evaluated model {self.model._address:#x} on "
                               f"an MjData ({address:#x}) not attached to its layer: the Python backend "
                               f"computes only on the Plant's data (or one given to plant.layer.attach(d))")
        return d

    def callbacks(self):
        """The block MuJoCo calls on this model run in (see ``dispatch.callbacks``)."""
        return callbacks()
