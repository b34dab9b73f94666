"""``URVMPhysics``: dm_control's ``mujoco.Physics`` over a ``urvm_mj.Plant``'s own MjModel/MjData.

dm_control's ``control.Environment`` calls ``task.before_step`` once per control step and then
``physics.step(n_sub_steps)``. Here ``step`` is the Plant's step, one physics substep at a time,
so the hydrodynamic layer (exact added mass, drag, buoyancy, current) and the Healey thruster
states act at every substep, exactly as in ``Plant.step``. The task says what the inputs are with
``set_inputs``: each of tau (joint torques, N m), voltage (thruster voltages, V) and wrench (body
wrench at the vehicle CoM) is either an array held for the whole control step or a callable
``f(physics) -> array`` evaluated before every substep (a pilot's torque profile of time, a
low-level thruster controller reading the propeller rates).

The fast path (``set_compiled_inputs``): when the native library is built, the Plant runs the
native backend and the task's joint torques are a built-in pilot profile (``PiecewiseTorque``,
``SinusoidTorque``), held torques or none, with held voltages or a ``loop.Drive`` (the thruster
driver on a wrench or thrust demand), ``step(n)`` runs the n substeps in the compiled closed loop
(``urvm_mj.loop``, no Python per substep, the GIL released): the same steps as the Python path
(the pilot and the driver evaluated at every substep), the driver being the compiled one (equal to
the Python ``ThrusterDriver`` to ~1e-12). A user callable pilot goes through the Python path.
One ``NativeLoop`` per physics, built lazily: it points into this Plant's MjData, so copies,
unpickled physics and new pilots get their own.

No model is compiled here: the Physics wraps the Plant's own model and data, whose hydrodynamic
layer is registered with the callback dispatcher (``urvm_mj.plant.dispatch``); every MuJoCo
computation below runs inside ``urvm_mj.plant.layer.callbacks()``, which raises what user code
raised inside it.
"""
import copy
import threading

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control

from ..checks import count
from ..loop import Drive, compiled_reason, raise_failure
from ..loop import compiled_loop as cl
from ..plant import Plant, SimulationDiverged
from ..plant.layer import callbacks
from ..scenarios import PiecewiseTorque, SinusoidTorque
from ..state import quat_to_rotation, unit_quaternion

LOOPS = (None, "native", "python")
N_TOTAL = 2**62          # the compiled loop's step budget: an env never reaches it


_HELD = "held torques"


def _constant(pilot):
    """Held joint torques (an array, not a profile of time)."""
    return isinstance(pilot, (np.ndarray, list, tuple))


EnvDrive = Drive     # the name the tasks use; a loop.Drive copies and pickles itself (loop/drive.py)


class URVMPhysics(dm_mujoco.Physics):
    """A dm_control Physics whose ``step`` is ``Plant.step``. Named access works as usual
    (``physics.named.data.qpos['vehicle']``, ``physics.named.data.act['surge_port']``)."""

    def __init__(self, plant=None, loop=None):
        """loop: None (the compiled loop when it can take the task's inputs, see
        ``set_compiled_inputs``), "native" (compiled or an error saying why not) or "python"."""
        if plant is None:
            plant = Plant()
        if not isinstance(plant, Plant):
            raise TypeError(f"URVMPhysics needs a urvm_mj.Plant, got {type(plant).__name__}")
        if loop not in LOOPS:
            raise ValueError(f"URVMPhysics: loop must be None, 'native' or 'python', got {loop!r}")
        self._plant = plant
        self._inputs = (None, None, None)
        self.loop = loop
        self._compiled = None      # (pilot, voltages, drive) of set_compiled_inputs, or None
        self._loop = None          # the NativeLoop: built lazily, owned by this physics alone
        self._loop_key = None
        self._plant_reason = None  # compiled_reason of the plant, once
        self._dof_adr = plant.dof_adr
        self._tau_time = None      # the plant time at which the loop's tau_out is the pilot's torque
        self.derived = {}          # what tasks make once from this plant (urvm_mj.env.observe); not copied
        super().__init__(wrapper.MjData(plant.data))

    @classmethod
    def from_plant(cls, plant):
        return cls(plant)

    @property
    def plant(self):
        return self._plant

    # -- inputs -----------------------------------------------------------------------------
    def set_inputs(self, tau=None, voltage=None, wrench=None):
        """Inputs for the following ``step`` calls: arrays (held) or callables of the physics
        (evaluated before every substep); None = zeros. Shapes are checked by the Plant.
        Replaces inputs given with ``set_compiled_inputs``."""
        self._inputs = (tau, voltage, wrench)
        self._compiled = None

    def compiled_reason(self, pilot=None):
        """"" when ``set_compiled_inputs(pilot=pilot, ...)`` runs the compiled loop, else why not."""
        if self.loop == "python":
            return "loop='python' asked for"
        if not (pilot is None or type(pilot) in (PiecewiseTorque, SinusoidTorque) or _constant(pilot)):
            why = (f"the pilot {pilot!r} is a user callable (the compiled loop evaluates the built-in "
                   f"PiecewiseTorque / SinusoidTorque profiles, a constant or none)")
        else:
            if self._plant_reason is None:      # the library and the plant's backend do not change
                self._plant_reason = compiled_reason(self._plant)
            why = self._plant_reason
        if why and self.loop == "native":
            raise ValueError(f"URVMPhysics(loop='native'): the compiled loop cannot take this: {why}")
        return why

    def set_compiled_inputs(self, pilot=None, *, voltage=None, drive=None):
        """Inputs for the following ``step`` calls through the compiled loop: the joint torques
        ``pilot`` (a built-in profile tau(t), evaluated at every substep; held torques, an array; or
        None: zeros) and either held thruster ``voltage`` (V) or a ``drive`` (``loop.Drive``, its
        ``demand`` read at every ``step`` call; the driver runs at every substep). Needs
        ``compiled_reason(pilot) == ""``. Replaces inputs given with ``set_inputs``."""
        p = self._plant
        held = self._compiled
        if held is None or held[0] is not pilot or held[2] is not drive:     # else checked already
            why = self.compiled_reason(pilot)
            if why:
                raise ValueError(f"set_compiled_inputs: the compiled loop cannot take this: {why}")
        if _constant(pilot):
            tau = np.array(pilot, dtype=float)
            if tau.shape != (p.n_joints,) or not np.all(np.isfinite(tau)):
                raise ValueError(f"set_compiled_inputs: held joint torques must be {p.n_joints} finite "
                                 f"numbers (N m), got {pilot!r}")
            pilot = tau
        if drive is not None:
            if voltage is not None:
                raise ValueError("set_compiled_inputs: give voltage or drive, not both")
            if not isinstance(drive, Drive) or drive.hold != 1:
                raise ValueError(f"set_compiled_inputs: drive must be a urvm_mj.loop.Drive with hold=1 "
                                 f"(it runs at every substep), got {drive!r}")
            if drive.driver.thrusters.n != p.n_thrusters:
                raise ValueError(f"set_compiled_inputs: the drive has {drive.driver.thrusters.n} thrusters, "
                                 f"the plant {p.n_thrusters}")
        else:
            v = np.zeros(p.n_thrusters) if voltage is None else np.array(voltage, dtype=float)
            if v.shape != (p.n_thrusters,) or not all(abs(x) <= 1e10 for x in v.tolist()):   # NaN fails
                raise ValueError(f"set_compiled_inputs: voltage must be {p.n_thrusters} finite thruster "
                                 f"voltages (V) within 1e10, got {voltage!r}")
            voltage = v
        self._compiled = (pilot, voltage, drive)

    def _native_loop(self):
        """The NativeLoop for the compiled inputs, (re)built when the pilot, the drive's compiled
        driver or the plant's MjData is not the one it was built for (after a copy, an unpickle, a
        new episode's pilot)."""
        pilot, _, drive = self._compiled
        p = self._plant
        nd = drive.compiled() if drive is not None else None
        held = _constant(pilot)    # held torques: one table row, written in place at every step
        key = self._loop_key       # held objects: none of them can be freed and its id reused
        if self._loop is not None and key[1] is p.data and key[2] is nd and (
                key[0] is pilot or (held and key[0] is _HELD)):
            if held:
                self._loop.pilot_array[:] = pilot
            return self._loop
        self._loop = None
        p.forward()      # zero inputs where the loop writes none (motor ctrl, vehicle dofs, wrench)
        buf = cl.pilot_buffer(pilot, p.n_joints, None)
        if nd is None:
            loop = cl.NativeLoop(p, n_total=N_TOTAL, record_every=0, pilot=buf, volt_kind=cl.VOLT_HELD)
        else:
            kind = cl.VOLT_WRENCH if drive.kind == "wrench" else cl.VOLT_THRUST
            loop = cl.NativeLoop(p, n_total=N_TOTAL, record_every=0, pilot=buf, volt_kind=kind,
                                 ctl=nd.handle, hold=1, with_u0=drive.shroud_speeds)
        self._loop, self._loop_key = loop, (_HELD if held else pilot, p.data, nd)
        return loop

    def pilot_torque(self):
        """The pilot's torques at the current time as the compiled loop evaluated them after the
        last ``step`` (None when no compiled step ended at this time)."""
        if self._compiled is None or self._tau_time is None or self._tau_time != self.data.time:
            return None
        return self._loop.tau_out[:self._plant.n_joints].copy()

    def set_control(self, control):
        """The MJCF actuator vector ``ctrl`` (joint motors tau1..tau3 in N m, then thruster
        voltages in V, in the model's actuator order) held for the next ``step`` calls."""
        raw = np.asarray(control)
        if raw.dtype.kind not in "biuf":     # complex, strings: never coerced (float() drops imag)
            raise ValueError(f"set_control: actuator values must be real numbers, got {raw.dtype} "
                             f"values {raw.tolist()!r}")
        c = raw.astype(float).reshape(-1)
        if c.shape != (self.model.nu,):
            names = ", ".join(self.model.id2name(i, "actuator") for i in range(self.model.nu))
            raise ValueError(f"set_control: expected {self.model.nu} actuator values ({names}), "
                             f"got {c.size}")
        self.set_inputs(tau=c[self._motor_ids()], voltage=c[self._plant._thr_act])

    def _motor_ids(self):
        m = self.model.ptr
        joints = self._plant.hydro.arm_joint_ids
        motor_of = {int(m.actuator_trnid[a, 0]): a for a in range(m.nu)
                    if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT}
        missing = [name for name, j in zip(self._plant.joint_names, joints) if j not in motor_of]
        if missing:
            raise ValueError(f"set_control: joints {missing} have no motor actuator in the MJCF; "
                             f"use set_inputs(tau=...)")
        return np.array([motor_of[j] for j in joints], dtype=int)

    def _resolve(self, x):
        return x(self) if callable(x) else x

    # -- stepping ---------------------------------------------------------------------------
    def step(self, nstep=1):
        """``nstep`` Plant steps with the inputs of ``set_inputs`` (or of ``set_compiled_inputs``,
        in the compiled loop); then (dm_control's ``legacy_step``, the default) one forward
        evaluation so every derived quantity (site positions, forces) belongs to the new state. A
        diverged simulation raises ``dm_control.rl.control.PhysicsError`` (from the Plant's
        ``SimulationDiverged``)."""
        p = self._plant
        try:
            if self._compiled is not None:
                # legacy_step's forward runs in C at the end of the loop (no Python between them)
                self._step_compiled(nstep if type(nstep) is int and nstep >= 1
                                    else count(nstep, "step: n (number of steps)", minimum=1))
                return
            elif any(callable(x) for x in self._inputs):
                for _ in range(int(nstep)):
                    p.step(*(self._resolve(x) for x in self._inputs))
            else:
                p.step(*self._inputs, n=nstep)
        except SimulationDiverged as e:
            raise control.PhysicsError(str(e)) from e
        if self.legacy_step:
            self.forward()

    def _step_compiled(self, nstep):
        loop = self.compiled_loop()
        self.compiled_done(loop, loop.run(loop.k + nstep))

    def compiled_loop(self):
        """The compiled loop with this step's inputs written, ready to run (``urvm_mj.env.batch_env`` runs
        several in one foreign call); ``compiled_done`` after it ran. None without compiled inputs."""
        if self._compiled is None:
            return None
        loop = self._native_loop()
        _, volts, drive = self._compiled
        if drive is None:
            loop.volts[:] = volts
        else:
            loop.cmd[:] = drive.demand
        self._tau_time = None
        loop.forward_after = self.legacy_step      # legacy_step's forward, in C after the substeps
        return loop

    def compiled_done(self, loop, why):
        """After ``loop`` ran this step with result ``why``: the plant's held inputs, and the failure
        raised as ``Plant.step`` raises it (SimulationDiverged: a PhysicsError in ``step``)."""
        p = self._plant
        # the plant's inputs as its last step held them (Plant.inputs: hydro_wrenches and copies read them)
        p.hold_inputs(p.data.qfrc_applied[self._dof_adr], loop.volts.copy())
        if why != cl.WHY_OK:
            try:
                raise_failure(p, loop, why, drive=self._compiled[2])
            except SimulationDiverged as e:
                raise control.PhysicsError(str(e)) from e
        self._tau_time = p.data.time

    def forward(self):
        with self._plant.guard, callbacks(), self.check_invalid_state():
            mujoco.mj_forward(self.model.ptr, self.data.ptr)

    def reset(self, keyframe_id=None):
        """Back to the model's reference state at t = 0 (the Plant's reset); inputs to zero."""
        if keyframe_id is not None:
            raise ValueError("URVMPhysics.reset: keyframes are not supported; set the state with "
                             "physics.plant.set_state(...) inside reset_context()")
        self._inputs = (None, None, None)
        self._compiled = None
        self._tau_time = None
        self._plant.reset()

    def after_reset(self):
        with self.model.disable("actuation"):
            self.forward()

    # -- copies -----------------------------------------------------------------------------
    # dm_control's Physics pickles its MjData alone; here the state is the Plant (its hydrodynamic
    # layer, thruster states, current, the plugin's own data), so copies carry a copy of the Plant.
    # The compiled loop is never copied (it points into this Plant's MjData): a copy builds its own.
    def __getstate__(self):
        return {"plant": self._plant, "inputs": self._inputs, "compiled": self._compiled, "loop": self.loop}

    def __setstate__(self, state):
        if not hasattr(self, "_contexts_lock"):     # made in Physics.__new__, which unpickling may skip
            self._contexts_lock = threading.Lock()
        URVMPhysics.__init__(self, state["plant"], state.get("loop"))
        self._inputs = state["inputs"]
        self._compiled = state.get("compiled")

    def copy(self, share_model=False):
        """An independent physics over a deep copy of the Plant (same state, steps bit-identically;
        inputs set with ``set_inputs`` are kept). The copy always has its own model: a Plant owns
        its MjModel and plugin state, so ``share_model`` (dm_control's optimisation for callers
        such as inverse kinematics) cannot be honoured and is not needed for a correct copy."""
        new = URVMPhysics(copy.deepcopy(self._plant), self.loop)
        new._inputs = self._inputs
        if self._compiled is not None:     # the drive's observer state is copied, never shared
            pilot, volts, drive = self._compiled
            new._compiled = (pilot, volts, None if drive is None else copy.deepcopy(drive))
        return new

    def __copy__(self):
        return self.copy()     # never two physics stepping one Plant

    # -- what a vehicle measures ------------------------------------------------------------
    def vehicle_quaternion(self):
        """Attitude quaternion [w x y z] (body to world), normalised."""
        if not self._plant._free:
            return np.array([1.0, 0.0, 0.0, 0.0])
        return unit_quaternion(self.data.qpos[3:7])

    def vehicle_rotation(self):
        return quat_to_rotation(self.vehicle_quaternion())

    def propeller_rates(self):
        """Omega (rad/s) of every thruster, in ``plant.thruster_names`` order."""
        return self.data.act[self._plant._thr_adr].copy()

    def end_effector(self):
        return self._plant.end_effector()
