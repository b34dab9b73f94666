"""``URVMPhysics``: dm_control's ``mujoco.Physics`` over a ``urvm_mj.Plant``'s own MjModel/MjData.

dm_control's ``control.Environment`` calls ``task.before_step`` once per control step and then
``physics.step(n_sub_steps)``. Here ``step`` is the Plant's step, one physics substep at a time,
so the hydrodynamic layer (exact added mass, drag, buoyancy, current) and the Healey thruster
states act at every substep, exactly as in ``Plant.step``. The task says what the inputs are with
``set_inputs``: each of tau (joint torques, N m), voltage (thruster voltages, V) and wrench (body
wrench at the vehicle CoM) is either an array held for the whole control step or a callable
``f(physics) -> array`` evaluated before every substep (a pilot's torque profile of time, a
low-level thruster controller reading the propeller rates).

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

from ..plant import Plant, SimulationDiverged
from ..plant.layer import callbacks
from ..state import quat_to_rotation


class URVMPhysics(dm_mujoco.Physics):
    """A dm_control Physics whose ``step`` is ``Plant.step``. Named access works as usual
    (``physics.named.data.qpos['vehicle']``, ``physics.named.data.act['surge_port']``)."""

    def __init__(self, plant=None):
        if plant is None:
            plant = Plant()
        if not isinstance(plant, Plant):
            raise TypeError(f"URVMPhysics needs a urvm_mj.Plant, got {type(plant).__name__}")
        self._plant = plant
        self._inputs = (None, None, None)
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
        (evaluated before every substep); None = zeros. Shapes are checked by the Plant."""
        self._inputs = (tau, voltage, wrench)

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
        """``nstep`` Plant steps with the inputs of ``set_inputs``; then (dm_control's
        ``legacy_step``, the default) one forward evaluation so every derived quantity (site
        positions, forces) belongs to the new state. A diverged simulation raises
        ``dm_control.rl.control.PhysicsError`` (from the Plant's ``SimulationDiverged``)."""
        p = self._plant
        try:
            if any(callable(x) for x in self._inputs):
                for _ in range(int(nstep)):
                    p.step(*(self._resolve(x) for x in self._inputs))
            else:
                p.step(*self._inputs, n=nstep)
        except SimulationDiverged as e:
            raise control.PhysicsError(str(e)) from e
        if self.legacy_step:
            self.forward()

    def forward(self):
        with callbacks(), self.check_invalid_state():
            mujoco.mj_forward(self.model.ptr, self.data.ptr)

    def reset(self, keyframe_id=None):
        """Back to the model's reference state at t = 0 (the Plant's reset); inputs to zero."""
        if keyframe_id is not None:
            raise ValueError("URVMPhysics.reset: keyframes are not supported; set the state with "
                             "physics.plant.set_state(...) inside reset_context()")
        self._inputs = (None, None, None)
        self._plant.reset()

    def after_reset(self):
        with self.model.disable("actuation"):
            self.forward()

    # -- copies -----------------------------------------------------------------------------
    # dm_control's Physics pickles its MjData alone; here the state is the Plant (its hydrodynamic
    # layer, thruster states, current, the plugin's own data), so copies carry a copy of the Plant.
    def __getstate__(self):
        return {"plant": self._plant, "inputs": self._inputs}

    def __setstate__(self, state):
        if not hasattr(self, "_contexts_lock"):     # made in Physics.__new__, which unpickling may skip
            self._contexts_lock = threading.Lock()
        URVMPhysics.__init__(self, state["plant"])
        self._inputs = state["inputs"]

    def copy(self, share_model=False):
        """An independent physics over a deep copy of the Plant (same state, steps bit-identically;
        inputs set with ``set_inputs`` are kept). The copy always has its own model: a Plant owns
        its MjModel and plugin state, so ``share_model`` (dm_control's optimisation for callers
        such as inverse kinematics) cannot be honoured and is not needed for a correct copy."""
        new = URVMPhysics(copy.deepcopy(self._plant))
        new._inputs = self._inputs
        return new

    def __copy__(self):
        return self.copy()     # never two physics stepping one Plant

    # -- what a vehicle measures ------------------------------------------------------------
    def vehicle_quaternion(self):
        """Attitude quaternion [w x y z] (body to world), normalised."""
        if not self._plant._free:
            return np.array([1.0, 0.0, 0.0, 0.0])
        q = self.data.qpos[3:7]
        return q / np.linalg.norm(q)

    def vehicle_rotation(self):
        return quat_to_rotation(self.vehicle_quaternion())

    def propeller_rates(self):
        """Omega (rad/s) of every thruster, in ``plant.thruster_names`` order."""
        return self.data.act[self._plant._thr_adr].copy()

    def end_effector(self):
        return self._plant.end_effector()
