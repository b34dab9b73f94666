"""Station keeping (thesis 6.4, Fig 6.11): SISO sliding-mode controllers per vehicle DOF with the
model estimate f_hat from the controller's own articulated-body model (or the Newton-Euler
comparator), thruster allocation and model-based thruster control, at a fixed period with a
zero-order hold.

Errors "as seen in the body frame" (6.2.4, eq 6.12): for x, y, z the position error R^T (p - p_d);
for phi, theta, psi the Euler-angle error wrapped to [-pi, pi]; the velocity error is nu - nu_d
with nu_d = 0 (station keeping: the desired pose is the pose at the first call unless given).
f_hat_j is the body-frame acceleration nu_dot_j the model predicts at zero control (eq 6.9) from
the measured state, the commanded joint torques and the current if known (Measurement).
"""
import numpy as np

from ..spatial3 import cross
from ..state import euler_to_rotation
from .allocation import allocator
from .newton_euler import NewtonEulerPredictor
from .smc import SMCGains, dof_index, sliding_acceleration
from .thruster_control import ThrustController


def pose_error_body(eta, eta_d):
    """[R^T (p - p_d), wrap(Theta - Theta_d)] (6,), R the vehicle's rotation at eta."""
    R = euler_to_rotation(eta[3:])
    ang = np.mod(eta[3:] - eta_d[3:] + np.pi, 2 * np.pi) - np.pi
    return np.concatenate((R.T @ (eta[:3] - eta_d[:3]), ang))


class ThrusterDriver:
    """Body wrench -> thruster voltages: allocation ('even' or 'pinv') then, per thruster, the
    model-based velocity controller with its u_a observer (eq 6.40-6.45). Layout and Healey
    parameters from the description (``desc.thrusters``, ``desc.thruster_map()``)."""

    def __init__(self, desc, allocation="even", voltage_limit=None, thrust_limit=None, k_fb=-1.0,
                 period=0.001, discrete_gain=True):
        thr = tuple(desc.thrusters)
        if not thr:
            raise ValueError("ThrusterDriver: the description has no thrusters (desc.thrusters is empty)")
        self.names = tuple(t.name for t in thr)
        self.positions = np.array([t.position for t in thr], dtype=float).reshape(-1, 3)
        self.directions = np.array([t.direction for t in thr], dtype=float).reshape(-1, 3)
        self.Lam = np.asarray(desc.thruster_map(), dtype=float)
        self.allocate = allocator(allocation, self.Lam, names=list(self.names), limits=thrust_limit)
        self.thrusters = ThrustController(tuple(t.params for t in thr), float(desc.density), names=self.names,
                                          k_fb=k_fb, period=period, voltage_limit=voltage_limit,
                                          discrete_gain=discrete_gain)

    def reset(self):
        self.thrusters.reset()

    def shroud_speeds(self, nu, R, v_f=None):
        """Each shroud's speed along its axis relative to the water, u0 of eq 4.44 (READING-NOTES #13)."""
        v, w = nu[:3], nu[3:]
        rel = v if v_f is None else v - R.T @ v_f
        return np.array([d @ (rel + cross(w, r)) for r, d in zip(self.positions, self.directions)])

    def __call__(self, wrench_cmd, omega, t, u0=None):
        thrust_cmd = self.allocate(wrench_cmd)
        return self.thrusters(thrust_cmd, omega, t, u0=u0)

    @property
    def last(self):
        return self.thrusters.last


class ABAPredictor:
    """f_hat = nu_dot of the articulated-body model at zero control (eq 6.9)."""

    def __init__(self, model):
        self.model = model
        self.last = {}

    def acceleration(self, m):
        out = self.model.forward_dynamics(m.state(), tau=m.tau, voltage=None, wrench=None,
                                          current=m.current_or_still())
        self.last = {"I0": out.I0}
        return np.asarray(out.nu_dot, dtype=float)

    def inverse_inertia(self):
        """I0^-1 (last call): the articulated response nu_dot = I0^-1 f0 to a control wrench f0."""
        return np.linalg.inv(self.last["I0"])


class StationKeeper:
    """keeper(measurement) -> thruster voltages, recomputed every ``period`` s and held between.

    desc: the controller's (estimated) description, e.g.
    ``URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)``.
    layout: the description whose thrusters the driver uses (default ``desc``; pass the nominal
    description if ``desc`` carries no thrusters). model: "aba" or "newton-euler".
    target: desired eta (6,), default the pose at the first call.
    inertia: "gains" (thesis: u_j = b_hat_j^-1 a_c,j per DOF, b_hat from the E.4 bounds) or
    "model" (not in the thesis: the controlled DOFs' wrench u_C solves [B]_CC u_C = a_c with B the
    model's response to a control wrench, I0^-1 for "aba", M_v^-1 for "newton-euler"; the gains'
    beta, eta, F, Phi, lambda still set k and s. It separates model quality from the b_hat choice).
    """

    def __init__(self, desc, gains=None, dofs=("x", "y", "psi"), model="aba", period=0.001, allocation="even",
                 target=None, layout=None, voltage_limit=None, thrust_limit=None, k_fb=-1.0, discrete_gain=True,
                 inertia="gains"):
        from ..model import ArticulatedBodyModel, rnea
        self.gains = SMCGains.thesis() if gains is None else gains
        self.dofs = tuple(dofs)
        self.idx = np.array([dof_index(d) for d in self.dofs], dtype=int)
        self.axes = tuple(self.gains[d] for d in self.dofs)
        self._m_hat = np.array([g.inertia_hat for g in self.axes])
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"StationKeeper: period must be > 0 s, got {period!r}")
        self.period = float(period)
        self.desc = desc
        self.model = ArticulatedBodyModel(desc)
        if model == "aba":
            self.predictor = ABAPredictor(self.model)
        elif model == "newton-euler":
            self.predictor = NewtonEulerPredictor(self.model, rnea)
        else:
            raise ValueError(f"StationKeeper: model must be 'aba' or 'newton-euler', got {model!r}")
        self.model_kind = model
        if inertia not in ("gains", "model"):
            raise ValueError(f"StationKeeper: inertia must be 'gains' or 'model', got {inertia!r}")
        self.inertia = inertia
        self.driver = ThrusterDriver(layout if layout is not None else desc, allocation=allocation,
                                     voltage_limit=voltage_limit, thrust_limit=thrust_limit, k_fb=k_fb,
                                     period=period, discrete_gain=discrete_gain)
        self._target0 = None if target is None else np.asarray(target, dtype=float).reshape(6)
        self.reset()

    def reset(self):
        self.target = None if self._target0 is None else self._target0.copy()
        self.driver.reset()
        self._t0, self._k, self._volts = None, 0, None
        self.last = {}

    def __call__(self, m):
        if self._t0 is None:
            self._t0 = m.t
            if self.target is None:
                self.target = m.eta.copy()
        if self._volts is None or m.t >= self._t0 + self._k * self.period - 1e-9 * self.period:
            self._volts = self._update(m)
            self._k = int(np.floor((m.t - self._t0) / self.period + 1e-9)) + 1
        return self._volts

    def _update(self, m):
        e = pose_error_body(m.eta, self.target)
        f_hat = self.predictor.acceleration(m)
        wrench = np.zeros(6)
        s, k = np.zeros(len(self.dofs)), np.zeros(len(self.dofs))
        a_c = np.zeros(len(self.dofs))
        for i, (j, g) in enumerate(zip(self.idx, self.axes)):
            a_c[i], s[i], k[i] = sliding_acceleration(g, e[j], m.nu[j], f_hat[j])
        if self.inertia == "model":
            B = self.predictor.inverse_inertia()[np.ix_(self.idx, self.idx)]
            wrench[self.idx] = np.linalg.solve(B, a_c)
        else:
            wrench[self.idx] = self._m_hat * a_c                                     # eq 6.39
        R = euler_to_rotation(m.eta[3:])
        v_f = None if m.current is None else m.current[0]
        u0 = self.driver.shroud_speeds(m.nu, R, v_f)
        volts = self.driver(wrench, m.omega, m.t, u0=u0)
        d = self.driver.last
        self.last = {"s": s, "phi": np.array([g.phi for g in self.axes]), "k": k, "f_hat": f_hat,
                     "error_body": e, "wrench_cmd": wrench, "thrust_cmd": d["thrust_cmd"], "ua_est": d["ua_est"],
                     "omega_d": d["omega_d"], "voltage": volts}
        return volts
