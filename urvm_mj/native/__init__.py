"""The ``urvm.hydro`` MuJoCo engine plugin: the hydrodynamic layer and Healey thrusters in C.

``src/urvm_plugin.c`` (with the force laws of ``src/urvm_laws.c``) is the C twin of
``urvm_mj/plant/forces.py`` (the readable reference and the oracle of the tests). It is built by
``pip install`` against the ``mujoco`` wheel it runs with and configured from the same ``urvm:``
annotations of the compiled model: there is no second source of parameters. Any MuJoCo program can use it:

    import mujoco, urvm_mj.native as native
    native.load()                                  # once per process (mj_loadPluginLibrary)
    spec = mujoco.MjSpec.from_file(".../urvm.xml")
    native.attach(spec)                            # <extension><plugin plugin="urvm.hydro">
    m = spec.compile(); d = mujoco.MjData(m)
    native.set_current(m, d, urvm_mj.hydro.Step((0.5, 0, 0), start=1.0, ramp=0.5))
    native.set_wrench(m, d, [0, 0, 0, 0, 0, 1.0])  # body frame [X Y Z K M N] at the vehicle CoM
    mujoco.mj_step(m, d)                           # no Python in the loop; rollout-safe

Per-mjData inputs (current and external wrench) live in ``d.plugin_state`` (see ``state_slice``),
so ``mj_copyData``, ``mj_getState(..., mjSTATE_PLUGIN)`` and ``mujoco.rollout`` carry them.
``mj_resetData`` keeps them (they describe the environment, not the vehicle's state).

The library also carries the process-wide dispatcher of MuJoCo's passive/actuator callbacks that
lets Python-backend models share the process with native ones in any threads
(``urvm_mj.native.dispatcher``), and its parser's field tables (``urvm_mj.native.tables``).
"""
import ctypes
import glob
import os
import re
import threading
import time
import weakref

import mujoco
import numpy as np

from ..checks import count
from ..hydro import CYLINDER_GAUSS_POINTS
from ..hydro.current import BUILT_IN, Constant, Pulse, Step, as_current, checked

PLUGIN_NAME = "urvm.hydro"
INSTANCE_NAME = "urvm"
FLAGS = ("added_mass", "drag", "buoyancy", "thrusters")

_DIR = os.path.dirname(os.path.abspath(__file__))
_lock = threading.Lock()
_state = {"lib": None, "error": None, "loaded": False}


class NativeUnavailable(RuntimeError):
    """The native plugin is not built, or was built against another MuJoCo."""


LIBRARY_ENV = "URVM_MJ_NATIVE_LIBRARY"


def library_path():
    """Path of the plugin library to load, or None when it was not built.

    The environment variable ``URVM_MJ_NATIVE_LIBRARY``, when set and non-empty, names a separately
    built plugin library to use instead of the one installed beside this module (e.g. the
    AddressSanitizer build of ``.ci/sanitize``); it must exist (NativeUnavailable otherwise). It is
    read when the library is first loaded, so set it before the first native Plant of the process.
    """
    override = os.environ.get(LIBRARY_ENV, "")
    if override:
        if not os.path.isfile(override):
            raise NativeUnavailable(f"{LIBRARY_ENV}={override!r} is not a file (it must name a built "
                                    f"urvm.hydro plugin library)")
        return os.path.abspath(override)
    hits = sorted(glob.glob(os.path.join(_DIR, "_urvm_hydro*.so"))
                  + glob.glob(os.path.join(_DIR, "_urvm_hydro*.dylib"))
                  + glob.glob(os.path.join(_DIR, "_urvm_hydro*.pyd")))
    return hits[0] if hits else None


def _open():
    path = library_path()
    if path is None:
        raise NativeUnavailable("the urvm.hydro plugin is not built (no urvm_mj/native/_urvm_hydro*.so); "
                                "reinstall urvm-mj with a C compiler available (pip install .) "
                                "or use Plant(backend='python')")
    try:
        lib = ctypes.CDLL(path)
    except OSError as e:
        want = re.search(r"libmujoco\.so\.([0-9.]+)", str(e))
        built = f"MuJoCo {want.group(1)}" if want else "another MuJoCo"
        raise NativeUnavailable(f"cannot load {path}: {e}. It was built against {built}, but mujoco "
                                f"{mujoco.__version__} is installed: install the MuJoCo urvm-mj pins "
                                f"(mujoco==4.0.1), or rebuild urvm-mj against this one "
                                f"(pip install --force-reinstall --no-deps --no-build-isolation .), "
                                f"or use Plant(backend='python')") from None
    built = lib.urvm_mujoco_version()
    if built != mujoco.mj_version():
        raise NativeUnavailable(f"{path} was built against MuJoCo {built} but mujoco {mujoco.__version__} "
                                f"({mujoco.mj_version()}) is installed: rebuild urvm-mj "
                                f"(pip install --force-reinstall --no-deps --no-build-isolation .) "
                                f"or use Plant(backend='python')")
    lib.urvm_check.restype = ctypes.c_int
    lib.urvm_check.argtypes = (ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_int)
    lib.urvm_instance.restype = ctypes.c_int
    lib.urvm_instance.argtypes = (ctypes.c_void_p,)
    lib.urvm_step_n.restype = ctypes.c_int
    lib.urvm_step_n.argtypes = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_int))
    lib.urvm_set_current_fn.restype = ctypes.c_int
    lib.urvm_set_current_fn.argtypes = (ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p)
    lib.urvm_current_error.restype = ctypes.c_int
    lib.urvm_current_error.argtypes = (ctypes.c_void_p, ctypes.c_int, ctypes.c_int)
    lib.urvm_state_bound.restype = ctypes.c_double
    lib.urvm_state_bound.argtypes = ()
    return lib


def load():
    """Load the plugin library into MuJoCo (once per process). Raises NativeUnavailable."""
    with _lock:
        if _state["loaded"]:
            return _state["lib"]
        if _state["error"] is not None:
            raise NativeUnavailable(_state["error"])
        try:
            lib = _open()
        except NativeUnavailable as e:
            _state["error"] = str(e)
            raise
        mujoco.mj_loadPluginLibrary(library_path())
        _state["lib"], _state["loaded"] = lib, True
        return lib


_bound = {}     # prefix -> the library with that part's signatures set


def bind(prefix, what, expected, signatures):
    """The plugin library with the ``urvm_<prefix>_*`` functions of one compiled part (the
    controller, the closed loop, ...) typed, once per process. ``expected``: {function: value} the
    part's build must report (its ABI, its record sizes); ``signatures``: {name: (restype,
    argtypes)} of ``urvm_<prefix>_<name>``. Raises NativeUnavailable naming what is missing or
    mismatched (the remedy is a rebuild)."""
    if prefix in _bound:
        return _bound[prefix]
    lib = load()
    rebuild = "rebuild urvm-mj (pip install --force-reinstall --no-deps --no-build-isolation .)"
    missing = [f for f in list(expected) + [f"urvm_{prefix}_{n}" for n in signatures] if not hasattr(lib, f)]
    if missing:
        raise NativeUnavailable(f"the native library has no compiled {what} ({missing[0]} and other "
                                f"urvm_{prefix}_* symbols): {rebuild}")
    got = {f: getattr(lib, f)() for f in expected}
    if got != expected:
        raise NativeUnavailable(f"the native {what} reports {got}, this module expects {expected}: {rebuild}")
    for name, (res, args) in signatures.items():
        fn = getattr(lib, f"urvm_{prefix}_{name}")
        fn.restype, fn.argtypes = res, args
    _bound[prefix] = lib
    return lib


def available():
    """(True, "") when the plugin loads, else (False, why)."""
    try:
        load()
        return True, ""
    except NativeUnavailable as e:
        return False, str(e)


def nstate():
    return int(load().urvm_nstate())


def max_ramps():
    return int(load().urvm_max_ramps())


def attach(spec, **flags):
    """Declare the plugin in an MjSpec (reusing an instance the MJCF already declares).

    ``flags``: added_mass, drag, buoyancy, thrusters (bool, default True): the layer's switches.
    """
    load()
    bad = set(flags) - set(FLAGS)
    if bad:
        raise ValueError(f"unknown urvm.hydro flag(s) {sorted(bad)}; known: {list(FLAGS)}")
    mine = [p for p in spec.plugins if p.plugin_name == PLUGIN_NAME]
    if len(mine) > 1:
        raise ValueError(f"the model declares {len(mine)} urvm.hydro plugin instances; one is enough")
    if mine:
        p = mine[0]
    else:
        spec.activate_plugin(PLUGIN_NAME)
        p = spec.add_plugin(name=INSTANCE_NAME, plugin_name=PLUGIN_NAME, active=True)
    cfg = dict(p.config)
    cfg.update({k: ("true" if v else "false") for k, v in flags.items()})
    cfg["gauss_points"] = str(CYLINDER_GAUSS_POINTS)   # the same quadrature as urvm_mj.hydro.drag
    p.config = cfg
    return p


def detach(spec):
    """Remove any urvm.hydro instance an MJCF declares (the Python backend acts instead)."""
    for p in [p for p in spec.plugins if p.plugin_name == PLUGIN_NAME]:
        spec.delete(p)


def instance(m):
    """Index of the urvm.hydro plugin instance in a compiled model (ValueError if absent)."""
    i = load().urvm_instance(ctypes.c_void_p(m._address))
    if i < 0:
        raise ValueError("the model has no urvm.hydro plugin instance (use urvm_mj.native.attach(spec))")
    return int(i)


def check(m, inst=-1):
    """Validate a compiled model's urvm: annotations with the plugin's own parser; ValueError on error."""
    buf = ctypes.create_string_buffer(2048)
    if load().urvm_check(ctypes.c_void_p(m._address), int(inst), buf, len(buf)):
        raise ValueError(f"urvm.hydro: {buf.value.decode()}")


def state_slice(m):
    """The slice of d.plugin_state holding the plugin's inputs: [wrench(6), v0(3), nramp, ramps...]."""
    i = instance(m)
    a = int(m.plugin_stateadr[i])
    return slice(a, a + int(m.plugin_statenum[i]))


def encode_current(current):
    """The plugin's representation [v0(3), n, (V(3), start, ramp) * n] of a Constant, Step or Pulse.

    v_f(t) = v0 + sum_k s_k(t) V_k with s_k the C1 smoothstep of urvm_mj.hydro.current (ramp 0: ideal step).
    """
    c = as_current(current)
    ramps = []
    v0 = np.zeros(3)
    # exact types: a subclass may override __call__, and then its fields do not describe it
    # (tests/plant/test_errors.py::test_a_current_subclass_of_ones_own_is_called)
    if type(c) is Constant:
        v0 = np.array(c.velocity)
    elif type(c) is Pulse:
        v = np.array(c.velocity)
        ramps = [(v, c.start, c.ramp), (-v, c.start + c.duration - c.ramp, c.ramp)]
    elif type(c) is Step:
        ramps = [(np.array(c.velocity), c.start, c.ramp)]
    else:
        raise ValueError(f"the plugin evaluates in C only the built-in currents Constant, Step and Pulse "
                         f"(urvm_mj.hydro, exact types); got {c!r}. Express it with those, or give it as a "
                         f"function (called back from C, not mujoco.rollout-safe)")
    if len(ramps) > max_ramps():
        raise ValueError(f"current needs {len(ramps)} ramps, the plugin holds {max_ramps()}")
    out = np.zeros(nstate() - 6)
    out[:3] = v0
    out[3] = len(ramps)
    for k, (V, start, ramp) in enumerate(ramps):
        out[4 + 5 * k: 9 + 5 * k] = (*V, start, ramp)
    return out


CURRENT_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.POINTER(ctypes.c_double))


def encodable(current):
    """Whether the plugin evaluates this current itself (exact Constant, Step, Pulse, or a vector)."""
    return type(as_current(current)) in BUILT_IN


class CurrentCallback:
    """A Python current called back from C for one mjData. An exception cannot cross C: the
    trampoline keeps the first one (``error``) and tells the plugin to stop asking (it returns 1;
    urvm_step_n then abandons the step and restores the state before it); ``take_current_error`` hands it
    back to the Python caller, which raises it."""

    def __init__(self, current):
        self.current = current
        self.error = None
        call = checked(current)

        def trampoline(t, out):
            try:
                v, a = call(t)
                for i in range(3):
                    out[i], out[3 + i] = v[i], a[i]
                return 0
            except BaseException as e:   # incl. KeyboardInterrupt: re-raised by the caller
                if self.error is None:
                    self.error = e
                return 1

        self.fn = CURRENT_FN(trampoline)


# d._address -> the CurrentCallback the plugin of that data calls: the module, not the caller, keeps
# it alive exactly as long as the data, so dropping set_current's return value is safe
# (tests/native/test_native_errors.py::test_native_set_current_with_its_return_value_dropped).
_CALLBACKS = {}
_FINALIZERS = {}   # d._address -> the one finalizer that forgets its callback when the data is freed


def _keep_callback(d, cb):
    a = d._address
    _CALLBACKS[a] = cb
    fin = _FINALIZERS.get(a)
    if fin is None or not fin.alive:
        _FINALIZERS[a] = weakref.finalize(d, _forget_callbacks, a)


def _forget_callbacks(address):
    _CALLBACKS.pop(address, None)
    _FINALIZERS.pop(address, None)


def set_current(m, d, current):
    """Set d's current. Constant, Step and Pulse (and vectors) are written into the plugin state
    (evaluated in C, carried by mj_copyData and rollout). Any other ``fn(t) -> (v_f, a_f)`` (or a
    Current subclass of one's own) is called back from C for this data only (not copied; slower),
    kept alive with the data; returns its CurrentCallback (None for a built-in current). An
    exception it raises stops ``step_n`` and is raised from it; after a plain ``mj_step`` /
    ``mj_forward`` call ``raise_current_error(m, d)``."""
    s = state_slice(m)
    lib = load()
    inst = instance(m)
    c = as_current(current)
    if encodable(c):
        d.plugin_state[s.start + 6:s.stop] = encode_current(c)
        lib.urvm_set_current_fn(ctypes.c_void_p(d._address), inst, None)
        _CALLBACKS.pop(d._address, None)
        return None
    cb = CurrentCallback(c)
    d.plugin_state[s.start + 6:s.stop] = 0.0
    _keep_callback(d, cb)
    lib.urvm_set_current_fn(ctypes.c_void_p(d._address), inst, ctypes.cast(cb.fn, ctypes.c_void_p))
    return cb


def take_current_error(m, d):
    """The exception the current function of d raised since the last call (None if none); clears it."""
    cb = _CALLBACKS.get(d._address)
    if cb is None:
        return None
    load().urvm_current_error(ctypes.c_void_p(d._address), instance(m), 1)
    e, cb.error = cb.error, None
    return e


def raise_current_error(m, d):
    """Raise (and clear) the exception d's current function raised in the last MuJoCo call, if any."""
    e = take_current_error(m, d)
    if e is not None:
        raise e


def state_bound():
    """The magnitude beyond which a qpos / qvel / act entry counts as diverged (urvm_step_n)."""
    return float(load().urvm_state_bound())


def set_wrench(m, d, wrench):
    """Write the external body-frame wrench [X Y Z K M N] at the vehicle CoM into d's plugin inputs."""
    w = np.asarray(wrench, dtype=float).reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ValueError(f"wrench must be 6 finite numbers [X Y Z K M N], got {np.asarray(wrench).tolist()}")
    s = state_slice(m)
    d.plugin_state[s.start:s.start + 6] = w


def get_wrench(m, d):
    s = state_slice(m)
    return d.plugin_state[s.start:s.start + 6].copy()


_CHUNK = 1 << 30   # steps per C call at most: n is a C int there
SLICE_SECONDS = 0.05   # about how long one foreign call of a long run keeps Python waiting
FIRST_SLICE = 64     # steps a run takes in one call without timing it


def slices(n, first=FIRST_SLICE):
    """Step counts summing to ``n``, for a long run made of several foreign calls: each call returns
    to Python after about ``SLICE_SECONDS`` (the rate measured on the calls before), so a signal
    (Ctrl-C: KeyboardInterrupt) is handled within a second, whatever the model's cost per step.
    Splitting changes no result: the compiled steps carry nothing from one call to the next
    (tests/plant/test_signals.py, tests/loop/test_compiled_loop.py check the bits). The caller
    may stop early (a failed step)."""
    done, size = 0, max(1, int(first))
    while done < n:
        k = min(size, n - done, _CHUNK)
        t0 = time.perf_counter()
        yield k
        dt = time.perf_counter() - t0
        done += k
        grown = size * 8                 # never more than 8x at once: the first calls may be atypical
        size = max(1, int(min(grown, k * SLICE_SECONDS / dt))) if dt > 0 else grown


def step_n(m, d, n):
    """``n`` mj_step calls in C (no Python per step), in ``slices`` so that Ctrl-C is handled. Stops
    at the first step whose accelerations or state are not finite (or beyond ``state_bound()``),
    restores the state before it, and returns the number of good steps (``n`` when all were). If
    d's current function raised during a step, that step is undone the same way and the exception
    is raised here. Only for models whose callbacks are all native."""
    n = count(n, "step_n: n (number of steps)", minimum=1)
    lib = load()
    why = ctypes.c_int(0)
    done = 0
    for chunk in slices(n):
        k = lib.urvm_step_n(ctypes.c_void_p(m._address), ctypes.c_void_p(d._address), chunk,
                            ctypes.byref(why))
        if k < 0:
            raise MemoryError("urvm_step_n: out of memory")
        done += k
        if why.value == 2:
            e = take_current_error(m, d)
            raise e if e is not None else RuntimeError(f"urvm_step_n: the current function failed at "
                                                       f"t = {d.time} s (no exception recorded)")
        if k < chunk:
            break
    return done
