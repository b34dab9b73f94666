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
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from . import native

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED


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
    from .plant.model_io import load_spec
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
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[None, None, :]
    elif a.ndim == 2:
        a = a[:, None, :]
    if a.ndim != 3 or a.shape[2] != width or a.shape[0] not in (1, n_cases) or a.shape[1] not in (1, n_steps):
        raise ValueError(f"{name} must be ({width},), ({n_cases}, {width}) or ({n_cases}, {n_steps}, {width}); "
                         f"got shape {np.shape(x)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} is not finite")
    return a


def _quat_to_euler(qw, qx, qy, qz):
    """ZYX Euler angles [phi, theta, psi] of unit quaternions (urvm_mj.state's convention), vectorised."""
    r20 = 2 * (qx * qz - qw * qy)
    r21 = 2 * (qy * qz + qw * qx)
    r22 = 1 - 2 * (qx * qx + qy * qy)
    r10 = 2 * (qx * qy + qw * qz)
    r00 = 1 - 2 * (qy * qy + qz * qz)
    return np.stack((np.arctan2(r21, r22), -np.arcsin(np.clip(r20, -1.0, 1.0)), np.arctan2(r10, r00)), axis=-1)


def _rotate_T(qw, qx, qy, qz, v):
    """R(q)^T v, vectorised."""
    w = -np.stack((qx, qy, qz), axis=-1)   # conjugate
    t = 2 * np.cross(w, v)
    return v + qw[..., None] * t + np.cross(w, t)


def initial_states(plants, states=None, currents=None, wrenches=None):
    """FULLPHYSICS rows, one per case, with the current and wrench in the plugin inputs."""
    n = max(len(plants), len(states or ()), len(currents or ()), len(wrenches if wrenches is not None else ()))
    rows = []
    for k in range(n):
        p = plants[k % len(plants)]
        m = p.model
        d = mujoco.MjData(m)
        mujoco.mj_copyData(d, m, p.data)
        if states is not None and states[k] is not None:
            # the Plant converts Fossen-order states to qpos/qvel/act; its own data is put back after
            saved = mujoco.MjData(m)
            mujoco.mj_copyData(saved, m, p.data)
            p.set_state(states[k])
            mujoco.mj_copyData(d, m, p.data)
            mujoco.mj_copyData(p.data, m, saved)
        if (currents is None or currents[k] is None) and not native.encodable(p.current):
            raise ValueError(f"case {k}: the plant's current {p.current!r} is a Python function, which "
                             f"mujoco.rollout cannot call; give a Constant, Step or Pulse in currents=")
        if currents is not None and currents[k] is not None:
            if not native.encodable(currents[k]):
                raise ValueError(f"case {k}: a batch current must be a Constant, Step or Pulse (evaluated in C), "
                                 f"got {currents[k]!r}")
            native.set_current(m, d, currents[k])
        if wrenches is not None and wrenches[k] is not None:
            native.set_wrench(m, d, wrenches[k])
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
    n_threads: rollout threads (default: one per CPU, at most the number of cases).
    """
    plants = list(plants) if isinstance(plants, (list, tuple)) else [plants]
    for p in plants:
        if p.backend != "native":
            raise ValueError("run_batch needs native-backend Plants (the Python layer's callbacks are process-global "
                             "and not thread-safe); build them with Plant(backend='native')")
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
    ctrl[:, :, p0._thr_act] = voltage
    qfrc = np.zeros((C, T, m0.nv))
    qfrc[:, :, p0._v_adr] = tau
    control = np.concatenate((ctrl, qfrc), axis=2)
    if n_threads is None:
        import os
        n_threads = max(1, min(os.cpu_count() or 1, n_cases))
    datas = [mujoco.MjData(m0) for _ in range(int(n_threads))]
    raw, _ = rollout.rollout(models, datas, init, control, control_spec=CONTROL_SPEC, nstep=int(n_steps))
    return _unpack(p0, raw)


def _unpack(p, raw):
    m = p.model
    off = _offsets(m)
    qpos = raw[..., off["qpos"]:off["qpos"] + m.nq]
    qvel = raw[..., off["qvel"]:off["qvel"] + m.nv]
    act = raw[..., off["act"]:off["act"] + m.na]
    if p._free:
        qw, qx, qy, qz = (qpos[..., 3 + i] for i in range(4))
        eta = np.concatenate((qpos[..., :3], _quat_to_euler(qw, qx, qy, qz)), axis=-1)
        nu = np.concatenate((_rotate_T(qw, qx, qy, qz, qvel[..., :3]), qvel[..., 3:6]), axis=-1)
    else:
        eta = np.zeros(raw.shape[:2] + (6,))
        nu = np.zeros(raw.shape[:2] + (6,))
    return BatchResult(t=raw[..., 0], eta=eta, nu=nu, q=qpos[..., p._q_adr], qd=qvel[..., p._v_adr],
                       omega=act[..., p._thr_adr], ua=act[..., p._thr_adr + 1], raw=raw)
