"""The URVM tasks (dm_control ``base.Task`` subclasses) and their environment factories.

Every task observes what a real vehicle measures (``measurements``): position [x y z] (world,
z down; e.g. USBL + depth), attitude as a quaternion [w x y z] and as ZYX Euler angles
[phi theta psi] (AHRS), body velocities nu = [u v w p q r] (DVL + gyros), joint positions and
rates, propeller rates Omega (tachometers). The thrusters' axial inflow u_a is a plant state
but is not measurable, so it is not observed.

Actions are checked, never clipped: an action of the wrong shape, with a NaN/inf or outside
the action spec raises ``ValueError`` naming the entry, its value and its bounds, before any
physics runs. Rewards are in [0, 1] per step (products of ``dm_control.utils.rewards.tolerance``
terms; see each task). All randomness comes from the task's seeded ``random`` (a
``numpy.random.RandomState``): the same seed gives bit-identical episodes.

Observations and rewards are computed from MuJoCo's raw state (qpos, qvel, act) by elementwise
formulas that take one state or a batch of them (``batch_observation``, ``batch_reward``: the
batched env, ``urvm_mj.env.batch_env``), so a batch gives the bits of each copy alone. With the native
library built, the station-keeping tasks observe and reward through the formulas' compiled twin
(``urvm_mj.env.observe``) on every path, single env and batch alike.
"""
import collections
import numbers

import mujoco
import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from .. import scenarios
from ..checks import count, scalar, vector
from ..control import Measurement
from ..control import pose_errors_body as pose_error
from ..hydro import Constant
from ..model import URVM
from ..plant import Plant
from ..state import components as _parts
from ..state import free_joint_to_fossen, unit_quaternion
from ..state import ufunc as _ufunc
from . import observe
from .limits import TORQUE_LIMIT, VOLTAGE_LIMIT, steady_thrust, wrench_bounds
from .physics import EnvDrive, URVMPhysics

CONTROL_TIMESTEP = 0.01    # s: 10 physics steps of the Plant's 1 ms
DEFAULT_TIME_LIMIT = {"station_keeping": 10.0, "station_keeping_wrench": 10.0, "reach": 5.0}

# Reward shaping (tolerance: 1 inside the bounds, 0.1 at `margin` beyond them, gaussian).
POSITION_TOLERANCE, POSITION_MARGIN = 0.01, 0.1      # m
ATTITUDE_TOLERANCE, ATTITUDE_MARGIN = np.deg2rad(1.0), 0.1   # rad
REACH_TOLERANCE, REACH_MARGIN = 0.02, 0.3            # m


def _check_action(action, spec, labels):
    """The action as floats, or a ValueError naming the entry (``labels()``: the entries' names)."""
    raw = np.asarray(action)
    if raw.dtype.kind not in "biuf":     # complex, strings, objects: never coerced (float() drops imag)
        raise ValueError(f"action must be real numbers ({', '.join(labels())}), got {raw.dtype} values "
                         f"{raw.tolist()!r}")
    a = raw.astype(float)
    if a.shape == spec.shape and _within(a, spec.minimum, spec.maximum):
        return a
    labels = labels()
    if a.shape != spec.shape:
        raise ValueError(f"action must have shape {spec.shape} ({', '.join(labels)}), got shape {a.shape}")
    bad = ~np.isfinite(a)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(f"action[{i}] ({labels[i]}) = {a[i]} is not finite")
    out = (a < spec.minimum) | (a > spec.maximum)
    if np.any(out):
        i = int(np.argmax(out))
        raise ValueError(f"action[{i}] ({labels[i]}) = {a[i]:.6g} is outside the action spec "
                         f"[{spec.minimum[i]:.6g}, {spec.maximum[i]:.6g}]")
    return a


def _within(a, lo, hi):
    """lo <= a <= hi everywhere (NaN fails both); a vector's few numbers compared as Python floats
    (faster than numpy's reductions, the same comparisons)."""
    if a.ndim == 1 and lo.shape == a.shape == hi.shape:
        return all(lo_i <= a_i <= hi_i for lo_i, a_i, hi_i in zip(lo.tolist(), a.tolist(), hi.tolist()))
    return bool(np.all((a >= lo) & (a <= hi)))


def raw_state(physics):
    """(qpos, qvel, act) of one physics (1-D copies) or of a sequence of them (stacked, (n, ...))."""
    if isinstance(physics, URVMPhysics):
        d = physics.plant.data
        return d.qpos.copy(), d.qvel.copy(), d.act.copy()
    ds = [ph.plant.data for ph in physics]
    return (np.array([d.qpos for d in ds]), np.array([d.qvel for d in ds]), np.array([d.act for d in ds]))


def _pose(plant, qpos, qvel):
    """(eta, nu, unit quaternion) from the raw state, over leading axes (``free_joint_to_fossen``:
    the formula of ``Plant.state``)."""
    if plant.floating:
        eta, nu = free_joint_to_fossen(qpos[..., :7], qvel[..., :6])
        return eta, nu, unit_quaternion(qpos[..., 3:7])
    lead = qpos.shape[:-1]
    return np.zeros(lead + (6,)), np.zeros(lead + (6,)), _position_attitude(plant, qpos)[1]


def _position_attitude(plant, qpos):
    """(vehicle position = eta[:3], unit quaternion) from qpos, over leading axes: what the
    station-keeping reward needs (no Euler angles)."""
    if plant.floating:
        return qpos[..., :3], unit_quaternion(qpos[..., 3:7])
    lead = qpos.shape[:-1]
    return np.zeros(lead + (3,)), np.broadcast_to([1.0, 0.0, 0.0, 0.0], lead + (4,)).copy()


def _measure(plant, qpos, qvel, act):
    return _measure_pose(plant, qpos, qvel, act)[0]


def _measure_pose(plant, qpos, qvel, act):
    """(the measurements, eta) from the raw state."""
    eta, nu, quat = _pose(plant, qpos, qvel)
    obs = collections.OrderedDict()
    obs["position"] = eta[..., :3]
    obs["orientation"] = quat
    obs["euler"] = eta[..., 3:]
    obs["body_velocity"] = nu
    obs["joint_positions"] = qpos[..., plant.qpos_adr]
    obs["joint_velocities"] = qvel[..., plant.dof_adr]
    obs["propeller_rates"] = act[..., plant.thruster_act_adr]
    return obs, eta


def measurements(physics):
    """The common observations (OrderedDict of float64 arrays) of one physics, or of a sequence of
    physics (copies of one plant) as (n, ...) arrays with the bits of each alone."""
    plant = physics.plant if isinstance(physics, URVMPhysics) else physics[0].plant
    return _measure(plant, *raw_state(physics))


def observed_measurement(obs, t, tau):
    """The controller's ``Measurement`` at time t from an observation (what the vehicle measures) and
    the joint torques ``tau`` it knows are commanded: what the baseline policies control from."""
    return Measurement(t=t, eta=np.concatenate((obs["position"], obs["euler"])), nu=obs["body_velocity"],
                       q=obs["joint_positions"], qd=obs["joint_velocities"], tau=tau,
                       omega=obs["propeller_rates"])


def to_body(quat, v):
    """R(quat)^T v over leading axes (quat a unit [w x y z], body to world), elementwise."""
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    v0, v1, v2 = v[..., 0], v[..., 1], v[..., 2]
    b0 = (1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y + z * w) * v1 + 2 * (x * z - y * w) * v2
    b1 = 2 * (x * y - z * w) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z + x * w) * v2
    b2 = 2 * (x * z + y * w) * v0 + 2 * (y * z - x * w) * v1 + (1 - 2 * (x * x + y * y)) * v2
    return np.stack((b0, b1, b2), axis=-1)


def _norm3(v):
    return np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2])


GAUSSIAN_SCALE = np.sqrt(-2 * np.log(0.1))   # dm_control's gaussian sigmoid, value 0.1 at the margin
_GAUSSIAN_SCALE = float(GAUSSIAN_SCALE)
# the station-keeping reward's numbers, for its compiled twin (urvm_mj.env.observe)
OBSERVE_PARAMS = np.array([POSITION_TOLERANCE, POSITION_MARGIN, ATTITUDE_TOLERANCE, ATTITUDE_MARGIN,
                           _GAUSSIAN_SCALE])


def _tolerance(x, bounds, margin):
    """``dm_control.utils.rewards.tolerance(x, bounds, margin, sigmoid="gaussian")`` with its
    operations on an array (tests/env/test_tasks.py checks the bits against it), without its
    per-call overhead: x a float or an array. A Python float (one state) runs the same operations
    on floats: IEEE arithmetic, the square as d * d (the array square's bits; on a numpy scalar
    ``** 2`` rounds differently now and then) and numpy's exp (its bits for an array element), so
    a lone state gives a batch's bits; anything else is evaluated as an array."""
    lower, upper = bounds
    if type(x) is float:
        if lower <= x <= upper:
            return 1.0
        d = ((lower - x) if x < lower else (x - upper)) / margin * _GAUSSIAN_SCALE
        return float(np.exp(-0.5 * (d * d)))
    a = np.array([x]) if np.ndim(x) == 0 else x
    in_bounds = np.logical_and(lower <= a, a <= upper)
    d = np.where(a < lower, lower - a, a - upper) / margin
    value = np.where(in_bounds, 1.0, np.exp(-0.5 * (d * GAUSSIAN_SCALE) ** 2))
    return float(value[0]) if np.ndim(x) == 0 else value


def _before_each(tasks, physics, actions):
    for i, (t, ph) in enumerate(zip(tasks, physics)):
        try:
            t.before_step(actions[i], ph)
        except Exception as err:
            err.add_note(f"BatchEnv: copy {i}")
            raise


def _stack(dicts):
    return collections.OrderedDict((k, np.array([o[k] for o in dicts])) for k in dicts[0])


def _seed(random):
    """The task's ``random`` option: None (fresh entropy), a seed (a whole number in [0, 2**32)) or
    a ``numpy.random.RandomState``; anything else refused naming ``random`` (numpy would say
    "Cannot cast scalar from dtype('float64')" for 2.5)."""
    if random is None or isinstance(random, np.random.RandomState):
        return random
    if isinstance(random, (bool, np.bool_)) or not isinstance(random, numbers.Integral) \
            or not 0 <= random < 2**32:
        raise ValueError(f"random must be None, a seed (a whole number in [0, 2**32)) or a "
                         f"numpy.random.RandomState, got {type(random).__name__} {random!r}")
    return int(random)


class URVMTask(base.Task):
    """Common part: the current (fixed or drawn per episode) and the measurements.

    current: anything ``Plant.set_current`` takes (None = still water).
    random_current: None, or a maximum speed (m/s): each episode then draws a constant horizontal
      current of speed U(0, max) and heading U(-pi, pi) (overrides ``current``).
    """

    def __init__(self, random=None, current=None, random_current=None):
        super().__init__(random=_seed(random))
        if random_current is not None:
            try:
                random_current = scalar(random_current, "random_current", nonneg=True)
            except ValueError as e:
                raise ValueError(f"{e} (random_current is a maximum speed >= 0 m/s, or None)") from None
        self._current = current
        self._random_current = random_current
        self.episode_current = None

    def _spec(self, key, make):
        """The action spec for ``key`` (what it depends on), made once: it is read at every step."""
        cache = self.__dict__.setdefault("_specs", {})
        if key not in cache:
            cache[key] = make()
        return cache[key]

    def initialize_episode(self, physics):
        if self._random_current is not None:
            speed = self.random.uniform(0.0, self._random_current)
            heading = self.random.uniform(-np.pi, np.pi)
            self.episode_current = Constant((speed * np.cos(heading), speed * np.sin(heading), 0.0))
        else:
            self.episode_current = self._current
        physics.plant.set_current(self.episode_current)
        physics.plant.set_state(t=0.0)   # refresh derived quantities with this episode's current
        super().initialize_episode(physics)

    def get_observation(self, physics):
        return measurements(physics)

    # -- batches (urvm_mj.env.batch_env): copies (tasks[i], physics[i]) of one task ----------------
    @classmethod
    def batch_before_step(cls, tasks, physics, actions):
        """``before_step`` of every copy with its row of ``actions``; an error names the copy."""
        _before_each(tasks, physics, actions)

    @classmethod
    def _batch_actions(cls, tasks, physics, actions):
        """The copies' actions as floats, checked at once (the copies share one action spec); a
        bad one raises ``before_step``'s error naming the copy."""
        spec = tasks[0].action_spec(physics[0])
        a = np.asarray(actions)
        if a.dtype.kind in "biuf":
            a = a.astype(float)
            if _within(a, spec.minimum, spec.maximum):
                return a
        _before_each(tasks, physics, actions)      # raises the bad copy's error, naming it
        raise AssertionError("unreachable: a batch of actions failed the check but no copy's did")

    @classmethod
    def batch_rows(cls, tasks, physics, actions):
        """The compiled batch (``urvm_mj.env.batch_env``): the copies' checked ``actions`` as the rows
        its loops take (their held voltages or their driver's demand, ``hold_row``), or None when
        this class is not stepped that way (this generic form: never). A class that returns rows
        also gives ``hold_row``, ``batch_references`` and ``observes_compiled`` (see StationKeeping)."""
        return None

    @classmethod
    def batch_observation(cls, tasks, physics):
        """The copies' observations as (n, ...) arrays, each row the bits of ``get_observation``
        (this generic form calls it per copy; tasks override it with a vectorised one)."""
        return _stack([t.get_observation(ph) for t, ph in zip(tasks, physics)])

    @classmethod
    def batch_reward(cls, tasks, physics):
        """The copies' rewards (n,), each the bits of ``get_reward``."""
        return np.array([t.get_reward(ph) for t, ph in zip(tasks, physics)], dtype=float)


class StationKeeping(URVMTask):
    """Hold the vehicle's initial pose while the pilot drives the arm.

    Action: the four thruster armature voltages (V), each in [-VOLTAGE_LIMIT, VOLTAGE_LIMIT].
    Pilot: joint torques tau(t) evaluated at every physics substep; ``pilot`` is "thesis"
      (5.3.2: 2.5 N m on joint 1 until t = 2 s, then 0.01 N m), "random" (a sinusoid per joint
      drawn each episode, see ``urvm_mj.scenarios.RANDOM_PILOT_*``), "none", or any callable
      t -> tau (``urvm_mj.scenarios.pilot``).
    Reward: tolerance(|p - p0|, (0, 1 cm), margin 0.1 m) * tolerance(angle(R0^T R), (0, 1 deg),
      margin 0.1 rad): position and full attitude (heading included) of the vehicle.
    Extra observations: pose_error = [R^T (p - p0), wrapped euler - euler0] (body frame, as the
      control series ``error_body``) and pilot_torque = the pilot's tau at the current time
      (the torque the arm's motors are commanded: known on board).
    """

    def __init__(self, random=None, pilot="thesis", current=None, random_current=None):
        super().__init__(random=random, current=current, random_current=random_current)
        self._pilot_option = scenarios.check_pilot(pilot)
        self.pilot = None
        self._compiled = False      # the episode's inputs go through the compiled loop
        self._eta0 = np.zeros(6)
        self._quat0 = np.array([1.0, 0.0, 0.0, 0.0])
        self._ref = np.concatenate((self._eta0, self._quat0))

    def pilot_torque(self, physics):
        if self.pilot is None:   # before the first episode (observation_spec)
            return np.zeros(physics.plant.n_joints)
        tau = physics.pilot_torque()     # the compiled loop's, at the end of its last step
        if tau is not None:
            return tau
        t = physics.time()
        n = physics.plant.n_joints
        return vector(self.pilot(t), n, f"the pilot's joint torques {self.pilot!r}(t={t:g})",
                      default_zero=False)

    def initialize_episode(self, physics):
        self.pilot = scenarios.pilot(self._pilot_option, physics.plant.n_joints, self.random)
        super().initialize_episode(physics)
        s = physics.plant.state
        self._eta0 = s.eta.copy()
        self._quat0 = physics.vehicle_quaternion().copy()
        self._ref = np.concatenate((self._eta0, self._quat0))
        self._compiled = not physics.compiled_reason(self.pilot)
        self._set_inputs(physics, np.zeros(physics.plant.n_thrusters))

    def _set_inputs(self, physics, voltage):
        """The pilot at every substep with held voltages: compiled when the physics can take the
        pilot, else the pilot called per substep (a user callable)."""
        if self._compiled:
            physics.set_compiled_inputs(self.pilot, voltage=voltage)
        else:
            physics.set_inputs(tau=self.pilot_torque, voltage=voltage)

    # -- action -----------------------------------------------------------------------------
    def action_labels(self, physics):
        return tuple(f"{n} voltage (V)" for n in physics.plant.thruster_names)

    def action_spec(self, physics):
        h = physics.plant.n_thrusters
        return self._spec((h,), lambda: specs.BoundedArray((h,), float, np.full(h, -VOLTAGE_LIMIT),
                                                           np.full(h, VOLTAGE_LIMIT), name="voltage"))

    def before_step(self, action, physics):
        self.hold_row(physics, _check_action(action, self.action_spec(physics),
                                             lambda: self.action_labels(physics)))

    def hold_row(self, physics, row):
        """Hold a checked action's loop row (here the thruster voltages) for the next step."""
        self._set_inputs(physics, row)

    # -- observation, reward ----------------------------------------------------------------
    def pose_error(self, physics):
        eta, _, _ = _pose(physics.plant, physics.plant.data.qpos, physics.plant.data.qvel)
        return pose_error(eta, self._eta0)

    @staticmethod
    def _observe(plant, raw, eta0, tau):
        obs, eta = _measure_pose(plant, *raw)
        obs["pose_error"] = pose_error(eta, eta0)
        obs["pilot_torque"] = tau
        return obs

    def _compiled_row(self, physics):
        """(the compiled observation row at the physics' state, its keys), or None without the
        native library (``urvm_mj.env.observe``; these formulas are its reference)."""
        ob = observe.observer(physics, OBSERVE_PARAMS)
        return None if ob is None else (ob.row(self._ref, self.pilot_torque(physics)), ob.keys)

    def get_observation(self, physics):
        seen = self._compiled_row(physics)
        if seen is not None:
            return observe.split(*seen)[0]
        return self._observe(physics.plant, raw_state(physics), self._eta0, self.pilot_torque(physics))

    @staticmethod
    def _errors(position, quat, eta0, quat0):
        e, e0, q, q0 = _parts(position), _parts(eta0), _parts(quat), _parts(quat0)
        dx, dy, dz = e[0] - e0[0], e[1] - e0[1], e[2] - e0[2]
        dp = _ufunc(np.sqrt, dx * dx + dy * dy + dz * dz)
        dq = abs(q[0] * q0[0] + q[1] * q0[1] + q[2] * q0[2] + q[3] * q0[3])
        return dp, 2.0 * _ufunc(np.arccos, min(dq, 1.0) if isinstance(dq, float) else np.minimum(dq, 1.0))

    def errors(self, physics):
        """(position error norm in m, attitude error angle in rad) from the initial pose."""
        position, quat = _position_attitude(physics.plant, physics.plant.data.qpos)
        return tuple(float(e) for e in self._errors(position, quat, self._eta0, self._quat0))

    @classmethod
    def _reward(cls, plant, qpos, eta0, quat0):
        position, quat = _position_attitude(plant, qpos)
        dp, da = cls._errors(position, quat, eta0, quat0)
        return (_tolerance(dp, (0.0, POSITION_TOLERANCE), POSITION_MARGIN)
                * _tolerance(da, (0.0, ATTITUDE_TOLERANCE), ATTITUDE_MARGIN))

    def get_reward(self, physics):
        seen = self._compiled_row(physics)
        if seen is not None:
            return float(seen[0][-1])
        return self._reward(physics.plant, physics.plant.data.qpos, self._eta0, self._quat0)

    @classmethod
    def batch_rows(cls, tasks, physics, actions):
        if cls.before_step is not StationKeeping.before_step:
            return None
        return cls._batch_actions(tasks, physics, actions)

    @classmethod
    def batch_before_step(cls, tasks, physics, actions):
        rows = cls.batch_rows(tasks, physics, actions)
        if rows is None:
            return super().batch_before_step(tasks, physics, actions)
        for t, ph, r in zip(tasks, physics, rows):
            t.hold_row(ph, r)

    @classmethod
    def batch_references(cls, tasks):
        """The copies' episode references for the compiled observation: [eta0, quat0] rows (n, 10)."""
        return np.array([t._ref for t in tasks])

    @classmethod
    def observes_compiled(cls):
        """Whether the compiled batch may observe and reward the copies itself (not when a subclass
        observes or rewards otherwise)."""
        return (cls.get_observation is StationKeeping.get_observation
                and cls.get_reward is StationKeeping.get_reward)

    @classmethod
    def batch_observation(cls, tasks, physics):
        if cls.get_observation is not StationKeeping.get_observation or \
                observe.observer(physics[0], OBSERVE_PARAMS) is not None:     # per copy (compiled)
            return super().batch_observation(tasks, physics)
        tau = np.array([t.pilot_torque(ph) for t, ph in zip(tasks, physics)])
        return cls._observe(physics[0].plant, raw_state(physics), np.array([t._eta0 for t in tasks]), tau)

    @classmethod
    def batch_reward(cls, tasks, physics):
        if cls.get_reward is not StationKeeping.get_reward or \
                observe.observer(physics[0], OBSERVE_PARAMS) is not None:
            return super().batch_reward(tasks, physics)
        qpos = np.array([ph.plant.data.qpos for ph in physics])
        return cls._reward(physics[0].plant, qpos, np.array([t._eta0 for t in tasks]),
                           np.array([t._quat0 for t in tasks]))


class StationKeepingWrench(StationKeeping):
    """``station_keeping`` with a body-wrench action [X, Y, N] (N, N, N m) that goes through the
    thruster allocation and the model-based thruster controller of ``urvm_mj.control``
    (``ThrusterDriver``, run at every physics substep: it is the vehicle's low-level loop; it
    reads the measured propeller rates and body velocity, from which the shrouds' axial speeds
    u0 of eq 4.44 follow, the current being unknown to it).

    Bounds: ``wrench_bounds`` of the driver's allocation with each thruster's steady thrust at
    VOLTAGE_LIMIT in still water (thesis vehicle, even split: X, Y in +/-14.54 N, N in
    +/-4.36 N m): every action in the spec is deliverable in steady state. The driver is built
    from ``model`` (default ``URVM.thesis().estimated()``, the controller's imperfect knowledge)
    with ``allocation``, voltage_limit = VOLTAGE_LIMIT and period = the physics timestep, as a
    ``loop.Drive``: on the compiled path its compiled form runs inside the C loop at every substep
    (equal to the Python ``ThrusterDriver`` to ~1e-12), else the Python driver is called per substep.
    Reward and observations as station_keeping.
    """

    AXES = (0, 1, 5)

    def __init__(self, random=None, pilot="thesis", current=None, random_current=None, model=None,
                 allocation="even"):
        super().__init__(random=random, pilot=pilot, current=current, random_current=random_current)
        self.model = URVM.thesis().estimated() if model is None else model
        self.allocation = allocation
        self.drive = None
        self._wrench = np.zeros(6)
        self._bounds = None

    @property
    def driver(self):
        """The Python ``ThrusterDriver`` (its allocation, bounds; the Python path's driver)."""
        return None if self.drive is None else self.drive.driver

    def wrench_bounds(self, physics):
        if self._bounds is None:
            self.drive = EnvDrive(self.model, kind="wrench", shroud_speeds=True, allocation=self.allocation,
                                  voltage_limit=VOLTAGE_LIMIT, period=physics.timestep())  # every substep
            p = physics.plant
            tmax = [steady_thrust(t.params, p.hydro.density, VOLTAGE_LIMIT) for t in p.hydro.thrusters]
            self._bounds = wrench_bounds(p.thruster_map(), tmax, self.AXES, allocate=self.driver.allocate)
        return self._bounds

    def action_labels(self, physics):
        return ("X surge force (N)", "Y sway force (N)", "N yaw moment (N m)")

    def action_spec(self, physics):
        b = self.wrench_bounds(physics)
        return self._spec(("wrench", b.tobytes()),
                          lambda: specs.BoundedArray((3,), float, -b, b, name="wrench"))

    def initialize_episode(self, physics):
        self.wrench_bounds(physics)
        self.drive.reset()
        self._wrench = np.zeros(6)
        super().initialize_episode(physics)

    def _set_inputs(self, physics, voltage=None):
        if self._compiled:
            self.drive.set_demand(self._wrench)
            physics.set_compiled_inputs(self.pilot, drive=self.drive)
        else:
            physics.set_inputs(tau=self.pilot_torque, voltage=self._voltage)

    def _voltage(self, physics):
        s = physics.plant.state   # measured: the shrouds' axial speeds from nu (current unknown)
        u0 = self.driver.shroud_speeds(s.nu, physics.vehicle_rotation())
        return self.driver(self._wrench, s.omega, s.t, u0=u0)

    def before_step(self, action, physics):
        self._set_wrench(physics, _check_action(action, self.action_spec(physics),
                                                lambda: self.action_labels(physics)))

    def _set_wrench(self, physics, a):
        w = np.zeros(6)
        w[list(self.AXES)] = a
        self.hold_row(physics, w)

    def hold_row(self, physics, row):
        """Hold a checked action's loop row (the body wrench demand [X Y Z K M N]) for the next step."""
        self._wrench = row
        self._set_inputs(physics)

    @classmethod
    def batch_rows(cls, tasks, physics, actions):
        if cls.before_step is not StationKeepingWrench.before_step:
            return None
        a = cls._batch_actions(tasks, physics, actions)
        w = np.zeros((len(a), 6))
        w[:, list(cls.AXES)] = a
        return w


class Reach(URVMTask):
    """Bring the end effector to a target point (world frame) while the vehicle floats.

    Action: [joint torques (N m) in +/-TORQUE_LIMIT, thruster voltages (V) in +/-VOLTAGE_LIMIT].
    Target: each episode, the end effector's position at joint angles drawn U(-pi/2, pi/2) with
      the vehicle at its initial pose (so it is reachable), at least 0.1 m from the start.
    Reward: tolerance(|ee - target|, (0, 2 cm), margin 0.3 m).
    Extra observations: end_effector (world), target (world), to_target = R^T (target - ee)
      (vehicle body frame).
    """

    def __init__(self, random=None, current=None, random_current=None):
        super().__init__(random=random, current=current, random_current=random_current)
        self.target = np.zeros(3)

    def _draw_target(self, physics):
        p = physics.plant
        scratch = mujoco.MjData(p.model)   # kinematics only: no callbacks, no compilation
        scratch.qpos[:] = physics.data.qpos
        ee0 = p.end_effector()
        for _ in range(100):
            scratch.qpos[p.qpos_adr] = self.random.uniform(-np.pi / 2, np.pi / 2, size=p.n_joints)
            mujoco.mj_kinematics(p.model, scratch)
            target = scratch.site_xpos[p.hydro.end_effector_site_id].copy()
            if np.linalg.norm(target - ee0) >= 0.1:
                return target
        raise RuntimeError("reach: no target at least 0.1 m from the end effector in 100 draws")

    def initialize_episode(self, physics):
        super().initialize_episode(physics)
        self.target = self._draw_target(physics)

    def action_labels(self, physics):
        p = physics.plant
        return (tuple(f"{n} torque (N m)" for n in p.joint_names)
                + tuple(f"{n} voltage (V)" for n in p.thruster_names))

    def action_spec(self, physics):
        n, h = physics.plant.n_joints, physics.plant.n_thrusters
        hi = np.concatenate((np.full(n, TORQUE_LIMIT), np.full(h, VOLTAGE_LIMIT)))
        return self._spec((n, h), lambda: specs.BoundedArray((n + h,), float, -hi, hi, name="torque_voltage"))

    def before_step(self, action, physics):
        a = _check_action(action, self.action_spec(physics), lambda: self.action_labels(physics))
        n = physics.plant.n_joints
        if physics.compiled_reason(a[:n]):
            physics.set_inputs(tau=a[:n], voltage=a[n:])
        else:      # held inputs through the compiled loop: no Python in the substeps
            physics.set_compiled_inputs(a[:n], voltage=a[n:])

    @staticmethod
    def _observe(obs, ee, target):
        obs["end_effector"] = ee
        obs["target"] = target
        obs["to_target"] = to_body(obs["orientation"], target - ee)
        return obs

    @staticmethod
    def _reward(ee, target):
        return _tolerance(_norm3(ee - target), (0.0, REACH_TOLERANCE), REACH_MARGIN)

    def get_observation(self, physics):
        return self._observe(super().get_observation(physics), physics.end_effector(), self.target.copy())

    def get_reward(self, physics):
        return self._reward(physics.end_effector(), self.target)

    @classmethod
    def batch_observation(cls, tasks, physics):
        if cls.get_observation is not Reach.get_observation:
            return super().batch_observation(tasks, physics)
        return cls._observe(measurements(physics), np.array([ph.end_effector() for ph in physics]),
                            np.array([t.target for t in tasks]))

    @classmethod
    def batch_reward(cls, tasks, physics):
        if cls.get_reward is not Reach.get_reward:
            return super().batch_reward(tasks, physics)
        return cls._reward(np.array([ph.end_effector() for ph in physics]),
                           np.array([t.target for t in tasks]))


# -- factories ----------------------------------------------------------------------------------
def _environment(name, task, plant, integrator, environment_kwargs, loop=None):
    if plant is None:
        plant = Plant(integrator=integrator or "rk4")
    elif integrator is not None and integrator != plant.integrator:
        raise ValueError(f"{name}: integrator={integrator!r} conflicts with the given plant's "
                         f"{plant.integrator!r}; configure the Plant instead")
    kw = {"time_limit": DEFAULT_TIME_LIMIT[name]}
    if not (environment_kwargs and "n_sub_steps" in environment_kwargs):
        kw["control_timestep"] = CONTROL_TIMESTEP
    kw.update(environment_kwargs or {})
    _check_environment_kwargs(name, kw)
    return control.Environment(URVMPhysics(plant, loop), task, **kw)


def _check_environment_kwargs(name, kw):
    """time_limit > 0 (inf: no limit; NaN would never end an episode), n_sub_steps >= 1,
    control_timestep > 0: refused here, naming the option, instead of inside dm_control."""
    limit = kw.get("time_limit")
    if not (isinstance(limit, (int, float, np.floating, np.integer)) and not isinstance(limit, bool)
            and limit > 0):     # NaN fails the comparison
        raise ValueError(f"{name}: time_limit must be a duration > 0 s (float('inf') for no limit), "
                         f"got {limit!r}")
    if kw.get("n_sub_steps") is not None:
        count(kw["n_sub_steps"], f"{name}: n_sub_steps", minimum=1)
    if kw.get("control_timestep") is not None:
        scalar(kw["control_timestep"], f"{name}: control_timestep", positive=True)


def station_keeping(*, random=None, pilot="thesis", current=None, random_current=None, plant=None,
                    integrator=None, loop=None, environment_kwargs=None):
    """Thruster voltages against the pilot's arm motion (see ``StationKeeping``). loop: None (the
    compiled loop when it can take the pilot), "native" (compiled or an error), "python"."""
    task = StationKeeping(random=random, pilot=pilot, current=current, random_current=random_current)
    return _environment("station_keeping", task, plant, integrator, environment_kwargs, loop)


def station_keeping_wrench(*, random=None, pilot="thesis", current=None, random_current=None,
                           model=None, allocation="even", plant=None, integrator=None, loop=None,
                           environment_kwargs=None):
    """Body wrench [X, Y, N] through allocation + model-based thruster control (see
    ``StationKeepingWrench``); loop as ``station_keeping``'s."""
    task = StationKeepingWrench(random=random, pilot=pilot, current=current, random_current=random_current,
                                model=model, allocation=allocation)
    return _environment("station_keeping_wrench", task, plant, integrator, environment_kwargs, loop)


def reach(*, random=None, current=None, random_current=None, plant=None, integrator=None, loop=None,
          environment_kwargs=None):
    """Joint torques + thruster voltages to an end-effector target (see ``Reach``); loop as
    ``station_keeping``'s (the held inputs through the compiled loop)."""
    task = Reach(random=random, current=current, random_current=random_current)
    return _environment("reach", task, plant, integrator, environment_kwargs, loop)
