"""Sensors on the Measurement (issue 12, item 2): what the controller sees of the true state.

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
from dataclasses import dataclass
from typing import Optional

import numpy as np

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


def _numbers(x, size, where, lo=None):
    """``x`` (a number or ``size`` numbers) as a tuple of ``size`` finite floats >= lo."""
    a = np.asarray(x, dtype=float) if not isinstance(x, str) else None
    if a is None or a.ndim > 1 or (a.ndim == 1 and a.size != size):
        raise ValueError(f"{where}: need a number or {size} numbers, got {x!r}")
    a = np.broadcast_to(a, (size,))
    if not np.all(np.isfinite(a)) or (lo is not None and np.any(a < lo)):
        raise ValueError(f"{where}: need finite numbers{'' if lo is None else f' >= {lo:g}'}, got {x!r}")
    return tuple(float(v) for v in a)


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
        rate = spec.rate
        if rate is not None:
            if isinstance(rate, bool) or not isinstance(rate, (int, float, np.number)) \
                    or not math.isfinite(rate) or rate <= 0:
                raise ValueError(f"{where}.rate: need a positive sample rate in Hz or None, got {rate!r}")
        lat = spec.latency
        if isinstance(lat, bool) or not isinstance(lat, (int, np.integer)) or not 0 <= lat <= MAX_LATENCY:
            raise ValueError(f"{where}.latency: need an integer count of control periods in "
                             f"[0, {MAX_LATENCY}], got {lat!r}")
        c = {"sigma": _numbers(spec.sigma, size, f"{where}.sigma", lo=0.0),
             "bias": _numbers(spec.bias, size, f"{where}.bias"),
             "quantum": _numbers(spec.quantum, size, f"{where}.quantum", lo=0.0),
             "period": 0.0 if rate is None else 1.0 / float(rate), "latency": int(lat)}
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
        it too, so a run that starts with ``reset()`` starts both from the beginning."""
        if self._native is None:
            from ..native import NativeUnavailable
            try:
                self._native = NativeSensors(self)
            except (NativeUnavailable, AttributeError):     # not built, or built without the sensors
                return None
        return self._native.entry

    def reset(self):
        if self._native is not None:
            self._native.reset()
        self._t_last = None
        self._calls = 0
        self._ch = {name: {"t0": None, "k": 0, "count": 0, "held": None, "queue": None}
                    for name in CHANNELS}

    # -- one controller update ------------------------------------------------------------------
    def apply(self, t, truth):
        """The measured vector (float64, same layout as ``truth``) at a controller update at time t."""
        x = np.asarray(truth, dtype=float)
        if x.shape != (self.size,):
            raise ValueError(f"Sensors.apply: truth must be [eta 6, nu 6, q {self.n_joints}, qd "
                             f"{self.n_joints}, omega {self.n_thrusters}] = {self.size} numbers, got shape "
                             f"{x.shape}")
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"Sensors.apply: t = {t} is not finite")
        if self._t_last is not None and t < self._t_last:
            raise ValueError(f"Sensors.apply: time went backwards ({self._t_last} -> {t}); call reset()")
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
                    st["k"] = math.floor((t - st["t0"]) / p + 1e-9) + 1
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
                v = math.floor(v / qu + 0.5) * qu
            y[j] = v
        return np.array(y)

    # -- the Measurement door --------------------------------------------------------------------
    def truth(self, m):
        """The flat truth vector of a Measurement."""
        return np.concatenate((m.eta, m.nu, m.q, m.qd, m.omega))

    def measure(self, m):
        """The Measurement the controller sees: ``apply`` at m.t on (eta, nu, q, qd, omega); the pilot's
        torques and the current (the scenario's knowledge, not a sensor) pass unchanged."""
        from .measurement import Measurement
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
        from ..native import load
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
