"""The ``urvm.hydro`` MuJoCo engine plugin: the hydrodynamic layer and Healey thrusters in C.

``src/urvm_hydro.c`` is the C twin of ``urvm_mj/plant/layer.py`` (the readable reference and the
oracle of the tests). It is built by ``pip install`` against the ``mujoco`` wheel it runs with and
configured from the same ``urvm:`` annotations of the compiled model: there is no second source of
parameters. Any MuJoCo program can use it:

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
"""
import ctypes
import glob
import os
import threading

import mujoco
import numpy as np

PLUGIN_NAME = "urvm.hydro"
INSTANCE_NAME = "urvm"
FLAGS = ("added_mass", "drag", "buoyancy", "thrusters")

_DIR = os.path.dirname(os.path.abspath(__file__))
_lock = threading.Lock()
_state = {"lib": None, "error": None, "loaded": False}


class NativeUnavailable(RuntimeError):
    """The native plugin is not built, or was built against another MuJoCo."""


def library_path():
    """Path of the built plugin library, or None when it was not built."""
    hits = sorted(glob.glob(os.path.join(_DIR, "_urvm_hydro*.so")) + glob.glob(os.path.join(_DIR, "_urvm_hydro*.dylib"))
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
        import re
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
    lib.urvm_step_n.argtypes = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int)
    lib.urvm_set_current_fn.restype = ctypes.c_int
    lib.urvm_set_current_fn.argtypes = (ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p)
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
    from ..hydro import CYLINDER_GAUSS_POINTS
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
    from ..hydro.current import Constant, Pulse, Step, as_current
    c = as_current(current)
    ramps = []
    v0 = np.zeros(3)
    if isinstance(c, Constant):
        v0 = np.array(c.velocity)
    elif isinstance(c, Pulse):
        v = np.array(c.velocity)
        ramps = [(v, c.start, c.ramp), (-v, c.start + c.duration - c.ramp, c.ramp)]
    elif isinstance(c, Step):
        ramps = [(np.array(c.velocity), c.start, c.ramp)]
    else:
        raise ValueError(f"the native backend evaluates currents in C and knows Constant, Step and Pulse "
                         f"(urvm_mj.hydro); got {c!r}. Express it with those, or use Plant(backend='python')")
    if len(ramps) > max_ramps():
        raise ValueError(f"current needs {len(ramps)} ramps, the plugin holds {max_ramps()}")
    out = np.zeros(nstate() - 6)
    out[:3] = v0
    out[3] = len(ramps)
    for k, (V, start, ramp) in enumerate(ramps):
        out[4 + 5 * k: 9 + 5 * k] = (*V, start, ramp)
    return out


CURRENT_FN = ctypes.CFUNCTYPE(None, ctypes.c_double, ctypes.POINTER(ctypes.c_double))


def encodable(current):
    """Whether the plugin evaluates this current itself (Constant, Step, Pulse or a vector)."""
    from ..hydro.current import Constant, Pulse, Step, as_current
    return isinstance(as_current(current), (Constant, Step, Pulse))


def set_current(m, d, current):
    """Set d's current. Constant, Step and Pulse (and vectors) are written into the plugin state
    (evaluated in C, carried by mj_copyData and rollout). Any other ``fn(t) -> (v_f, a_f)`` is called
    back from C for this data only (not thread-safe, not copied; slower): returns the ctypes
    callback, which the caller must keep alive while the data uses it."""
    from ..hydro.current import as_current
    s = state_slice(m)
    lib = load()
    if encodable(current):
        d.plugin_state[s.start + 6:s.stop] = encode_current(current)
        lib.urvm_set_current_fn(ctypes.c_void_p(d._address), instance(m), None)
        return None
    c = as_current(current)

    def trampoline(t, out):
        try:
            v, a = c(t)
            for i in range(3):
                out[i], out[3 + i] = float(v[i]), float(a[i])
        except Exception:   # an exception cannot cross C: make the step non-finite instead
            for i in range(6):
                out[i] = float("nan")
            raise

    fn = CURRENT_FN(trampoline)
    d.plugin_state[s.start + 6:s.stop] = 0.0
    lib.urvm_set_current_fn(ctypes.c_void_p(d._address), instance(m), ctypes.cast(fn, ctypes.c_void_p))
    return fn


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


def step_n(m, d, n):
    """``n`` mj_step calls in C (no Python per step). Stops at the first step whose accelerations
    or state are not finite, restores the last finite time/qpos/qvel/act, and returns the number of
    good steps (``n`` when all were). Only for models whose callbacks are all native."""
    k = load().urvm_step_n(ctypes.c_void_p(m._address), ctypes.c_void_p(d._address), int(n))
    if k < 0:
        raise MemoryError("urvm_step_n: out of memory")
    return k
