"""Sensors on the Measurement: what the controller sees of the true state.

Seven channels, each a slice of the flat truth vector [eta 6, nu 6, q n, qd n, omega h]:
``position`` (eta x y z), ``attitude`` (eta phi theta psi), ``linear_velocity`` (nu u v w),
``angular_velocity`` (nu p q r), ``joint_positions`` (q), ``joint_rates`` (qd) and
``propeller_rates`` (Omega). Each channel has (``Channel``):

  sigma    white-noise standard deviation per component (SI units of the channel), 0 = none
  bias     a constant offset per component, 0 = none
  quantum  quantisation step: y -> quantum * floor(y / quantum + 1/2), 0 = none
  rate     sample rate (Hz) with a zero-order hold between samples (e.g. a DVL at 5-10 Hz, an IMU
           at 100+ Hz); None = a new sample at every controller update
  latency  delay in controller updates: the controller sees the channel's reading of ``latency``
           updates ago (the first reading until that many updates have passed)

The sensors are applied only at controller updates (``SensedKeeper`` asks the keeper's zero-order
hold, ``StationKeeper.due``), so latency counts control periods. One sample of a channel is
``quantise(x + bias + sigma * n)`` with n ~ N(0, 1); the default (no channel given) is the thesis'
perfect measurement, bit for bit.

The noise is counter based, so that a C port gives the same bits (``urvm_mj/native/src/
urvm_sensors.c``, tested bit for bit): the uniforms are splitmix64 of (seed, channel, component,
sample index), the normal is Box-Muller on two of them with Python's ``math`` log/sqrt/cos, which
call the C library as the C port does. Each component's sequence depends only on its own sample
count, never on the other channels or on timing.
"""
import ctypes
import math
import numbers
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..native import NativeUnavailable, load
from .measurement import Measurement

CHANNELS = ("position", "attitude", "linear_velocity", "angular_velocity", "joint_positions", "joint_rates",
            "propeller_rates")
PACK_VERSION = 1
MAX_LATENCY = 10000

_M64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_TWO_PI = 2.0 * math.pi
_EPS53 = 2.0 ** -53


def _mix(z):
    """The splitmix64 finaliser (Steele, Lea and Flood 2014) of a 64-bit integer."""
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
    return z ^ (z >> 31)


def stream_key(seed, channel, component):
    """The 64-bit key of one component's noise sequence."""
    return _mix((seed + _GOLDEN * (((channel << 20) | component) + 1)) & _M64)


def uniforms(key, k):
    """The k-th pair (u1 in (0, 1], u2 in [0, 1)) of the sequence ``key``, 53 bits each."""
    a = _mix((key + _GOLDEN * (2 * k + 1)) & _M64)
    b = _mix((key + _GOLDEN * (2 * k + 2)) & _M64)
    return ((a >> 11) + 1) * _EPS53, (b >> 11) * _EPS53


def normal(key, k):
    """The k-th standard normal of the sequence ``key``: Box-Muller on ``uniforms(key, k)``."""
    u1, u2 = uniforms(key, k)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


def _floor(x):
    """C's floor: an infinite x (a quotient that overflowed: a quantum tiny for the value, a sample
    period tiny for the time) stays infinite, as in the C port, where ``math.floor`` would raise
    OverflowError; a non-finite sample is then refused naming its Measurement field, on both loops."""
    return math.floor(x) if math.isfinite(x) else x


def _numbers(x, size, where, lo=None):
    """``x`` (a real number or ``size`` of them) as a tuple of ``size`` finite floats >= lo; anything
    else (strings, complex, bools, objects, ints beyond float range) refused naming ``where``."""
    a = None
    if not isinstance(x, (str, bytes, dict)):
        try:
            a = np.asarray(x)
        except (TypeError, ValueError, OverflowError):
            pass
    if a is None or a.dtype.kind not in "iuf" or a.ndim > 1 or (a.ndim == 1 and a.size != size):
        raise ValueError(f"{where}: need a number or {size} numbers, got {x!r}")
    a = np.broadcast_to(a.astype(float), (size,))
    if not np.all(np.isfinite(a)) or (lo is not None and np.any(a < lo)):
        raise ValueError(f"{where}: need finite numbers{'' if lo is None else f' >= {lo:g}'}, got {x!r}")
    return tuple(float(v) for v in a)


def _period(rate, where):
    """The sample period 1 / rate (s) of a rate in Hz (0.0 for None: every update); refused naming
    ``where`` unless the rate is a positive real number whose period is finite."""
    if rate is None:
        return 0.0
    r = float("nan")
    if not isinstance(rate, (bool, np.bool_)) and isinstance(rate, numbers.Real):
        try:
            r = float(rate)
        except OverflowError:       # an int beyond float range
            pass
    if not (math.isfinite(r) and r > 0 and math.isfinite(1.0 / r)):
        raise ValueError(f"{where}: need a positive sample rate in Hz (with a finite period 1 / rate) or "
                         f"None, got {rate!r}")
    return 1.0 / r


@dataclass(frozen=True)
class Channel:
    """One sensor channel (see the module docstring); numbers or per-component sequences."""
    sigma: object = 0.0
    bias: object = 0.0
    quantum: object = 0.0
    rate: Optional[float] = None
    latency: int = 0


class Sensors:
    """Sensors(n_joints, n_thrusters, seed=0, position=Channel(...), ...): ``apply(t, truth)``.

    A channel may be given as a ``Channel`` or a dict of its fields. The object is mutable (the held
    samples, the latency queue, the sample counters); ``reset()`` returns it to its state at
    construction, so that a run replays bit for bit.
    """

    def __init__(self, n_joints, n_thrusters, *, seed=0, **channels):
        for name, v in (("n_joints", n_joints), ("n_thrusters", n_thrusters)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v < 1 << 16:
                raise ValueError(f"Sensors: {name} must be an integer in [0, 65535], got {v!r}")
        unknown = sorted(set(channels) - set(CHANNELS))
        if unknown:
            raise ValueError(f"Sensors: unknown channel(s) {unknown}; channels: {', '.join(CHANNELS)}")
        self.n_joints, self.n_thrusters, self.seed = int(n_joints), int(n_thrusters), seed
        n, h = self.n_joints, self.n_thrusters
        sizes = (3, 3, 3, 3, n, n, h)
        self.size = 12 + 2 * n + h
        self.slices, self.channels = {}, {}
        start = 0
        for name, size in zip(CHANNELS, sizes):
            self.slices[name] = slice(start, start + size)
            start += size
            self.channels[name] = self._channel(name, channels.get(name), size)
        self.perfect = all(c["perfect"] for c in self.channels.values())
        self._native = None
        self.reseed(self.seed)

    def reseed(self, seed):
        """The same sensors with another noise seed (e.g. a scenario's), reset to the start."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= _M64:
            raise ValueError(f"Sensors: seed must be an integer in [0, 2**64), got {seed!r}")
        self.seed = int(seed)
        self._keys = {name: tuple(stream_key(self.seed, ci, j) for j in range(self.slices[name].stop
                                                                                - self.slices[name].start))
                      for ci, name in enumerate(CHANNELS)}
        self._native = None        # the C twin holds the old seed: rebuilt on demand
        self.reset()

    @staticmethod
    def _channel(name, spec, size):
        where = f"Sensors: {name}"
        if spec is None:
            spec = Channel()
        elif isinstance(spec, dict):
            bad = sorted(set(spec) - {"sigma", "bias", "quantum", "rate", "latency"})
            if bad:
                raise ValueError(f"{where}: unknown field(s) {bad}; fields: sigma, bias, quantum, rate, "
                                 f"latency")
            spec = Channel(**spec)
        elif not isinstance(spec, Channel):
            raise ValueError(f"{where}: need a Channel or a dict of its fields, got {spec!r}")
        period = _period(spec.rate, f"{where}.rate")
        lat = spec.latency
        if isinstance(lat, bool) or not isinstance(lat, (int, np.integer)) or not 0 <= lat <= MAX_LATENCY:
            raise ValueError(f"{where}.latency: need an integer count of control periods in "
                             f"[0, {MAX_LATENCY}], got {lat!r}")
        c = {"sigma": _numbers(spec.sigma, size, f"{where}.sigma", lo=0.0),
             "bias": _numbers(spec.bias, size, f"{where}.bias"),
             "quantum": _numbers(spec.quantum, size, f"{where}.quantum", lo=0.0),
             "period": period, "latency": int(lat)}
        c["perfect"] = (not any(c["sigma"]) and not any(c["bias"]) and not any(c["quantum"])
                        and c["period"] == 0.0 and c["latency"] == 0)
        return c

    @classmethod
    def for_description(cls, desc, **kw):
        """Sensors sized for a urvm_mj.model.URVM (its joints and thrusters)."""
        return cls(desc.n_joints, desc.n_thrusters, **kw)

    @property
    def compiled(self):
        """The C twin for the compiled loop: (address of ``urvm_sensors_apply``, handle), or None when
        the native library is not built. One twin per Sensors, kept alive with it; ``reset()`` resets
        it too. The run goes on where the last one, on either loop, left it: the twin gets the Python
        state here if ``apply`` ran last, and ``apply`` takes the twin's back if the compiled loop did
        (so a run continued on the other backend senses the same numbers)."""
        if self._native is None:
            try:
                self._native = NativeSensors(self)
            except (NativeUnavailable, AttributeError):     # not built, or built without the sensors
                return None
        if self._live == "python":
            self._native.set_state(self._state())
        self._live = "c"
        return self._native.entry

    def raise_compiled(self, t, truth):
        """Raise what ``apply`` raises where the C twin refused truth at time t (the compiled loop's
        sensors failure), from the twin's own last update time: the Python loop's error."""
        t_last = self._native.last_time() if self._native is not None else None
        self._checked(t, truth, t_last)
        raise RuntimeError(f"Sensors: the compiled sensors failed at t = {t} s where the Python ones do not")

    def reset(self):
        if self._native is not None:
            self._native.reset()
        self._live = None          # which twin ran last ("python", "c"): the other is behind it
        self._t_last = None
        self._calls = 0
        self._ch = {name: {"t0": None, "k": 0, "count": 0, "held": None, "queue": None}
                    for name in CHANNELS}

    def _state(self):
        """The mutable state as ``urvm_sensors_get_state`` lays it out: [has_t, t_last, calls, per
        channel (has_t0, has_held, t0, k, count), held (size), the latency queues]."""
        head = [float(self._t_last is not None), self._t_last or 0.0, float(self._calls)]
        held, queues = np.zeros(self.size), []
        for name in CHANNELS:
            st, sl, L = self._ch[name], self.slices[name], self.channels[name]["latency"]
            head += [float(st["t0"] is not None), float(st["held"] is not None), st["t0"] or 0.0,
                     float(st["k"]), float(st["count"])]
            if st["held"] is not None:
                held[sl] = st["held"]
            if L > 0:
                rows = st["queue"] or [np.zeros(sl.stop - sl.start)] * (L + 1)
                queues += [np.concatenate(rows)]
        return np.concatenate([np.array(head), held, *queues])

    def _load(self, state):
        """The Python twin set to a state of ``_state``'s layout (the C twin's)."""
        self._t_last = float(state[1]) if state[0] else None
        self._calls = int(state[2])
        held, q = state[3 + 5 * len(CHANNELS):], 3 + 5 * len(CHANNELS) + self.size
        for c, name in enumerate(CHANNELS):
            has_t0, has_held, t0, k, count = state[3 + 5 * c:8 + 5 * c].tolist()
            sl, L, st = self.slices[name], self.channels[name]["latency"], self._ch[name]
            size = sl.stop - sl.start
            st.update(t0=t0 if has_t0 else None, k=k, count=int(count),
                      held=held[sl].copy() if has_held else None, queue=None)
            if L > 0:
                if has_held:
                    st["queue"] = [state[q + r * size:q + (r + 1) * size].copy() for r in range(L + 1)]
                q += (L + 1) * size

    def _take_over(self):
        """Before the Python twin runs: the C twin's state, if the compiled loop ran last."""
        if self._live == "c":
            self._load(self._native.state())
        self._live = "python"

    # -- one controller update ------------------------------------------------------------------
    def _checked(self, t, truth, t_last):
        """(t, truth) as floats, or the ValueError ``apply`` raises for them after an update at t_last
        (None: none yet)."""
        x = np.asarray(truth, dtype=float)
        if x.shape != (self.size,):
            raise ValueError(f"Sensors.apply: truth must be [eta 6, nu 6, q {self.n_joints}, qd "
                             f"{self.n_joints}, omega {self.n_thrusters}] = {self.size} numbers, got shape "
                             f"{x.shape}")
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"Sensors.apply: t = {t} is not finite")
        if t_last is not None and t < t_last:
            raise ValueError(f"Sensors.apply: time went backwards ({t_last} -> {t}); call reset()")
        return t, x

    def apply(self, t, truth):
        """The measured vector (float64, same layout as ``truth``) at a controller update at time t."""
        self._take_over()
        t, x = self._checked(t, truth, self._t_last)
        self._t_last = t
        if self.perfect:
            return x.copy()
        out = np.empty(self.size)
        i = self._calls
        for name in CHANNELS:
            c, st, sl = self.channels[name], self._ch[name], self.slices[name]
            if c["perfect"]:
                out[sl] = x[sl]
                continue
            p = c["period"]
            if st["held"] is None or p == 0.0 or t >= st["t0"] + st["k"] * p - 1e-9 * p:
                if st["t0"] is None:
                    st["t0"] = t
                st["held"] = self._sample(c, self._keys[name], x[sl], st["count"])
                st["count"] += 1
                if p != 0.0:
                    st["k"] = _floor((t - st["t0"]) / p + 1e-9) + 1
            L = c["latency"]
            if L == 0:
                out[sl] = st["held"]
                continue
            if st["queue"] is None:
                st["queue"] = [st["held"]] * (L + 1)
            q = st["queue"]
            q[i % (L + 1)] = st["held"]
            out[sl] = q[(i + 1) % (L + 1)]
        self._calls = i + 1
        return out

    @staticmethod
    def _sample(c, keys, x, count):
        """quantise(x + bias + sigma n), each step only where it is non-zero (so that a zero step leaves
        the bits of x, -0.0 included)."""
        y = x.tolist()
        for j, (s, b, qu) in enumerate(zip(c["sigma"], c["bias"], c["quantum"])):
            v = y[j]
            if b != 0.0:
                v = v + b
            if s != 0.0:
                v = v + s * normal(keys[j], count)
            if qu != 0.0:
                v = _floor(v / qu + 0.5) * qu
            y[j] = v
        return np.array(y)

    # -- the Measurement door --------------------------------------------------------------------
    def truth(self, m):
        """The flat truth vector of a Measurement."""
        return np.concatenate((m.eta, m.nu, m.q, m.qd, m.omega))

    def measure(self, m):
        """The Measurement the controller sees: ``apply`` at m.t on (eta, nu, q, qd, omega); the pilot's
        torques and the current (the scenario's knowledge, not a sensor) pass unchanged."""
        y = self.apply(m.t, self.truth(m))
        s = self.slices
        return Measurement(t=m.t, eta=y[:6], nu=y[6:12], q=y[s["joint_positions"]], qd=y[s["joint_rates"]],
                           tau=m.tau, omega=y[s["propeller_rates"]], current=m.current)

    # -- the C port ----------------------------------------------------------------------------
    def pack(self):
        """The flat float64 buffer ``urvm_sensors_new`` reads: [version, n, h, seed low 32 bits, seed high
        32 bits, then per channel (period s, latency), then per component (sigma, bias, quantum)]."""
        head = [float(PACK_VERSION), float(self.n_joints), float(self.n_thrusters),
                float(self.seed & 0xFFFFFFFF), float(self.seed >> 32)]
        for name in CHANNELS:
            head += [self.channels[name]["period"], float(self.channels[name]["latency"])]
        for name in CHANNELS:
            c = self.channels[name]
            for s, b, q in zip(c["sigma"], c["bias"], c["quantum"]):
                head += [s, b, q]
        return np.array(head, dtype=float)

    def __getstate__(self):     # picklable (process pools, Ray): the C twin is rebuilt on demand
        self._take_over()          # the state a copy carries is the Python twin's
        state = self.__dict__.copy()
        state["_native"] = None
        return state

    def __repr__(self):
        used = {k: {f: v for f, v in c.items() if f != "perfect"} for k, c in self.channels.items()
                if not c["perfect"]}
        return f"Sensors({self.n_joints}, {self.n_thrusters}, seed={self.seed}, {used or 'perfect'})"


class SensedKeeper:
    """A station keeper that sees the plant through ``sensors``: at each call where the keeper's
    zero-order hold will recompute (``keeper.due(t)``), the Measurement goes through the sensors
    first; between updates the keeper holds its voltages and the sensors are not sampled. So the
    sensors' latency counts control periods, as the compiled loop's does."""

    def __init__(self, keeper, sensors):
        self.keeper, self.sensors = keeper, sensors

    def reset(self):
        self.keeper.reset()
        self.sensors.reset()

    @property
    def last(self):
        return self.keeper.last

    @property
    def period(self):
        return self.keeper.period

    def __call__(self, m):
        if self.keeper.due(m.t):
            m = self.sensors.measure(m)
        return self.keeper(m)


class NativeSensors:
    """The C port (urvm_sensors.c) of a Sensors, through ctypes; the same ``reset``/``apply``."""

    def __init__(self, sensors):
        self.lib = load()
        _signatures(self.lib)
        self.size = sensors.size
        buf = np.ascontiguousarray(sensors.pack())
        self.handle = self.lib.urvm_sensors_new(buf.ctypes.data, buf.size)
        if not self.handle:
            raise ValueError(f"urvm_sensors_new refused the packed sensors {buf.tolist()}")
        self._free = self.lib.urvm_sensors_free
        self.entry = (ctypes.cast(self.lib.urvm_sensors_apply, ctypes.c_void_p).value, self.handle)

    def __del__(self):
        h, self.handle = getattr(self, "handle", None), None
        if h:
            self._free(h)

    def reset(self):
        self.lib.urvm_sensors_reset(self.handle)

    def state(self):
        """The C state (``Sensors._state``'s layout)."""
        out = np.zeros(self.lib.urvm_sensors_state_size(self.handle))
        self.lib.urvm_sensors_get_state(self.handle, out.ctypes.data)
        return out

    def set_state(self, state):
        st = np.ascontiguousarray(state, dtype=float)
        if st.size != self.lib.urvm_sensors_state_size(self.handle):
            raise ValueError(f"NativeSensors.set_state: {st.size} numbers, the sensors' state has "
                             f"{self.lib.urvm_sensors_state_size(self.handle)}")
        self.lib.urvm_sensors_set_state(self.handle, st.ctypes.data)

    def last_time(self):
        """The time of the last update, None before the first (since construction or reset)."""
        t = ctypes.c_double(0.0)
        return t.value if self.lib.urvm_sensors_last_time(self.handle, ctypes.byref(t)) else None

    def apply(self, t, truth):
        x = np.ascontiguousarray(truth, dtype=float)
        out = np.empty(self.size)
        rc = self.lib.urvm_sensors_apply(self.handle, float(t), x.ctypes.data, out.ctypes.data, x.size)
        if rc:
            raise ValueError(f"urvm_sensors_apply failed: {_ERRORS.get(rc, rc)} (t = {t}, {x.size} numbers, "
                             f"expected {self.size})")
        return out


_ERRORS = {1: "wrong truth size", 2: "time went backwards (call reset())", 3: "t is not finite"}


def _signatures(lib):
    P, I, D = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    lib.urvm_sensors_new.restype, lib.urvm_sensors_new.argtypes = P, (P, I)
    lib.urvm_sensors_free.restype, lib.urvm_sensors_free.argtypes = None, (P,)
    lib.urvm_sensors_reset.restype, lib.urvm_sensors_reset.argtypes = None, (P,)
    lib.urvm_sensors_apply.restype, lib.urvm_sensors_apply.argtypes = I, (P, D, P, P, I)
    lib.urvm_sensors_last_time.restype, lib.urvm_sensors_last_time.argtypes = I, (P, P)
    lib.urvm_sensors_state_size.restype, lib.urvm_sensors_state_size.argtypes = I, (P,)
    lib.urvm_sensors_get_state.restype, lib.urvm_sensors_get_state.argtypes = None, (P, P)
    lib.urvm_sensors_set_state.restype, lib.urvm_sensors_set_state.argtypes = None, (P, P)
