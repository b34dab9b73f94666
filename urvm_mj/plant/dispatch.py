"""The wiring of the Python layer into MuJoCo's process-global callbacks, safe from any thread.

MuJoCo has one ``mjcb_passive`` / ``mjcb_act_dyn`` / ``mjcb_act_bias`` per process. Every
Python-backend layer ``register``-s its model here; the callbacks dispatch by model address and
never act on a model they do not own. Two modes, chosen once per process:

* **C dispatcher** (the plugin library loads; the usual case, even for ``backend="python"``): the
  library's ``urvm_cb_*`` are installed once, permanently (``urvm_mj.native.dispatcher``). They run
  without the GIL and return at once for unregistered models (native Plants, ``mujoco.rollout``
  copies, compilation temporaries), so native Plants, rollouts and compilations in other threads
  never meet a Python callback. For a registered model they call ``_c_passive`` / ``_c_act`` below
  (ctypes callbacks, which take the GIL), which find the layer and the ``MjData`` wrapper by address.
* **Python fallback** (no plugin library: no compiler at install time, so no native code exists to
  race with): Python callbacks are installed only inside ``callbacks()`` and all Python-backend
  computation and every compilation by urvm_mj (``compiling()``) hold one process lock, so a model
  never compiles while they are installed. Threads then take turns (correct, not parallel).

An exception raised inside a callback cannot cross MuJoCo's C code: it is kept (per thread, the
first one), the forces of that call are made NaN so that nothing downstream looks sane, further
callbacks of the same thread short-circuit, and ``callbacks()`` raises the exception itself when
its block ends (the Plant then restores its pre-step state). Nothing is printed.

Thread rules: a layer's scratch is per ``MjData``; one ``MjData`` (one Plant) must be used by one
thread at a time; separate Plants (and separate datas of one model) may run in any threads.
"""
import contextlib
import math
import threading
import weakref

import mujoco

from ..native import dispatcher

_OWNERS = weakref.WeakValueDictionary()   # model address -> the layer computing its callbacks
_lock = threading.RLock()                 # the Python fallback's process lock (see the docstring)
_mode = {"c": None}


class _PerThread(threading.local):
    error = None    # the first exception a callback raised in this thread's current MuJoCo call
    depth = 0       # nesting of callbacks() blocks in this thread


_thread = _PerThread()


def _record(e):
    if _thread.error is None:
        _thread.error = e


def c_dispatch():
    """True when the C dispatcher serves this process (decided once)."""
    if _mode["c"] is None:
        with _lock:
            if _mode["c"] is None:
                ok = dispatcher.available()
                if ok:
                    dispatcher.set_python(_C_PASSIVE, _C_ACT)
                _mode["c"] = ok
    return _mode["c"]


# -- the Python entry points of the C dispatcher (raw addresses) ----------------------------------
def _layer_and_data(m_address, d_address):
    layer = _OWNERS.get(m_address)
    if layer is None:        # its Plant was dropped while the model is still stepped: nothing to add
        return None, None
    return layer, layer.data_at(d_address)


def _c_passive(m_address, d_address):
    if _thread.error is not None:
        return 1
    try:
        layer, d = _layer_and_data(m_address, d_address)
        if layer is not None:
            layer.passive(layer.model, d)
        return 0
    except BaseException as e:   # incl. KeyboardInterrupt: raised again by callbacks()
        _record(e)
        return 1


def _c_act(m_address, d_address, i, bias, out):
    if _thread.error is not None:
        return 1
    try:
        layer, d = _layer_and_data(m_address, d_address)
        if layer is not None:
            out[0] = layer.thrust_of(d, i) if bias else layer.act_dyn(d, i)
        return 0
    except BaseException as e:
        _record(e)
        return 1


_C_PASSIVE = dispatcher.PASSIVE_FN(_c_passive)   # module-level: alive as long as the process can call them
_C_ACT = dispatcher.ACT_FN(_c_act)


# -- the Python fallback's callbacks (MuJoCo's Python wrappers) ------------------------------------
def _py_passive(m, d):
    layer = _OWNERS.get(m._address)
    if layer is None:
        return
    if _thread.error is None:
        try:
            layer.passive(m, d)
            return
        except BaseException as e:
            _record(e)
    d.qfrc_passive[:] = math.nan


def _py_act(m, d, i, bias):
    layer = _OWNERS.get(m._address)
    if layer is None:
        return 0.0
    if _thread.error is None:
        try:
            return layer.thrust_of(d, i) if bias else layer.act_dyn(d, i)
        except BaseException as e:
            _record(e)
    if not bias:
        adr = m.actuator_actadr[i]
        d.act_dot[adr:adr + m.actuator_actnum[i]] = math.nan
    return math.nan


def _py_act_dyn(m, d, i):
    return _py_act(m, d, i, False)


def _py_act_bias(m, d, i):
    return _py_act(m, d, i, True)


_PY = (_py_passive, _py_act_dyn, _py_act_bias)
_SLOTS = ((mujoco.set_mjcb_passive, mujoco.get_mjcb_passive),
          (mujoco.set_mjcb_act_dyn, mujoco.get_mjcb_act_dyn),
          (mujoco.set_mjcb_act_bias, mujoco.get_mjcb_act_bias))


# -- registration and the blocks Plants run MuJoCo in ----------------------------------------------
def register(layer):
    """Route the callbacks of ``layer.model`` to ``layer`` until the layer is freed."""
    address = layer.model._address
    if c_dispatch():
        dispatcher.install()
        _OWNERS[address] = layer
        dispatcher.register(address)
        weakref.finalize(layer, _unregister, address)
    else:
        _OWNERS[address] = layer


def _unregister(address):
    if address not in _OWNERS:   # (a new layer of a model at the same address keeps it registered)
        dispatcher.unregister(address)


@contextlib.contextmanager
def callbacks():
    """The block in which MuJoCo may run the Python layer of any registered model (in this thread).

    Raises, when the block ends, the first exception a callback raised inside it."""
    outer = _thread.depth == 0
    if outer:
        _thread.error = None
    _thread.depth += 1
    try:
        if c_dispatch():
            dispatcher.check_installed()
            yield
        else:
            with _lock:
                prev = tuple(get() for _, get in _SLOTS)
                mine = prev[0] is _py_passive
                if not mine:
                    for (put, _), fn in zip(_SLOTS, _PY):
                        put(fn)
                try:
                    yield
                finally:
                    if not mine:
                        for (put, _), fn in zip(_SLOTS, prev):
                            put(fn)
    finally:
        _thread.depth -= 1
        if outer:
            e, _thread.error = _thread.error, None
            if e is not None:
                raise e


@contextlib.contextmanager
def compiling():
    """The block in which urvm_mj compiles a model: with the Python fallback, under its process lock
    (its Python callbacks are never installed during a compilation). A callback someone else
    installed (it would run on the compiler's temporary models and fail) is refused by name."""
    if c_dispatch():
        dispatcher.refuse_foreign()
        yield
    else:
        with _lock:   # reentrant: this thread may be inside callbacks() (a Plant built in a callback)
            prev = tuple(get() for _, get in _SLOTS)
            ours = prev[0] is _py_passive
            if ours:
                for put, _ in _SLOTS:
                    put(None)
            try:
                dispatcher.refuse_foreign()
                yield
            finally:
                if ours:
                    for (put, _), fn in zip(_SLOTS, prev):
                        put(fn)
