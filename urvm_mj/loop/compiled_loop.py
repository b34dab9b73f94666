"""ctypes side of ``urvm_mj/native/src/urvm_loop.c``: one ``UrvmLoop`` record per run, its buffers
owned here (numpy arrays kept alive by the ``NativeLoop`` object), stepped in chunks with the GIL
released (ctypes releases it around every foreign call), so threads run loops side by side.

Threads: a ``NativeLoop`` steps its Plant's MjData and drives a compiled controller it does not
own; running it holds the loop, the Plant and the controller for that thread (``ConcurrentUse``,
naming which, for a second thread at the same time: ``urvm_mj.plant.threads``). A ``Batch`` holds all
of its loops' the same way. Signals: ``NativeLoop.run`` and ``Batch.run`` split a long run into
foreign calls of about ``urvm_mj.native.SLICE_SECONDS`` each (bit for bit the same run: the C loop
carries its whole state in its record), so Ctrl-C takes effect within a second. Copies: a loop or a
batch is a view of its Plant's MjData and a controller's C block: neither copies nor pickles
(``TypeError`` naming it); copy the Plant (and controller) and build a new loop, as the env's
physics does lazily.
"""
import ctypes

import numpy as np

from .. import native
from ..native import layouts
from ..plant.threads import AllOf, Claim, OneThread
from ..scenarios import PiecewiseTorque, SinusoidTorque

ABI = 2
PILOT_ZERO, PILOT_TABLE, PILOT_PIECEWISE, PILOT_SINUSOID = range(4)
VOLT_HELD, VOLT_KEEPER, VOLT_WRENCH, VOLT_THRUST = range(4)
(WHY_OK, WHY_DIVERGED, WHY_CURRENT, WHY_CONTROLLER, WHY_VOLTAGE, WHY_MEMORY, WHY_SENSORS,
 WHY_MEASUREMENT) = range(8)
MAX_JOINTS = 64          # the C loop's torque scratch

_P, _I, _D, _LL = ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_longlong
CONTROLLER = "compiled controller (of a StationKeeper, CentralizedSMC or loop.Drive) driven by a loop"


def _no_copies(what):
    raise TypeError(f"{what} cannot be copied or pickled: it is a view of its Plant's MjData and of a "
                    f"compiled controller's C block. Copy the Plant (and the controller) and build a new "
                    f"loop over the copy (urvm_mj.env's physics does that by itself)")


def loop_struct():
    """The ctypes class of ``UrvmLoop``, built from urvm_loop.c's layout table (urvm_mj.native.layouts):
    its fields are where the C compiler put them, whatever their order in the C struct."""
    return layouts.structure("loop")


def library():
    """The native library with the loop symbols (raises urvm_mj.native.NativeUnavailable)."""
    loop_t = loop_struct()
    expected = {"urvm_loop_abi": ABI, "urvm_loop_struct_size": ctypes.sizeof(loop_t)}
    return native.bind("loop", "closed loop", expected,
                {"run": (_I, (ctypes.POINTER(loop_t), _LL, _I)),
                 "run_batch": (_I, (ctypes.POINTER(ctypes.POINTER(loop_t)), _I, _LL, _P, _I, _P, _I, _P,
                                    _I, _P, _P))})


def _ints(x):
    return np.ascontiguousarray(x, dtype=np.intc)


def _doubles(x):
    return np.ascontiguousarray(x, dtype=float)


def pilot_buffer(tau, n, times):
    """(kind, rows, buffer) of the pilot's torque profile for the C loop: the built-in families as
    their parameters, a constant as one row, any other callable sampled at ``times`` (the plant's step
    times, a table row per step). ``times`` is called only for a callable: fn() -> array."""
    if tau is None:
        return PILOT_ZERO, 0, np.zeros(1)
    if type(tau) is PiecewiseTorque:
        taus = np.asarray(tau.taus, dtype=float)
        if taus.shape[1] != n:
            raise ValueError(f"the pilot's PiecewiseTorque has {taus.shape[1]} torques per break, the plant "
                             f"has {n} joints")
        breaks = np.asarray(tau.breaks, dtype=float)
        return PILOT_PIECEWISE, 0, _doubles(np.concatenate(((breaks.size,), breaks, taus.ravel())))
    if type(tau) is SinusoidTorque:
        a = np.asarray(tau.amplitude, dtype=float)
        parts = [a, np.asarray(tau.frequency, dtype=float),
                 np.zeros_like(a) if tau.phase is None else np.asarray(tau.phase, dtype=float),
                 np.zeros_like(a) if tau.offset is None else np.asarray(tau.offset, dtype=float)]
        try:
            parts = [np.broadcast_to(p, (n,)) for p in parts]
        except ValueError:
            raise ValueError(f"the pilot's SinusoidTorque has {a.size} amplitudes, the plant has {n} "
                             f"joints") from None
        return PILOT_SINUSOID, 0, _doubles(np.concatenate(parts))
    if not callable(tau):
        row = np.asarray(tau, dtype=float).reshape(-1)
        if row.size != n:
            raise ValueError(f"tau (joint torques, N m) must have {n} entries, got {row.size}")
        return PILOT_TABLE, 1, _doubles(row)
    t = times()
    table = np.empty((t.size, n))
    for i, ti in enumerate(t):
        table[i] = tau(float(ti))
    return PILOT_TABLE, t.size, _doubles(table)


class NativeLoop:
    """One C loop over a Plant's (model, data): inputs, buffers and the controller handle."""

    def __init__(self, plant, *, n_total, record_every, pilot, volt_kind=VOLT_HELD, ctl=None, ndiag=0,
                 cmd=None, volts=None, hold=1, with_u0=True, current_known=False, sensors=None, tv=False):
        self.lib = library()
        n, h = plant.n_joints, plant.n_thrusters
        if n > MAX_JOINTS:
            raise ValueError(f"the compiled loop takes at most {MAX_JOINTS} joints, the plant has {n}")
        m, d = plant.model, plant.data
        self.plant = plant
        self.keep = []                 # every buffer the C record points into
        L = loop_struct()()
        L.m, L.d = m._address, d._address
        L.n, L.h, L.free_base = n, h, int(plant.floating)
        L.record_every = int(record_every)
        L.q_adr, L.v_adr = self._ptr(_ints(plant.qpos_adr)), self._ptr(_ints(plant.dof_adr))
        L.thr_act = self._ptr(_ints(plant.thruster_actuator_ids))
        L.thr_adr = self._ptr(_ints(plant.thruster_act_adr))
        L.pilot_kind, L.pilot_rows, pbuf = pilot
        L.pilot = self._ptr(pbuf)
        self.pilot_array = pbuf
        L.volt_kind, L.hold = volt_kind, int(hold)
        L.with_u0, L.current_known = int(with_u0), int(current_known)
        L.ctl = ctl.value if ctl is not None else None
        self.cmd = None
        if volt_kind in (VOLT_WRENCH, VOLT_THRUST):     # the demand, editable between runs (env actions)
            self.cmd = _doubles(np.zeros(6 if volt_kind == VOLT_WRENCH else h) if cmd is None else cmd).copy()
            L.cmd = self._ptr(self.cmd)
        self.volts = _doubles(np.zeros(h) if volts is None else np.array(volts, dtype=float).reshape(h))
        L.volts = self._ptr(self.volts)
        if sensors is not None:
            fn, handle = sensors
            L.sense, L.sensors = fn, handle
        nrec = 0 if record_every <= 0 else n_total // record_every + 2
        width = 1 + m.nq + m.nv + m.na
        self.rec_state = np.zeros((nrec, width))
        self.rec_input = np.zeros((nrec, n + h))
        self.rec_diag = np.zeros((nrec, ndiag)) if ndiag else None
        L.rec_state, L.rec_input = self._ptr(self.rec_state), self._ptr(self.rec_input)
        L.rec_diag = self._ptr(self.rec_diag) if ndiag else None
        L.ndiag, L.rec_cap, L.nrec = int(ndiag), nrec, 0
        self.tv = np.zeros(6)
        self.last_wrench = np.zeros(6)
        L.tv = self._ptr(self.tv) if tv else None
        L.last_wrench = self._ptr(self.last_wrench)
        L.k, L.n_total = 0, int(n_total)
        insize = 13 + 3 * n + h + 7
        self.work = np.zeros(1 + m.nq + 2 * m.nv + m.na + 2 * (insize + 12 + 2 * n + h))
        L.work = self._ptr(self.work)
        self.tau_out = np.zeros(max(n, 1))
        L.tau_out = self._ptr(self.tau_out)
        L.forward_after = 0
        self.L = L
        self._ref = ctypes.byref(L)
        self._guard = OneThread("loop.compiled_loop.NativeLoop")
        self._hold = AllOf((self._guard, plant.guard, Claim(L.ctl, CONTROLLER)))

    def __reduce_ex__(self, protocol):
        _no_copies("loop.compiled_loop.NativeLoop")

    def _ptr(self, a):
        self.keep.append(a)
        return a.ctypes.data

    @property
    def k(self):
        return int(self.L.k)

    @property
    def n_recorded(self):
        return int(self.L.nrec)

    @property
    def forward_after(self):
        """Whether each good run ends with mj_forward at the final state (dm_control's legacy_step)."""
        return bool(self.L.forward_after)

    @forward_after.setter
    def forward_after(self, on):
        self.L.forward_after = int(bool(on))

    def run(self, k_end, wrench_offset=0):
        """Step up to index k_end (exclusive); returns WHY_* (WHY_OK when it got there). A long run
        is several foreign calls (``urvm_mj.native.slices``), the final forward in the last one."""
        k_end, woff = int(k_end), int(wrench_offset)
        L, run = self.L, self.lib.urvm_loop_run
        with self._hold:
            if k_end - L.k <= native.FIRST_SLICE:
                return run(self._ref, k_end, woff)
            forward = L.forward_after
            try:
                L.forward_after = 0
                for n in native.slices(k_end - L.k):
                    if L.k + n == k_end:
                        L.forward_after = forward
                    why = run(self._ref, L.k + n, woff)
                    if why:
                        return why
            finally:
                L.forward_after = forward
            return WHY_OK


def run_batch(loops, nstep, threads=1):
    """Step every loop of ``loops`` by ``nstep`` in one foreign call (GIL released), split over
    ``threads`` threads of the C pool (urvm_pool.c): a list of WHY_*."""
    return Batch(loops).run(nstep, threads).tolist()


class Batch:
    """A fixed list of loops stepped together (``urvm_loop_run_batch``): the pointer array and the
    result buffer made once, for a batched env's every step. ``run(nstep, threads, inputs, obs, refs,
    params)``: ``inputs`` (count x width) are written into each loop's held voltages (VOLT_HELD) or its
    driver's demand before it steps; ``obs`` (count x ``urvm_mj.env.observe`` width) receives each
    loop's station-keeping observation and reward after, from ``refs`` (count x 10: eta0, quat0) and
    ``params``; all optional, C-contiguous float64."""

    def __init__(self, loops):
        self.loops = list(loops)
        for what, field in (("Plant's MjData", "d"), ("compiled controller", "ctl")):
            seen = {}
            for i, lp in enumerate(self.loops):
                k = getattr(lp.L, field)
                if k and k in seen:
                    raise ValueError(f"Batch: loops {seen[k]} and {i} share one {what}: the batch steps "
                                     f"its loops on several threads at once, each needs its own")
                seen[k] = i
        self.lib = library()
        self._arr = self._pointers(self.loops)
        self.whys = np.zeros(len(self.loops), dtype=np.intc)
        self._whys_ptr = self.whys.ctypes.data
        self._guard = OneThread("loop.compiled_loop.Batch")
        # the loops' Plants and controllers (their own guards add nothing: a loop runs its Plant)
        self._hold = AllOf([self._guard] + [g for lp in self.loops for g in lp._hold.guards[1:]])

    @staticmethod
    def _pointers(loops):
        return (ctypes.POINTER(loop_struct()) * len(loops))(*[ctypes.pointer(lp.L) for lp in loops])

    def __reduce_ex__(self, protocol):
        _no_copies("loop.compiled_loop.Batch")

    def _buffer(self, a, name, rows=True):
        if a is None:
            return None, 0
        n = len(self.loops)
        if a.dtype != np.float64 or not a.flags.c_contiguous or (rows and (a.ndim != 2 or a.shape[0] != n)):
            raise ValueError(f"Batch.run: {name} must be a C-contiguous float64 array"
                             f"{f' of {n} rows' if rows else ''}, got {a.dtype} {a.shape}")
        return a.ctypes.data, (a.shape[1] if rows else a.size)

    def run(self, nstep, threads=1, inputs=None, obs=None, refs=None, params=None):
        """Returns the WHY_* array (owned by this Batch: read it before the next run). A long run is
        several foreign calls (``urvm_mj.native.slices``): the inputs written in the first, the
        observations and final forwards in the last, a failed loop left out of the calls after its
        failure (as the single call leaves it where it failed)."""
        nstep, threads = int(nstep), int(threads)
        (ip, iw), (op, ow) = self._buffer(inputs, "inputs"), self._buffer(obs, "obs")
        rp, pp = self._buffer(refs, "refs")[0], self._buffer(params, "params", rows=False)[0]
        with self._hold:
            if nstep <= native.FIRST_SLICE:
                rc = self.lib.urvm_loop_run_batch(self._arr, len(self.loops), nstep, self._whys_ptr, threads,
                                                  ip, iw, op, ow, rp, pp)
                self._check(rc, threads, inputs, obs, refs, params)
            else:
                self._sliced(nstep, threads, (ip, iw), obs, (op, ow), refs, pp, (inputs, params))
        return self.whys

    def _check(self, rc, threads, inputs, obs, refs, params):
        if rc < 0:
            shape = {k: None if a is None else a.shape for k, a in (("inputs", inputs), ("obs", obs),
                                                                    ("refs", refs), ("params", params))}
            raise ValueError(f"Batch.run: a buffer does not fit the loops (threads={threads}, shapes "
                             f"{shape}; obs needs refs and params)")

    def _sliced(self, nstep, threads, ins, obs, outs, refs, pp, given):
        n = len(self.loops)
        live = np.arange(n)               # the loops that have not failed
        arr, whys = self._arr, np.zeros(n, dtype=np.intc)
        self.whys[:] = 0
        forward = [lp.L.forward_after for lp in self.loops]
        done = 0
        try:
            for lp in self.loops:
                lp.L.forward_after = 0
            for k in native.slices(nstep):
                last = done + k == nstep
                ip, iw = ins if done == 0 else (None, 0)
                op, ow, rp, sub_obs = None, 0, None, None
                if last:
                    for i in live:
                        self.loops[i].L.forward_after = forward[i]
                    if obs is not None:
                        sub_obs = obs if live.size == n else np.zeros((live.size, obs.shape[1]))
                        sub_refs = refs if live.size == n else np.ascontiguousarray(refs[live])
                        op, ow, rp = sub_obs.ctypes.data, outs[1], sub_refs.ctypes.data
                rc = self.lib.urvm_loop_run_batch(arr, live.size, k, whys.ctypes.data, threads, ip, iw,
                                                  op, ow, rp, pp if last else None)
                self._check(rc, threads, given[0], obs, refs, given[1])
                done += k
                ok = whys[:live.size] == 0
                if sub_obs is not None and sub_obs is not obs:
                    obs[live[ok]] = sub_obs[ok]
                if rc:
                    self.whys[live[~ok]] = whys[:live.size][~ok]
                    live = live[ok]
                    if not live.size:
                        break
                    arr = self._pointers([self.loops[i] for i in live])
        finally:
            for lp, f in zip(self.loops, forward):
                lp.L.forward_after = f
