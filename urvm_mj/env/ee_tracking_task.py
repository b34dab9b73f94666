"""The ``ee_tracking`` task: the end effector follows a moving point in the world while
the vehicle floats, with its baseline, the centralized sliding-mode controller of vehicle and arm
(``urvm_mj.control.centralized``, thesis Appendix F) on the task-priority IK reference
(``urvm_mj.control.redundancy``).

Action: [joint torques (N m) in +/-TORQUE_LIMIT, thruster voltages (V) in +/-VOLTAGE_LIMIT] (as
``reach``). Each episode the arm starts at ``q0`` plus U(-0.1, 0.1) rad per joint and the target runs
round a horizontal circle through the initial end-effector position: radius U(0.03, 0.08) m, period
U(3, 6) s, start direction U(-pi, pi) (``urvm_mj.control.redundancy.Circle``).
Reward: tolerance(|ee - p_d(t)|, (0, 5 mm), margin 0.05 m).
Extra observations: end_effector (world), ee_desired and ee_desired_velocity (world, at the
current time), to_desired = R^T (p_d - ee) (vehicle body frame).
"""
import numpy as np
from dm_control.utils import rewards

from ..control.centralized import CentralizedGains, CentralizedSMC, DOFGains
from ..control.redundancy import Circle, TaskPriorityReference, path_point
from ..model import URVM
from .tasks import DEFAULT_TIME_LIMIT, Reach, _environment, observed_measurement

DEFAULT_TIME_LIMIT.setdefault("ee_tracking", 3.0)     # s: the episode length, beside the other tasks'
EE_TOLERANCE, EE_MARGIN = 0.005, 0.05     # m
Q0 = (0.3, 0.6, -1.2)
POLICY_GAINS = CentralizedGains(joints=DOFGains(upsilon=6.0, k_s=0.002, boundary_layer=0.02))


class EETracking(Reach):
    """See the module docstring. Reach's action (torques and voltages) and checks; its own target."""

    def __init__(self, random=None, current=None, random_current=None, q0=Q0):
        super().__init__(random=random, current=current, random_current=random_current)
        self.q0 = np.array(q0, dtype=float)
        self.path = None

    def initialize_episode(self, physics):
        p = physics.plant
        if self.q0.shape != (p.n_joints,):
            raise ValueError(f"ee_tracking: q0 has {self.q0.size} entries; the plant has {p.n_joints} joints")
        super(Reach, self).initialize_episode(physics)        # the current; t = 0
        q = self.q0 + self.random.uniform(-0.1, 0.1, size=p.n_joints)
        p.set_state(t=0.0, q=q)
        ee0 = p.end_effector()
        r, period = self.random.uniform(0.03, 0.08), self.random.uniform(3.0, 6.0)
        a = self.random.uniform(-np.pi, np.pi)
        u = np.array((np.cos(a), np.sin(a), 0.0))
        self.path = Circle(center=tuple(ee0 - r * u), radius=r, start_dir=tuple(u), period=period)
        self.target = ee0

    def desired(self, physics):
        if self.path is None:    # before the first episode (observation_spec)
            return physics.end_effector(), np.zeros(3)
        return path_point(self.path, physics.time())

    def get_observation(self, physics):
        obs = super(Reach, self).get_observation(physics)
        ee = physics.end_effector()
        p_d, v_d = self.desired(physics)
        obs["end_effector"] = ee
        obs["ee_desired"] = p_d
        obs["ee_desired_velocity"] = v_d
        obs["to_desired"] = physics.vehicle_rotation().T @ (p_d - ee)
        return obs

    def get_reward(self, physics):
        d = float(np.linalg.norm(physics.end_effector() - self.desired(physics)[0]))
        return rewards.tolerance(d, (0.0, EE_TOLERANCE), margin=EE_MARGIN)


def ee_tracking(*, random=None, current=None, random_current=None, q0=Q0, plant=None, integrator=None,
                environment_kwargs=None):
    """Joint torques + thruster voltages keeping the end effector on a moving target (``EETracking``)."""
    task = EETracking(random=random, current=current, random_current=random_current, q0=q0)
    return _environment("ee_tracking", task, plant, integrator, environment_kwargs)


class CentralizedPolicy:
    """time_step -> action: ``CentralizedSMC`` (thesis Appendix F) on the estimated thesis
    description (``URVM.thesis().estimated()``), controlling x, y, psi and the joints, tracking the
    ``TaskPriorityReference`` of the observed target (the path the policy sees is the observed
    ee_desired and ee_desired_velocity: nothing but the observation is used; the current is unknown).
    It runs at the control timestep (the thruster controller's period); its torques and voltages are
    clipped to the action spec. Default gains: ``POLICY_GAINS`` (the joints' K_s lowered to 0.002 N m
    so that K_s dt / (Phi M_jj) stays well below 1 for the ~0.005 kg m^2 articulated wrist held for
    10 ms)."""

    def __init__(self, environment, desc=None, gains=None, ik_gains=None):
        self.desc = URVM.thesis().estimated() if desc is None else desc
        self.dt = environment.control_timestep()
        self.spec = environment.action_spec()
        self._target = (np.zeros(3), np.zeros(3))
        self.ik = TaskPriorityReference(self.desc, lambda t: self._target, dofs=("x", "y", "psi"),
                                        gains=ik_gains, vehicle_feedback=True)
        self.ctl = CentralizedSMC(self.desc, gains=POLICY_GAINS if gains is None else gains,
                                  dofs=("x", "y", "psi"), reference=self.ik,
                                  period=self.dt)
        self._k = 0

    def __call__(self, time_step):
        if time_step.first():
            self.ctl.reset()
            self._k = 0
        o = time_step.observation
        self._target = (np.array(o["ee_desired"]), np.array(o["ee_desired_velocity"]))
        m = observed_measurement(o, self._k * self.dt, np.zeros(np.size(o["joint_positions"])))
        self._k += 1
        cmd = self.ctl(m)
        return np.clip(np.concatenate((cmd.tau, cmd.voltage)), self.spec.minimum, self.spec.maximum)
