"""Many plants at once: ``mujoco.rollout`` over the native plugin, on several threads.

A batch is a set of cases that share a model size (one Plant, or several Plants built from edited
MJCFs for parameter errors): each case has its own initial state, current (Constant, Step or
Pulse, evaluated in C), constant external wrench and inputs. With the native backend nothing in
the loop is Python, so ``mujoco.rollout`` runs the cases on ``n_threads`` threads, and the result
does not depend on the number of threads (bit-identical).

    from urvm_mj import Plant
    from urvm_mj.batch import run_batch
    from urvm_mj.hydro import Constant
    plant = Plant(integrator="rk4")
    currents = [Constant((u, 0, 0)) for u in np.linspace(-0.5, 0.5, 64)]       # a Monte-Carlo set
    res = run_batch(plant, 2000, currents=currents, voltage=[5, 5, 0, 0], n_threads=2)
    res.eta[:, -1, 0]                                                          # final x per case

For parameter errors, build one Plant per case from an edited spec (``with_annotation``) and pass
the list: ``run_batch([Plant(with_annotation(spec, "urvm:vehicle:added_mass", am)) for am in ...], ...)``.
"""
import os
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from . import checks, native
from .plant.model_io import load_spec
from .plant.plant import Plant, SimulationDiverged, quiet_divergence_warnings
from .state import State, free_joint_to_fossen

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED
# A long batch runs as consecutive rollouts of about this many seconds each: between two, Python runs
# its signal handlers (Ctrl-C), which it cannot do inside one C call. Each continues from the FULLPHYSICS
# state the previous one ended in, which is the whole state of a constraint-free model (the solver's
# warmstart is the only state a row leaves out, and only a model with constraints reads it), so the
# result is the same bits as one rollout (tests/native/test_rollout_and_batch.py).
CHUNK_SECONDS = 0.1
FIRST_CHUNK = 64      # steps of the first rollout, which measures the step time


@dataclass(frozen=True)
class BatchResult:
    """Trajectories, shape (n_cases, n_steps, ...): the state after each step (Fossen order)."""
    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    omega: np.ndarray
    ua: np.ndarray
    raw: np.ndarray        # MuJoCo's mjSTATE_FULLPHYSICS rows (n_cases, n_steps, nstate)


def with_annotation(mjcf, name, data):
    """An MjSpec of ``mjcf`` (path, XML, MjSpec or None = the thesis URVM) with the custom numeric
    ``name`` (e.g. "urvm:vehicle:added_mass") set to ``data`` (added if absent)."""
    spec, _ = load_spec(mjcf)
    data = [float(x) for x in np.asarray(data, dtype=float).reshape(-1)]
    for n in spec.numerics:
        if n.name == name:
            n.data = data
            n.size = len(data)   # the declared size, else MuJoCo pads or refuses
            return spec
    spec.add_numeric(name=name, data=data)
    return spec


def _offsets(m):
    """Offsets of time, qpos, qvel, act in a FULLPHYSICS state row (MuJoCo orders by bit)."""
    S = mujoco.mjtState
    size = lambda spec: mujoco.mj_stateSize(m, spec)  # noqa: E731
    return {"time": 0, "qpos": size(S.mjSTATE_TIME), "qvel": size(S.mjSTATE_TIME | S.mjSTATE_QPOS),
            "act": size(S.mjSTATE_TIME | S.mjSTATE_QPOS | S.mjSTATE_QVEL)}


def _per_case(x, n_cases, n_steps, width, name):
    """Inputs as (n_cases, n_steps, width) from (width,), (n_cases, width) or (n_cases, n_steps, width)."""
    if x is None:
        return np.zeros((1, 1, width))
    if isinstance(x, (str, bytes, dict)):
        raise ValueError(f"{name} must be numbers, got {type(x).__name__} {x!r}")
    try:
        a = np.asarray(x)
    except ValueError as e:   # ragged nested lists
        raise ValueError(f"{name} must be ({width},), ({n_cases}, {width}) or "
                         f"({n_cases}, {n_steps}, {width}) numbers: {e}") from None
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be real numbers, got {a.dtype} values")
    a = a.astype(float)
    if a.ndim == 1:
        a = a[None, None, :]
    elif a.ndim == 2:
        a = a[:, None, :]
    if a.ndim != 3 or a.shape[2] != width or a.shape[0] not in (1, n_cases) or a.shape[1] not in (1, n_steps):
        raise ValueError(f"{name} must be ({width},), ({n_cases}, {width}) or "
                         f"({n_cases}, {n_steps}, {width}); got shape {np.shape(x)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} is not finite")
    return a


def _case_list(x, name):
    """None, or a list / tuple of per-case entries (refused: a dict, a string, an empty list)."""
    if x is None:
        return None
    if isinstance(x, np.ndarray) and name == "wrenches":
        x = list(x)
    if not isinstance(x, (list, tuple)):
        raise ValueError(f"{name} must be a list with one entry per case (or None), got "
                         f"{type(x).__name__} {x!r}")
    if not x:
        raise ValueError(f"{name} is empty: give one entry per case, or None for the plants' own")
    return list(x)


def _n_cases(plants, **lists):
    """The number of cases: every list given (plants included when more than one) has it, or length 1."""
    sizes = {"plants": len(plants), **{k: len(v) for k, v in lists.items() if v is not None}}
    n = max(sizes.values())
    wrong = {k: v for k, v in sizes.items() if v not in (1, n)}
    if wrong:
        raise ValueError(f"run_batch: the per-case lists differ in length: {sizes} (each must have one entry "
                         f"per case, {n}, or a single entry for all)")
    return n


def initial_states(plants, states=None, currents=None, wrenches=None):
    """FULLPHYSICS rows, one per case, with the current and wrench in the plugin inputs."""
    plants = _plant_list(plants)
    states, currents, wrenches = (_case_list(states, "states"), _case_list(currents, "currents"),
                                  _case_list(wrenches, "wrenches"))
    n = _n_cases(plants, states=states, currents=currents, wrenches=wrenches)
    pick = lambda xs, k: None if xs is None else xs[k % len(xs)]  # noqa: E731
    rows = []
    for k in range(n):
        p = plants[k % len(plants)]
        m = p.model
        d = mujoco.MjData(m)
        mujoco.mj_copyData(d, m, p.data)
        state, current, wrench = pick(states, k), pick(currents, k), pick(wrenches, k)
        if state is not None:
            if not isinstance(state, State):
                raise ValueError(f"states[{k}] must be a urvm_mj.State or None, got {type(state).__name__} "
                                 f"{state!r}")
            # the Plant converts Fossen-order states to qpos/qvel/act; its own data is put back after
            saved = mujoco.MjData(m)
            mujoco.mj_copyData(saved, m, p.data)
            try:
                p.set_state(state)
                mujoco.mj_copyData(d, m, p.data)
            finally:
                mujoco.mj_copyData(p.data, m, saved)
        if current is None and not native.encodable(p.current):
            raise ValueError(f"case {k}: the plant's current {p.current!r} is a Python function, which "
                             f"mujoco.rollout cannot call; give a Constant, Step or Pulse in currents=")
        if current is not None:
            if not native.encodable(current):
                raise ValueError(f"currents[{k}]: a batch current must be a Constant, Step or Pulse "
                                 f"(evaluated in C), got {current!r}")
            native.set_current(m, d, current)
        if wrench is not None:
            try:
                native.set_wrench(m, d, wrench)
            except ValueError as e:
                raise ValueError(f"wrenches[{k}]: {e}") from None
        row = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
        mujoco.mj_getState(m, d, row, STATE_SPEC)
        rows.append(row)
    return np.array(rows)


def run_batch(plants, n_steps, *, tau=None, voltage=None, states=None, currents=None, wrenches=None,
              n_threads=None):
    """Roll out ``n_steps`` steps of every case with ``mujoco.rollout``.

    plants: a Plant (every case uses its model) or a list of Plants with the same model size
      (native backend). The cases start from each plant's current state unless ``states`` (a list of
      urvm_mj.State or None) is given; each plant's current and wrench are the defaults.
    tau, voltage: joint torques and thruster voltages, (n,) for all, (n_cases, n) per case or
      (n_cases, n_steps, n) per step.
    currents: per-case Constant / Step / Pulse; wrenches: per-case body-frame [X Y Z K M N].
    n_threads: rollout threads, a whole number >= 1 (default: one per CPU); never more than the
      number of cases (each thread holds an MjData of its own).
    A long batch returns to Python every ~0.1 s (``CHUNK_SECONDS``) so that Ctrl-C stops it; the
    result is the same bits as one rollout.
    The per-case lists (``states``, ``currents``, ``wrenches``, and ``plants`` when several) have one
    entry per case or a single one for all. A case whose state stops being finite or bounded raises
    ``SimulationDiverged`` naming the case, the step and its last sane state, as ``Plant.step`` would.
    """
    plants = _plant_list(plants)
    n_steps = checks.count(n_steps, "run_batch: n_steps", minimum=1)
    if n_threads is not None:
        n_threads = checks.count(n_threads, "run_batch: n_threads", minimum=1)
    init = initial_states(plants, states, currents, wrenches)
    n_cases = len(init)
    p0 = plants[0]
    m0 = p0.model
    models = [plants[k % len(plants)].model for k in range(n_cases)] if len(plants) > 1 else m0
    tau = _per_case(tau, n_cases, n_steps, p0.n_joints, "tau")
    voltage = _per_case(voltage, n_cases, n_steps, p0.n_thrusters, "voltage")
    T = max(tau.shape[1], voltage.shape[1])
    C = max(tau.shape[0], voltage.shape[0])
    ctrl = np.zeros((C, T, m0.nu))
    ctrl[:, :, p0.thruster_actuator_ids] = voltage
    qfrc = np.zeros((C, T, m0.nv))
    qfrc[:, :, p0.dof_adr] = tau
    control = np.concatenate((ctrl, qfrc), axis=2)
    n_threads = min(os.cpu_count() or 1 if n_threads is None else n_threads, n_cases)
    datas = [mujoco.MjData(m0) for _ in range(n_threads)]
    for d in datas:
        quiet_divergence_warnings(d)
    steps = None if _constraint_free(models) else n_steps
    raw = _rollout(models, datas, init, control, n_steps, steps)
    res = _unpack(p0, raw)
    _check_finite(p0, init, res)
    return res


def _constraint_free(models):
    """True when no model can have an active constraint (contact, equality, limit, friction loss),
    whose solver would read the warmstart that a FULLPHYSICS row does not carry."""
    D = mujoco.mjtDisableBit
    for m in models if isinstance(models, list) else [models]:
        off = m.opt.disableflags
        if off & D.mjDSBL_CONSTRAINT:
            continue
        affinity = int(np.bitwise_or.reduce(m.geom_conaffinity)) if m.ngeom else 0
        contact = not off & D.mjDSBL_CONTACT and (m.npair > 0 or m.nflex > 0
                                                   or bool(np.any(m.geom_contype & affinity)))
        equality = not off & D.mjDSBL_EQUALITY and m.neq > 0
        limits = not off & D.mjDSBL_LIMIT and (np.any(m.jnt_limited) or np.any(m.tendon_limited))
        friction = not off & D.mjDSBL_FRICTIONLOSS and (np.any(m.dof_frictionloss > 0)
                                                         or np.any(m.tendon_frictionloss > 0))
        if contact or equality or limits or friction:
            return False
    return True


def _rollout(models, datas, init, control, n_steps, steps=None):
    """``mujoco.rollout`` of ``n_steps`` steps as consecutive rollouts of ``steps`` steps each (None:
    as many as take ~CHUNK_SECONDS; n_steps: one call), each from the state the last one ended in."""
    nthread = len(datas) if len(datas) > 1 else 0
    out, k, per_step = None, 0, None
    with rollout.Rollout(nthread=nthread) as pool, np.errstate(all="ignore"):   # divergence: reported later
        while k < n_steps:
            if steps is not None:
                n = min(steps, n_steps - k)
            elif per_step is None:
                n = min(FIRST_CHUNK, n_steps)
            else:
                n = min(max(1, int(CHUNK_SECONDS / per_step)), n_steps - k)
            ctl = control if control.shape[1] == 1 else control[:, k:k + n]
            t0 = time.perf_counter()
            raw, _ = pool.rollout(models, datas, init, ctl, control_spec=CONTROL_SPEC, nstep=n)
            per_step = max(time.perf_counter() - t0, 1e-9) / n
            if n == n_steps:
                return raw
            if out is None:     # untouched pages cost nothing: an interrupted batch never fills them
                out = np.empty((raw.shape[0], n_steps, raw.shape[2]))
            out[:, k:k + n] = raw
            init = raw[:, -1]
            k += n
    return out


def _plant_list(plants):
    """The Plants of a batch: one or a non-empty list, all native, all of one model size."""
    plants = list(plants) if isinstance(plants, (list, tuple)) else [plants]
    if not plants:
        raise ValueError("run_batch: plants is empty; give a Plant or a list of Plants")
    for k, p in enumerate(plants):
        if not isinstance(p, Plant):
            raise ValueError(f"run_batch: plants[{k}] must be a urvm_mj.Plant, got {type(p).__name__}")
        if p.backend != "native":
            raise ValueError(f"run_batch needs native-backend Plants, plants[{k}] has backend {p.backend!r} "
                             "(mujoco.rollout cannot call the Python layer); build them with "
                             "Plant(backend='native')")
    size = lambda p: (p.model.nq, p.model.nv, p.model.na, p.model.nu, p.n_joints, p.n_thrusters)  # noqa: E731
    for k, p in enumerate(plants[1:], 1):
        if size(p) != size(plants[0]):
            raise ValueError(f"run_batch: plants[{k}] has another model size than plants[0] ((nq, nv, na, "
                             f"nu, joints, thrusters) = {size(p)} vs {size(plants[0])}); a batch shares one "
                             f"size")
    return plants


def _check_finite(p, init, res):
    """SimulationDiverged at the first case and step that left the finite, bounded state space, as
    Plant.step would have raised: the same bound (STATE_BOUND), the last sane state of that case."""
    m = p.model
    off = _offsets(m)
    raw = res.raw
    sl = raw[..., off["qpos"]:off["act"] + m.na]
    bad = ~np.all(np.abs(sl) <= checks.STATE_BOUND, axis=-1)
    if not bad.any():
        return
    first = np.where(bad.any(axis=1), bad.argmax(axis=1), raw.shape[1])
    k = int(np.argmin(first))
    j = int(first[k])
    if j > 0:
        last = State(t=res.t[k, j - 1], eta=res.eta[k, j - 1], nu=res.nu[k, j - 1], q=res.q[k, j - 1],
                     qd=res.qd[k, j - 1], omega=res.omega[k, j - 1], ua=res.ua[k, j - 1])
        t_bad = float(res.t[k, j - 1] + m.opt.timestep)
    else:
        last = _unpack_state(p, init[k])
        t_bad = float(init[k][0] + m.opt.timestep)
    raise SimulationDiverged(t_bad, last, f"run_batch case {k} of {raw.shape[0]}, step {j + 1}: non-finite "
                             f"state or |qpos|, |qvel| or |act| > {checks.STATE_BOUND:g}")


def _unpack_state(p, row):
    r = _unpack(p, row[None, None, :])
    return State(t=r.t[0, 0], eta=r.eta[0, 0], nu=r.nu[0, 0], q=r.q[0, 0], qd=r.qd[0, 0],
                 omega=r.omega[0, 0], ua=r.ua[0, 0])


def _unpack(p, raw):
    m = p.model
    off = _offsets(m)
    qpos = raw[..., off["qpos"]:off["qpos"] + m.nq]
    qvel = raw[..., off["qvel"]:off["qvel"] + m.nv]
    act = raw[..., off["act"]:off["act"] + m.na]
    if p.floating:
        with np.errstate(all="ignore"):
            eta, nu = free_joint_to_fossen(qpos[..., :7], qvel[..., :6])   # Plant.state's formula
    else:
        eta = np.zeros(raw.shape[:2] + (6,))
        nu = np.zeros(raw.shape[:2] + (6,))
    thr = p.thruster_act_adr
    return BatchResult(t=raw[..., 0], eta=eta, nu=nu, q=qpos[..., p.qpos_adr], qd=qvel[..., p.dof_adr],
                       omega=act[..., thr], ua=act[..., thr + 1], raw=raw)
