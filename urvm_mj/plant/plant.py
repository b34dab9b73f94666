"""``urvm_mj.Plant``: the URVM simulated by MuJoCo with the hydrodynamic layer acting at every step."""
from dataclasses import dataclass

import mujoco
import numpy as np

from ..hydro import as_current, coriolis_wrench
from ..spatial3 import skew
from ..state import State, euler_to_quat, quat_to_rotation, rotation_to_euler
from ..thrusters import thruster_map
from .annotations import parse
from . import backends
from .model_io import compile_spec, keep_full_mass_matrix, load_spec, weld_vehicle

INTEGRATORS = {"rk4": mujoco.mjtIntegrator.mjINT_RK4, "euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}


class SimulationDiverged(RuntimeError):
    """The state stopped being finite. ``t`` and ``last_state`` tell where it was last sane."""

    def __init__(self, t, last_state, why):
        self.t, self.last_state = t, last_state
        super().__init__(f"simulation diverged at t = {t:.6g} s ({why}); last finite state at "
                         f"t = {last_state.t:.6g} s: eta = {np.round(last_state.eta, 6).tolist()}, "
                         f"nu = {np.round(last_state.nu, 6).tolist()}, q = {np.round(last_state.q, 6).tolist()}, "
                         f"qd = {np.round(last_state.qd, 6).tolist()}")


@dataclass(frozen=True)
class Accelerations:
    """State derivatives at one instant. nu_dot is the body-frame derivative of nu
    (linear part R^T a_world - w x v), qdd the joint accelerations."""
    nu_dot: np.ndarray
    qdd: np.ndarray
    omega_dot: np.ndarray
    ua_dot: np.ndarray


def rigid_inertia(m, b):
    """6x6 rigid-body inertia of body b at its frame origin, body frame, Fossen order."""
    mass = m.body_mass[b]
    c = m.body_ipos[b]
    Ri = quat_to_rotation(m.body_iquat[b])
    Ic = Ri @ np.diag(m.body_inertia[b]) @ Ri.T
    S = skew(c)
    return np.block([[mass * np.eye(3), -mass * S], [mass * S, Ic - mass * S @ S]])


def _vector(x, n, name):
    if x is None:
        return np.zeros(n)
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got {a.size}: {np.asarray(x).tolist()}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} is not finite: {a.tolist()}")
    return a


class Plant:
    """The URVM plant. Model (``plant.model``, immutable) and data (``plant.data``) are MuJoCo's.

    Parameters come from the MJCF's ``urvm:`` annotations (see ``urvm_mj.plant.annotations``).
    ``fixed_base=True`` welds the vehicle to the world (thesis 5.3.2) from the same file.
    """

    def __init__(self, mjcf=None, *, fixed_base=False, added_mass=True, drag=True, buoyancy=True,
                 thrusters=True, gravity=True, integrator="rk4", timestep=0.001, current=None,
                 backend=None):
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}, got {integrator!r}")
        if not (np.isfinite(timestep) and timestep > 0):
            raise ValueError(f"timestep must be a positive number of seconds, got {timestep!r}")
        spec, source = load_spec(mjcf)
        if fixed_base:
            weld_vehicle(spec, source)
        # backend: "native" (urvm.hydro MuJoCo plugin, default when built) or "python" (layer.py)
        self.backend = backends.resolve(backend)
        flags = dict(added_mass=added_mass, drag=drag, buoyancy=buoyancy, thrusters=thrusters)
        backends.prepare_spec(self.backend, spec, **flags)
        m = compile_spec(spec, source)
        hydro = parse(m, source)
        wet = [bh.body_id for bh in hydro.bodies if added_mass and np.any(bh.added_mass)]
        m = keep_full_mass_matrix(spec, m, wet, source) or m
        m.opt.timestep = timestep
        m.opt.integrator = INTEGRATORS[integrator]
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET   # a NaN must surface, not reset
        if not gravity:
            m.opt.gravity[:] = 0.0
        self.source = source
        self.fixed_base = fixed_base
        self.integrator = integrator
        self.hydro = parse(m, source)
        self.model = m
        self.data = mujoco.MjData(m)
        self.layer = backends.make_layer(self.backend, m, self.data, self.hydro, **flags)
        h = self.hydro
        self._free = any(m.jnt_type[j] == int(mujoco.mjtJoint.mjJNT_FREE) for j in range(m.njnt))
        if self._free and (m.jnt_qposadr[0] != 0 or m.jnt_type[0] != int(mujoco.mjtJoint.mjJNT_FREE)):
            raise ValueError(f"{source}: the vehicle's free joint must be the model's first joint")
        self._q_adr = np.array([m.jnt_qposadr[j] for j in h.arm_joint_ids], dtype=int)
        self._v_adr = np.array([m.jnt_dofadr[j] for j in h.arm_joint_ids], dtype=int)
        self._thr_adr = np.array([t.act_adr for t in h.thrusters], dtype=int)
        self._thr_act = np.array([t.actuator_id for t in h.thrusters], dtype=int)
        self.joint_names = tuple(m.joint(j).name for j in h.arm_joint_ids)
        self.thruster_names = tuple(t.name for t in h.thrusters)
        self._inputs = (np.zeros(self.n_joints), np.zeros(self.n_thrusters), np.zeros(6))
        self._arm_bodies = tuple(b for b in range(m.nbody) if self._descends(b, h.vehicle_body_id)
                                 and b != h.vehicle_body_id)
        self._hydro_of = {bh.body_id: bh for bh in h.bodies}
        self._rigid = {b: rigid_inertia(m, b) for b in range(1, m.nbody)}
        self.set_current(current)
        with self.layer.callbacks():
            mujoco.mj_forward(m, self.data)

    # -- description ------------------------------------------------------------------------
    def _descends(self, b, root):
        while b > 0:
            if b == root:
                return True
            b = self.model.body_parentid[b]
        return False

    @property
    def n_joints(self):
        return len(self.hydro.arm_joint_ids)

    @property
    def n_thrusters(self):
        return len(self.hydro.thrusters)

    @property
    def timestep(self):
        return float(self.model.opt.timestep)

    @property
    def time(self):
        return float(self.data.time)

    def thruster_map(self):
        """Lambda (eq 4.46), 6 x h, from the thruster sites, about the vehicle CoM, body frame."""
        m, d = self.model, self.data
        vb = self.hydro.vehicle_body_id
        R0 = d.xmat[vb].reshape(3, 3)
        pos, dirs = [], []
        for t in self.hydro.thrusters:
            pos.append(R0.T @ (d.site_xpos[t.site_id] - d.xipos[vb]))
            dirs.append(R0.T @ d.site_xmat[t.site_id].reshape(3, 3) @ t.direction)
        return thruster_map(np.array(pos).reshape(-1, 3), np.array(dirs).reshape(-1, 3))

    # -- state ------------------------------------------------------------------------------
    @property
    def state(self) -> State:
        d = self.data
        if self._free:
            R = quat_to_rotation(d.qpos[3:7])
            eta = np.concatenate((d.qpos[:3], rotation_to_euler(R)))
            nu = np.concatenate((R.T @ d.qvel[:3], d.qvel[3:6]))
        else:
            eta = np.zeros(6)
            nu = np.zeros(6)
        return State(t=d.time, eta=eta, nu=nu, q=d.qpos[self._q_adr], qd=d.qvel[self._v_adr],
                     omega=d.act[self._thr_adr], ua=d.act[self._thr_adr + 1])

    def set_state(self, state=None, *, t=None, eta=None, nu=None, q=None, qd=None, omega=None, ua=None):
        """Set any subset of the state (or a whole ``State``); the rest is kept."""
        if state is not None:
            t, eta, nu, q, qd, omega, ua = state.t, state.eta, state.nu, state.q, state.qd, state.omega, state.ua
        d = self.data
        vals = {}
        for name, x, n in (("eta", eta, 6), ("nu", nu, 6), ("q", q, self.n_joints), ("qd", qd, self.n_joints),
                           ("omega", omega, self.n_thrusters), ("ua", ua, self.n_thrusters)):
            if x is not None:
                vals[name] = _vector(x, n, f"set_state: {name}")
        if not self._free:
            for name in ("eta", "nu"):
                if name in vals and np.any(vals[name]):
                    raise ValueError(f"set_state: {name} = {vals[name].tolist()} but the vehicle is welded "
                                     f"to the world (fixed_base=True); only zeros are possible")
        if t is not None:
            if not np.isfinite(t):
                raise ValueError(f"set_state: t = {t} is not finite")
            d.time = float(t)
        if self._free:
            if "eta" in vals:
                d.qpos[:3] = vals["eta"][:3]
                d.qpos[3:7] = euler_to_quat(vals["eta"][3:])
            if "nu" in vals:
                R = quat_to_rotation(d.qpos[3:7])
                d.qvel[:3] = R @ vals["nu"][:3]
                d.qvel[3:6] = vals["nu"][3:]
        if "q" in vals:
            d.qpos[self._q_adr] = vals["q"]
        if "qd" in vals:
            d.qvel[self._v_adr] = vals["qd"]
        if "omega" in vals:
            d.act[self._thr_adr] = vals["omega"]
        if "ua" in vals:
            d.act[self._thr_adr + 1] = vals["ua"]
        with self.layer.callbacks():
            mujoco.mj_forward(self.model, d)

    def reset(self):
        """Back to the model's reference state at t = 0, still water kept as configured."""
        self.layer.forget(self.data)
        mujoco.mj_resetData(self.model, self.data)
        self._inputs = (np.zeros(self.n_joints), np.zeros(self.n_thrusters), np.zeros(6))
        with self.layer.callbacks():
            mujoco.mj_forward(self.model, self.data)

    @property
    def inputs(self):
        """(tau, voltage, wrench) of the last step / forward / accelerations call."""
        return self._inputs

    def set_current(self, current):
        """A constant world-frame velocity, a ``urvm_mj.hydro.Current`` or ``fn(t) -> (v_f, a_f)``."""
        self.layer.current = as_current(current)

    @property
    def current(self):
        return self.layer.current

    # -- stepping ---------------------------------------------------------------------------
    def _apply_inputs(self, tau, voltage, wrench):
        tau = _vector(tau, self.n_joints, "tau (joint torques, N m)")
        voltage = _vector(voltage, self.n_thrusters, "voltage (thruster armature voltages, V)")
        wrench = _vector(wrench, 6, "wrench (body-frame [X Y Z K M N] at the vehicle CoM)")
        d = self.data
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self._v_adr] = tau
        d.ctrl[:] = 0.0
        d.ctrl[self._thr_act] = voltage
        self.layer.wrench = wrench
        self._inputs = (tau, voltage, wrench)

    def step(self, tau=None, voltage=None, wrench=None, n=1):
        """Advance n steps holding the inputs (zero where None); returns the new State."""
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer number of steps, got {n!r}")
        self._apply_inputs(tau, voltage, wrench)
        m, d = self.model, self.data
        bad = mujoco.mjtWarning.mjWARN_BADQACC
        with self.layer.callbacks(), np.errstate(all="ignore"):   # divergence is reported, not warned
            if self.backend == "native":
                good = self.layer.step_n(m, d, int(n))   # the n steps in C; stops at a non-finite one
                if good < n:
                    raise SimulationDiverged(d.time + m.opt.timestep, self.state,
                                             "non-finite accelerations or state")
            else:
                self._step_n(m, d, int(n), bad)
        return self.state

    def _step_n(self, m, d, n, bad):
        for _ in range(n):
            last = (d.time, d.qpos.copy(), d.qvel.copy(), d.act.copy())
            warned = d.warning[bad].number
            mujoco.mj_step(m, d)
            if d.warning[bad].number != warned or not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
                                                       and np.all(np.isfinite(d.act))):
                t_bad = d.time
                d.time, d.qpos[:], d.qvel[:], d.act[:] = last
                last_state = self.state
                raise SimulationDiverged(t_bad, last_state, "non-finite accelerations or state")

    def forward(self, tau=None, voltage=None, wrench=None):
        """Evaluate MuJoCo's forward dynamics at the current state with these inputs (no advance)."""
        self._apply_inputs(tau, voltage, wrench)
        with self.layer.callbacks():
            mujoco.mj_forward(self.model, self.data)
        if not np.all(np.isfinite(self.data.qacc)):
            raise SimulationDiverged(self.data.time, self.state, "non-finite accelerations")

    def accelerations(self, tau=None, voltage=None, wrench=None) -> Accelerations:
        """nu_dot, qdd, omega_dot, ua_dot at the current state without advancing."""
        self.forward(tau, voltage, wrench)
        d = self.data
        if self._free:
            R = quat_to_rotation(d.qpos[3:7])
            v = R.T @ d.qvel[:3]
            w = d.qvel[3:6]
            nu_dot = np.concatenate((R.T @ d.qacc[:3] - np.cross(w, v), d.qacc[3:6]))
        else:
            nu_dot = np.zeros(6)
        return Accelerations(nu_dot=nu_dot, qdd=d.qacc[self._v_adr].copy(),
                             omega_dot=d.act_dot[self._thr_adr].copy(), ua_dot=d.act_dot[self._thr_adr + 1].copy())

    # -- outputs ----------------------------------------------------------------------------
    def end_effector(self):
        """World position of the ``end_effector`` site."""
        s = self.hydro.end_effector_site_id
        if s < 0:
            raise ValueError(f"{self.source}: the model has no site named 'end_effector'")
        return self.data.site_xpos[s].copy()

    def thrust(self):
        """Per-thruster thrust (N) at the current state (the actuator forces MuJoCo applies)."""
        return self.data.actuator_force[self._thr_act].copy()

    def kinetic_energy(self):
        """1/2 sum_i (nu_i^T M_RB,i nu_i + nu_r,i^T M_A,i nu_r,i): rigid plus added mass relative to the water."""
        m, d = self.model, self.data
        ke = 0.0
        for b in range(1, m.nbody):
            R, J = self.layer.body_jacobian(m, d, b)
            nu = J @ d.qvel
            ke += 0.5 * nu @ self._rigid[b] @ nu
            bh = self._hydro_of.get(b)
            if bh is not None and self.layer.added_mass:
                v_f, _ = self.layer.current_body(d, R)
                nu_r = nu - np.concatenate((v_f, np.zeros(3)))
                ke += 0.5 * nu_r @ bh.added_mass @ nu_r
        return float(ke)

    def _body_acc(self, b, R, J, nu):
        return J @ self.data.qacc + self.layer.body_bias(self.model, self.data, b, R, nu)

    def hydro_wrenches(self, *, evaluate=True):
        """{body: {"added_mass", "drag", "buoyancy"}: body-frame wrench at the body origin} at the
        current state and last inputs; "added_mass" includes its acceleration term -M_A nu_dot.
        ``evaluate=False``: the data was just evaluated (``forward``) at this state; don't redo it."""
        if evaluate:
            self.forward(*self._inputs)
        m, d = self.model, self.data
        out = {}
        for bh in self.hydro.bodies:
            R, J = self.layer.body_jacobian(m, d, bh.body_id)
            nu, terms = self.layer.body_terms(m, d, bh, R, J)
            if "added_mass" in terms:
                terms["added_mass"] = terms["added_mass"] - bh.added_mass @ (J @ d.qacc)
            out[bh.name] = terms
        return out

    def coupling_wrench(self, *, evaluate=True):
        """The wrench the arm exerts on the vehicle (eq 3.46-3.49): body frame, at the vehicle CoM,
        Fossen order, at the current state and last inputs. Computed as minus the Newton-Euler
        balance of the arm's bodies (inertial minus gravity and fluid forces), so it includes the
        joint-1 motor reaction and every hydrodynamic load the arm passes on.
        ``evaluate=False``: the data was just evaluated (``forward``) at this state; don't redo it."""
        if evaluate:
            self.forward(*self._inputs)
        m, d = self.model, self.data
        vb = self.hydro.vehicle_body_id
        R0 = d.xmat[vb].reshape(3, 3)
        g = m.opt.gravity
        total = np.zeros(6)
        for b in self._arm_bodies:
            R, J = self.layer.body_jacobian(m, d, b)
            nu = J @ d.qvel
            acc = self._body_acc(b, R, J, nu)
            M = self._rigid[b]
            f = M @ acc - coriolis_wrench(M, nu)
            fg = m.body_mass[b] * (R.T @ g)
            f = f - np.concatenate((fg, np.cross(m.body_ipos[b], fg)))
            bh = self._hydro_of.get(b)
            if bh is not None:
                _, terms = self.layer.body_terms(m, d, bh, R, J)
                if terms:
                    f = f - sum(terms.values())
                if self.layer.added_mass:
                    f = f + bh.added_mass @ (J @ d.qacc)
            R0i = R0.T @ R
            p = R0.T @ (d.xpos[b] - d.xipos[vb])
            fl = R0i @ f[:3]
            total += np.concatenate((fl, R0i @ f[3:] + np.cross(p, fl)))
        return -total
