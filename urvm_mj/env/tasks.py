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
"""
import collections
import numbers

import mujoco
import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import rewards
from dm_env import specs

from .. import scenarios
from ..checks import count, scalar, vector
from ..control import ThrusterDriver, pose_error_body
from ..hydro import Constant
from ..model import URVM
from ..plant import Plant
from .limits import TORQUE_LIMIT, VOLTAGE_LIMIT, steady_thrust, wrench_bounds
from .physics import URVMPhysics

CONTROL_TIMESTEP = 0.01    # s: 10 physics steps of the Plant's 1 ms
DEFAULT_TIME_LIMIT = {"station_keeping": 10.0, "station_keeping_wrench": 10.0, "reach": 5.0}

# Reward shaping (tolerance: 1 inside the bounds, 0.1 at `margin` beyond them, gaussian).
POSITION_TOLERANCE, POSITION_MARGIN = 0.01, 0.1      # m
ATTITUDE_TOLERANCE, ATTITUDE_MARGIN = np.deg2rad(1.0), 0.1   # rad
REACH_TOLERANCE, REACH_MARGIN = 0.02, 0.3            # m


def _check_action(action, spec, labels):
    raw = np.asarray(action)
    if raw.dtype.kind not in "biuf":     # complex, strings, objects: never coerced (float() drops imag)
        raise ValueError(f"action must be real numbers ({', '.join(labels)}), got {raw.dtype} values "
                         f"{raw.tolist()!r}")
    a = raw.astype(float)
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


def measurements(physics):
    """The common observations (OrderedDict of float64 arrays)."""
    s = physics.plant.state
    obs = collections.OrderedDict()
    obs["position"] = s.eta[:3].copy()
    obs["orientation"] = physics.vehicle_quaternion().copy()
    obs["euler"] = s.eta[3:].copy()
    obs["body_velocity"] = s.nu.copy()
    obs["joint_positions"] = s.q.copy()
    obs["joint_velocities"] = s.qd.copy()
    obs["propeller_rates"] = s.omega.copy()
    return obs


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
        self._eta0 = np.zeros(6)
        self._quat0 = np.array([1.0, 0.0, 0.0, 0.0])

    def pilot_torque(self, physics):
        if self.pilot is None:   # before the first episode (observation_spec)
            return np.zeros(physics.plant.n_joints)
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
        physics.set_inputs(tau=self.pilot_torque)

    # -- action -----------------------------------------------------------------------------
    def action_labels(self, physics):
        return tuple(f"{n} voltage (V)" for n in physics.plant.thruster_names)

    def action_spec(self, physics):
        h = physics.plant.n_thrusters
        return specs.BoundedArray((h,), float, np.full(h, -VOLTAGE_LIMIT), np.full(h, VOLTAGE_LIMIT),
                                  name="voltage")

    def before_step(self, action, physics):
        v = _check_action(action, self.action_spec(physics), self.action_labels(physics))
        physics.set_inputs(tau=self.pilot_torque, voltage=v)

    # -- observation, reward ----------------------------------------------------------------
    def pose_error(self, physics):
        return pose_error_body(physics.plant.state.eta, self._eta0)

    def get_observation(self, physics):
        obs = super().get_observation(physics)
        obs["pose_error"] = self.pose_error(physics)
        obs["pilot_torque"] = self.pilot_torque(physics)
        return obs

    def errors(self, physics):
        """(position error norm in m, attitude error angle in rad) from the initial pose."""
        s = physics.plant.state
        dp = float(np.linalg.norm(s.eta[:3] - self._eta0[:3]))
        dq = abs(float(np.dot(physics.vehicle_quaternion(), self._quat0)))
        return dp, 2.0 * float(np.arccos(min(dq, 1.0)))

    def get_reward(self, physics):
        dp, da = self.errors(physics)
        return (rewards.tolerance(dp, (0.0, POSITION_TOLERANCE), margin=POSITION_MARGIN)
                * rewards.tolerance(da, (0.0, ATTITUDE_TOLERANCE), margin=ATTITUDE_MARGIN))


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
    with ``allocation``, voltage_limit = VOLTAGE_LIMIT and period = the physics timestep.
    Reward and observations as station_keeping.
    """

    AXES = (0, 1, 5)

    def __init__(self, random=None, pilot="thesis", current=None, random_current=None, model=None,
                 allocation="even"):
        super().__init__(random=random, pilot=pilot, current=current, random_current=random_current)
        self.model = URVM.thesis().estimated() if model is None else model
        self.allocation = allocation
        self.driver = None
        self._wrench = np.zeros(6)
        self._bounds = None

    def wrench_bounds(self, physics):
        if self._bounds is None:
            self.driver = ThrusterDriver(self.model, allocation=self.allocation, voltage_limit=VOLTAGE_LIMIT,
                                         period=physics.timestep())   # it runs at every physics step
            p = physics.plant
            tmax = [steady_thrust(t.params, p.hydro.density, VOLTAGE_LIMIT) for t in p.hydro.thrusters]
            self._bounds = wrench_bounds(p.thruster_map(), tmax, self.AXES, allocate=self.driver.allocate)
        return self._bounds

    def action_labels(self, physics):
        return ("X surge force (N)", "Y sway force (N)", "N yaw moment (N m)")

    def action_spec(self, physics):
        b = self.wrench_bounds(physics)
        return specs.BoundedArray((3,), float, -b, b, name="wrench")

    def initialize_episode(self, physics):
        self.wrench_bounds(physics)
        self.driver.reset()
        self._wrench = np.zeros(6)
        super().initialize_episode(physics)
        physics.set_inputs(tau=self.pilot_torque, voltage=self._voltage)

    def _voltage(self, physics):
        s = physics.plant.state   # measured: the shrouds' axial speeds from nu (current unknown)
        u0 = self.driver.shroud_speeds(s.nu, physics.vehicle_rotation())
        return self.driver(self._wrench, s.omega, s.t, u0=u0)

    def before_step(self, action, physics):
        a = _check_action(action, self.action_spec(physics), self.action_labels(physics))
        w = np.zeros(6)
        w[list(self.AXES)] = a
        self._wrench = w
        physics.set_inputs(tau=self.pilot_torque, voltage=self._voltage)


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
        return specs.BoundedArray((n + h,), float, -hi, hi, name="torque_voltage")

    def before_step(self, action, physics):
        a = _check_action(action, self.action_spec(physics), self.action_labels(physics))
        n = physics.plant.n_joints
        physics.set_inputs(tau=a[:n], voltage=a[n:])

    def get_observation(self, physics):
        obs = super().get_observation(physics)
        ee = physics.end_effector()
        obs["end_effector"] = ee
        obs["target"] = self.target.copy()
        obs["to_target"] = physics.vehicle_rotation().T @ (self.target - ee)
        return obs

    def get_reward(self, physics):
        d = float(np.linalg.norm(physics.end_effector() - self.target))
        return rewards.tolerance(d, (0.0, REACH_TOLERANCE), margin=REACH_MARGIN)


# -- factories ----------------------------------------------------------------------------------
def _environment(name, task, plant, integrator, environment_kwargs):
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
    return control.Environment(URVMPhysics(plant), task, **kw)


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
                    integrator=None, environment_kwargs=None):
    """Thruster voltages against the pilot's arm motion (see ``StationKeeping``)."""
    task = StationKeeping(random=random, pilot=pilot, current=current, random_current=random_current)
    return _environment("station_keeping", task, plant, integrator,
                        environment_kwargs)


def station_keeping_wrench(*, random=None, pilot="thesis", current=None, random_current=None,
                           model=None, allocation="even", plant=None, integrator=None,
                           environment_kwargs=None):
    """Body wrench [X, Y, N] through allocation + model-based thruster control (see
    ``StationKeepingWrench``)."""
    task = StationKeepingWrench(random=random, pilot=pilot, current=current, random_current=random_current,
                                model=model, allocation=allocation)
    return _environment("station_keeping_wrench", task, plant, integrator,
                        environment_kwargs)


def reach(*, random=None, current=None, random_current=None, plant=None, integrator=None,
          environment_kwargs=None):
    """Joint torques + thruster voltages to an end-effector target (see ``Reach``)."""
    task = Reach(random=random, current=current, random_current=random_current)
    return _environment("reach", task, plant, integrator, environment_kwargs)
