"""ctypes side of ``urvm_mj/native/src/urvm_replay.h``: the pool-replay loop (joint servo, held
linear drag, guarded plant step, records on the comparison grid) run in C, several trials at once on
the compiled loop's thread pool. ``urvm_mj.experiments.pool_replay`` prepares each trial's inputs
(initial state, servo gains, the reference table) exactly as its Python loop uses them and turns the
records back into its results; this module only owns the C records and their buffers.

Signals: the trials advance in calls of at most ``CALL_STEPS`` plant steps per thread, so Ctrl-C
(raised by Python between two foreign calls) takes effect within about a second.
"""
import ctypes

import mujoco
import numpy as np

from ..checks import STATE_BOUND
from ..native import NativeUnavailable, bind, layouts
from ..plant.plant import quiet_divergence_warnings

ABI = 1
MAX_JOINTS = 16          # urvm_replay.h's URVM_REPLAY_MAX_JOINTS
WHY_OK, WHY_DIVERGED, WHY_CURRENT, WHY_MEMORY, WHY_PLUGIN, WHY_SIZE = range(6)
WHY_TEXT = {WHY_DIVERGED: f"non-finite accelerations or state, a singular mass matrix, or |qpos|, |qvel| "
                          f"or |act| > {STATE_BOUND:g}",
            WHY_CURRENT: "the current function failed", WHY_MEMORY: "out of memory",
            WHY_PLUGIN: "the model has no urvm.hydro plugin instance (a native-backend model is needed)",
            WHY_SIZE: f"the model has more than {MAX_JOINTS} arm joints or no free joint, or the job records "
                      f"every < 1 steps"}
# plant steps per thread per foreign call (~0.3-0.5 s of this model's steps on one core)
CALL_STEPS = 10000
STATE = mujoco.mjtState.mjSTATE_INTEGRATION

_P, _I, _D, _LL = ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_longlong


def replay_struct():
    """The ctypes class of ``UrvmReplay`` (urvm_replay.h), built from its layout table
    (urvm_mj.native.layouts): its fields are where the C compiler put them, whatever their order."""
    return layouts.structure("replay")


def library():
    """The native library with the replay symbols (raises urvm_mj.native.NativeUnavailable)."""
    job = replay_struct()
    expected = {"urvm_replay_abi": ABI, "urvm_replay_struct_size": ctypes.sizeof(job)}
    return bind("replay", "pool replay", expected,
                {"run": (_I, (ctypes.POINTER(job), _P, _LL)),
                 "run_batch": (_I, (ctypes.POINTER(ctypes.POINTER(job)), ctypes.POINTER(_P), _I, _LL,
                                    _P, _I))})


def available():
    """Whether the native library with the replay symbols loads."""
    try:
        library()
        return True
    except NativeUnavailable:
        return False


def _doubles(x, shape=None):
    a = np.ascontiguousarray(x, dtype=float)
    if shape is not None and a.shape != shape:
        raise ValueError(f"replay job: an input of shape {a.shape} where {shape} is needed")
    return a


class ReplayJob:
    """One trial's C record and the buffers it points into (kept alive here).

    ``state``: the model's full integration state at step index 0 (``mj_getState``,
    mjSTATE_INTEGRATION); ``q_adr``/``v_adr``: the arm joints' qpos/qvel addresses; ``kp, kd, ki,
    tau_max, dt``: the JointServo's gains (its integral starts at zero); ``q_ref, qd_ref``: (n_total + 1)
    x n reference rows, one per step index; ``every``: record every that many indices; ``lin``: 6 linear
    drag coefficients or None; ``com``: the vehicle CoM (body frame)."""

    def __init__(self, model, state, q_adr, v_adr, *, kp, kd, ki, tau_max, dt, q_ref, qd_ref, every, lin,
                 com):
        n = len(q_adr)
        if n > MAX_JOINTS:
            raise ValueError(f"the compiled replay takes at most {MAX_JOINTS} joints, the model has {n}")
        q_ref = _doubles(q_ref)
        rows = q_ref.shape[0]
        self.model = model
        self.width = 1 + model.nq + model.nv + n
        self.state = _doubles(state, (mujoco.mj_stateSize(model, STATE),)).copy()
        self.s = np.zeros(n)
        self.rec = np.zeros(((rows - 1) // int(every) + 1, self.width))
        self._keep = []
        J = replay_struct()()
        J.m, J.state, J.n, J.every = model._address, self._ptr(self.state), n, int(every)
        J.q_adr = self._ptr(np.ascontiguousarray(q_adr, dtype=np.intc))
        J.v_adr = self._ptr(np.ascontiguousarray(v_adr, dtype=np.intc))
        J.kp, J.kd = self._ptr(_doubles(kp, (n,))), self._ptr(_doubles(kd, (n,)))
        J.ki, J.tau_max = self._ptr(_doubles(ki, (n,))), self._ptr(_doubles(tau_max, (n,)))
        J.dt, J.s = float(dt), self._ptr(self.s)
        J.q_ref, J.qd_ref = self._ptr(_doubles(q_ref, (rows, n))), self._ptr(_doubles(qd_ref, (rows, n)))
        J.lin = None if lin is None else self._ptr(_doubles(lin, (6,)))
        J.com = self._ptr(_doubles(com, (3,)))
        J.rec, J.rec_cap, J.nrec = self._ptr(self.rec), self.rec.shape[0], 0
        J.k, J.n_total, J.why = 0, rows - 1, WHY_OK
        self.J = J

    def _ptr(self, a):
        self._keep.append(a)
        return a.ctypes.data

    @property
    def finished(self):
        return self.J.why != WHY_OK or self.J.k > self.J.n_total

    @property
    def why(self):
        return int(self.J.why)

    @property
    def k(self):
        """The next step index (after a failure: the index whose step failed and was undone)."""
        return int(self.J.k)

    def records(self):
        """(t, qpos, qvel, tau) of the recorded rows."""
        r = self.rec[:self.J.nrec]
        nq, nv = self.model.nq, self.model.nv
        return (r[:, 0].copy(), r[:, 1:1 + nq].copy(), r[:, 1 + nq:1 + nq + nv].copy(),
                r[:, 1 + nq + nv:].copy())


def run(model, jobs, threads=1):
    """Run every job (all of one compiled ``model``) to its end or its failure on ``threads`` threads
    of the C pool, one scratch MjData per thread. Returns nothing; read each job's ``why``."""
    lib = library()
    threads = max(1, min(int(threads), len(jobs)))
    datas = [mujoco.MjData(model) for _ in range(threads)]
    for d in datas:
        quiet_divergence_warnings(d)
    data_arr = (_P * threads)(*[d._address for d in datas])
    while True:
        active = [j for j in jobs if not j.finished]
        if not active:
            return
        use = min(threads, len(active))
        arr = (ctypes.POINTER(replay_struct()) * len(active))(*[ctypes.pointer(j.J) for j in active])
        whys = np.zeros(len(active), dtype=np.intc)
        nstep = max(1, CALL_STEPS * use // len(active))
        rc = lib.urvm_replay_run_batch(arr, data_arr, len(active), nstep, whys.ctypes.data, use)
        if rc < 0:
            raise ValueError(f"urvm_replay_run_batch refused its arguments (threads={use}, nstep={nstep})")
