"""The C dispatcher for MuJoCo's process-global callbacks (``urvm_cb_*`` in ``src/urvm_dispatch.c``).

MuJoCo has one ``mjcb_passive``, one ``mjcb_act_dyn`` and one ``mjcb_act_bias`` per process, shared by
every model in every thread. ``install()`` sets them, once and for good, to three C functions of
the plugin library (``mujoco.set_mjcb_*`` accept ctypes pointers to C functions and call them
directly: no Python, no GIL). Those forward to the Python entry points given to ``set_python`` only
for the models ``register``-ed (by address) and return at once, exactly as if no callback were set,
for every other model: native Plants, ``mujoco.rollout`` copies, the temporary models MuJoCo builds
while compiling. Registration is lock-free for the readers (the C callbacks) and serialised for the
writers, so models may be registered, stepped and unregistered from any number of threads.

This module knows nothing of the Python layer: ``urvm_mj.plant.dispatch`` wires it.
"""
import ctypes
import threading

import mujoco

from . import NativeUnavailable, load

# int passive(const mjModel*, mjData*): 0, or nonzero when it failed (qfrc_passive is then NaN)
PASSIVE_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
# int act(const mjModel*, mjData*, int actuator, int bias, double* out): bias 0 = act_dyn, 1 = act_bias
ACT_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int,
                          ctypes.POINTER(ctypes.c_double))
_SETTERS = (("passive", mujoco.set_mjcb_passive, mujoco.get_mjcb_passive),
            ("act_dyn", mujoco.set_mjcb_act_dyn, mujoco.get_mjcb_act_dyn),
            ("act_bias", mujoco.set_mjcb_act_bias, mujoco.get_mjcb_act_bias))
_lock = threading.Lock()
_state = {"lib": None, "python": None, "installed": False}


class ForeignCallback(RuntimeError):
    """Another MuJoCo callback occupies one of the slots the dispatcher needs."""


def _lib():
    lib = _state["lib"]
    if lib is None:
        lib = load()
        lib.urvm_dispatch_set_python.restype = None
        lib.urvm_dispatch_set_python.argtypes = (PASSIVE_FN, ACT_FN)
        for name in ("urvm_dispatch_register", "urvm_dispatch_unregister", "urvm_dispatch_registered"):
            getattr(lib, name).restype = ctypes.c_int
            getattr(lib, name).argtypes = (ctypes.c_void_p,)
        _state["lib"] = lib
    return lib


def available():
    """Whether the C dispatcher can be used (the plugin library loads)."""
    try:
        _lib()
        return True
    except NativeUnavailable:
        return False


def _c_callbacks():
    mine = _state.get("mine")
    if mine is None:
        lib = _lib()
        mine = _state["mine"] = {"passive": lib.urvm_cb_passive, "act_dyn": lib.urvm_cb_act_dyn,
                                 "act_bias": lib.urvm_cb_act_bias}
    return mine


def set_python(passive, act):
    """The Python entry points (a PASSIVE_FN and an ACT_FN; kept alive here for the process)."""
    with _lock:
        if _state["python"] is not None:
            raise RuntimeError("urvm_mj.native.dispatcher.set_python: the Python entry points are set once")
        _state["python"] = (passive, act)
        _lib().urvm_dispatch_set_python(passive, act)


def refuse_foreign(allowed=()):
    """ForeignCallback, naming the slot, if a callback other than the dispatcher (or ``allowed``)
    is installed: MuJoCo would call it for every model, compilation temporaries included."""
    mine = _c_callbacks() if available() else {}
    for name, _, get in _SETTERS:
        cur = get()
        if cur is not None and cur is not mine.get(name) and cur not in allowed:
            raise ForeignCallback(
                f"mujoco's mjcb_{name} holds another callback ({cur!r}); urvm_mj routes that "
                f"process-global callback by model for its Python backend, and MuJoCo would call yours "
                f"for every model, compilation temporaries included: remove it "
                f"(mujoco.set_mjcb_{name}(None))")


def install():
    """Make the C dispatcher MuJoCo's passive/act_dyn/act_bias callbacks (idempotent, permanent).

    Raises ForeignCallback, naming the slot, when some other callback is installed there: the
    dispatcher would silently replace it (or, installed later, it would replace the dispatcher)."""
    mine = _c_callbacks()
    with _lock:
        refuse_foreign()
        for name, put, get in _SETTERS:
            if get() is not mine[name]:
                put(mine[name])
        _state["installed"] = True


def check_installed():
    """After ``install()``: put back a slot someone cleared; ForeignCallback if another callback
    replaced the dispatcher (it would otherwise run for our models, or ours not at all)."""
    if not _state["installed"]:
        return
    mine = _c_callbacks()
    for name, put, get in _SETTERS:
        cur = get()
        if cur is None:
            put(mine[name])
        elif cur is not mine[name]:
            raise ForeignCallback(f"mujoco's mjcb_{name} was replaced by {cur!r} while urvm_mj's "
                                  f"Python-backend Plants route it by model: restore it with "
                                  f"mujoco.set_mjcb_{name}(None)")


def register(m_address):
    """Route the callbacks of the model at this address to the Python entry points."""
    if _lib().urvm_dispatch_register(ctypes.c_void_p(m_address)):
        raise RuntimeError("urvm_mj: too many Python-backend models alive at once "
                           "(the dispatcher holds 4096)")


def unregister(m_address):
    """Stop routing the model at this address (returns how many models are still registered)."""
    return int(_lib().urvm_dispatch_unregister(ctypes.c_void_p(m_address)))


def registered(m_address):
    return bool(_lib().urvm_dispatch_registered(ctypes.c_void_p(m_address)))
