"""Online estimation of a held load (thesis 7.3): recursive least squares on the inertial-parameter
regressor of the body the load is welded to, from what the vehicle measures.

Measurement model. The arm without the load is known (its ``URVM`` description, fluid included).
At each sample the RNEA of that description at the measured state and accelerations gives the
torques tau_0 the arm itself needs; the rest of the measured torque is the load's:

    tau - tau_0 = sum_j S_j^T X_{b<-j}^T f_load        (the joints j on the path to body b)

and f_load, the wrench the load needs at body b's origin in b's frame, is linear in its
parameters (Featherstone's inertial-parameter regressor, Fossen order, with the rigid and the
static parameters kept apart because the load displaces water):

    f_load = Y_rigid(a, v) [m, h, Ibar] + Y_static(g) [w, h_w] + f_fluid
    Y_rigid:  [m (a_l + w x v_l) + (a_w x + w x w x) h ;  -(a_l + w x v_l) x h + Ibar a_w + w x Ibar w]
    Y_static: [-w g ; g x h_w]

with a, v body b's spatial acceleration and velocity, g gravity in b's frame; m the load's mass,
h = m c its first moment and Ibar its rotational inertia about b's origin (6 numbers Ixx Ixy Ixz
Iyy Iyz Izz); w = m - m_f its wet mass and h_w = m c - m_f c_b its wet first moment (buoyancy
folded in: eq 4.12-4.13 with a uniform, non-accelerating current). f_fluid is what is known of
the load's fluid terms (``fluid``: added mass and drag of an assumed shape, e.g.
``Payload.sphere``), moved to the measured side; without it they are not modelled.

Recursive least squares with forgetting factor lambda (per update) and measurement covariance
R = torque_noise^2 I, kept in information form (info = P^-1, b = info theta):
info <- lambda info + Y^T W Y, b <- lambda b + Y^T W y, theta = info^-1 b (W = R^-1 without
acceleration noise: the same as K = P Y^T (lambda R + Y P Y^T)^-1, theta += K (y - Y theta),
P = (P - K Y P) / lambda). Started from a Gaussian prior (theta_0, P_0 = diag(prior_std^2)),
with lambda = 1 and exact regressors P is the posterior covariance of theta; with lambda < 1 it
bounds the covariance of the exponentially weighted estimate from above (weights <= 1).

Errors in variables. The measured accelerations alpha = [nu_dot; qdd] enter both Y (the load's
inertial columns) and y (through tau_0), and their noise is correlated between the two, which
biases least squares (low, in proportion to the load's inertia and the noise variance). Both are
affine in alpha (dY/dalpha_k = A_k, dy/dalpha_k = -h_k: h from the CRBA of ``desc`` and the
fluid prior's added mass), so with ``acceleration_noise`` (variances s_k^2) the update is
bias-compensated (corrected least squares):

    info <- lambda info + Y^T W Y - sum_k s_k^2 A_k^T W A_k
    b    <- lambda b + Y^T W y + sum_k s_k^2 A_k^T W h_k

with W = (R + G diag(s^2) G^T)^-1, G_k = h_k + A_k theta (the residual's sensitivity to the
acceleration noise, at the last estimate); info's eigenvalues are floored at the decayed prior's
smallest, in case the subtraction leaves a barely excited direction indefinite. Noise in q, qd
and nu is not compensated (its effect is second order here). The estimator is deterministic: no
randomness, same inputs, same estimate. docs/control.md "Payload estimation" and
tests/control/test_payload_estimator.py give the measured convergence and coverage.
"""
from dataclasses import dataclass

import numpy as np

from .. import checks
from ..hydro import box_drag, coriolis_wrench, cylinder_drag, relative_acceleration_bias
from ..model import URVM, BoxDrag, Data, Hydro, Model, Payload, crba, rnea
from ..model.spatial import motion_transform
from ..spatial3 import skew

PARAMETERS = ("m", "hx", "hy", "hz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz", "w", "hwx", "hwy", "hwz")
N_PARAMETERS = len(PARAMETERS)
# prior standard deviations: masses (kg), first moments (kg m), inertias about the origin (kg m^2)
DEFAULT_PRIOR_STD = (20.0, 2.0, 2.0, 2.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 20.0, 2.0, 2.0, 2.0)


def _inertia_map(x):
    """L(x) with Ibar x = L(x) [Ixx Ixy Ixz Iyy Iyz Izz]."""
    return np.array(((x[0], x[1], x[2], 0.0, 0.0, 0.0),
                     (0.0, x[0], 0.0, x[1], x[2], 0.0),
                     (0.0, 0.0, x[0], 0.0, x[1], x[2])))


def load_regressor(a, v, g):
    """6 x 14 Y with f_load = Y theta (module docstring), body frame at its origin."""
    al, aw, vl, w = a[:3], a[3:], v[:3], v[3:]
    acc = al + np.cross(w, vl)          # the classical acceleration of the origin
    W = skew(w)
    Y = np.zeros((6, N_PARAMETERS))
    Y[:3, 0] = acc
    Y[:3, 1:4] = skew(aw) + W @ W
    Y[3:, 1:4] = -skew(acc)             # h x acc
    Y[3:, 4:10] = _inertia_map(aw) + W @ _inertia_map(w)
    Y[:3, 10] = -np.asarray(g)
    Y[3:, 11:14] = skew(g)
    return Y


# the part of load_regressor linear in the acceleration: Y_lin(a) = _LINEAR @ a (6 x 14 x 6)
_LINEAR = np.stack([load_regressor(e, np.zeros(6), np.zeros(3)) for e in np.eye(6)], axis=2)


@dataclass(frozen=True, eq=False)
class PayloadEstimate:
    """The estimate after an update: wet mass (kg) and its standard deviation, wet first moment
    h_w (kg m, body frame, about its origin) and the wet centre h_w / w, the rigid parameters
    (mass, first moment, inertia about the body origin) and the full theta / covariance P
    (order ``PARAMETERS``). ``updates``: how many samples went in."""
    wet_mass: float
    wet_mass_std: float
    wet_first_moment: np.ndarray
    wet_center: np.ndarray
    mass: float
    first_moment: np.ndarray
    inertia: np.ndarray
    theta: np.ndarray
    P: np.ndarray
    updates: int


class PayloadEstimator:
    """RLS estimate of the load welded to body ``body`` (index or name; -1 = the last link) of
    ``desc`` (the URVM without that load; payloads it already has are known and stay).

    fluid: a ``Payload`` (its frame and hydro's added mass and drag) or ``None``: the load's
    known fluid terms; its displaced mass and buoyancy centre are NOT used (the wet parameters are
    estimated). forgetting: lambda in (0, 1] per update. torque_noise: standard deviation of the
    joint-torque measurement (N m or N; one number or one per joint), the R of the update.
    acceleration_noise: standard deviations of the measured nu_dot and qdd, either a pair
    (nu_dot std, qdd std) or 6 + n numbers; when given, the update is bias-compensated for them
    (module docstring). prior / prior_std: theta_0 and the prior standard deviations (order
    ``PARAMETERS``)."""

    def __init__(self, desc, body=-1, *, fluid=None, forgetting=1.0, torque_noise=0.05,
                 acceleration_noise=None, prior=None, prior_std=DEFAULT_PRIOR_STD):
        if not isinstance(desc, URVM):
            raise ValueError(f"PayloadEstimator needs a urvm_mj.model.URVM, got {type(desc).__name__}")
        self.body = desc.body_index(body)
        if self.body == 0:
            raise ValueError("PayloadEstimator: body 0 is the vehicle; the estimate uses the joint torques, "
                             "so the load must be on a link")
        if fluid is not None and not isinstance(fluid, Payload):
            raise ValueError(f"fluid must be a Payload (its frame and hydro) or None, "
                             f"got {type(fluid).__name__}")
        self.model = Model(desc)
        self.data = Data(self.model)
        self.n = desc.n_joints
        lam = checks.scalar(forgetting, "forgetting", positive=True)
        if lam > 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {lam}")
        self.forgetting = lam
        if np.ndim(torque_noise) == 0:
            sig = np.full(self.n, checks.scalar(torque_noise, "torque_noise", positive=True))
        else:
            sig = checks.vector(torque_noise, self.n, "torque_noise", positive=True)
        self.R = np.diag(sig**2)
        if acceleration_noise is None:
            acc = np.zeros(6 + self.n)
        elif np.size(acceleration_noise) == 2:
            a0, a1 = (checks.scalar(x, "acceleration_noise", nonneg=True) for x in acceleration_noise)
            acc = np.concatenate((np.full(6, a0), np.full(self.n, a1)))
        else:
            acc = checks.vector(acceleration_noise, 6 + self.n, "acceleration_noise (nu_dot, qdd stds)",
                                nonneg=True)
        self.acc_var = acc**2
        self._prior = checks.vector(prior, N_PARAMETERS, "prior (theta_0)")
        self._prior_std = checks.vector(prior_std, N_PARAMETERS, "prior_std", positive=True)
        self._fluid, self._fluid_payload = None, fluid
        if fluid is not None and fluid.hydro is not None:
            self._fluid = (motion_transform(fluid.rotation.T, fluid.pos), fluid.hydro,
                           isinstance(fluid.hydro.drag, BoxDrag))
        self._chain = []                 # the joints from body b to the root: (body index)
        k = self.body
        while k > 0:
            self._chain.append(k)
            k = self.model.parent[k]
        self.reset()

    def reset(self, theta=None, P=None):
        """Back to the prior (or the given theta and P): call it at a pick-up or a release."""
        self.theta = self._prior.copy() if theta is None else checks.vector(theta, N_PARAMETERS, "theta")
        self.P = np.diag(self._prior_std**2) if P is None else np.array(P, dtype=float).reshape(
            N_PARAMETERS, N_PARAMETERS)
        self._info = np.linalg.inv(self.P)          # information form: theta = info^-1 b
        self._info_floor = float(np.linalg.eigvalsh(self._info)[0])
        self._b = self._info @ self.theta
        self.updates = 0

    def _fluid_wrench(self, v, a, G):
        """The known fluid wrench the load needs (added mass, its Coriolis, drag), body frame."""
        X, h, box = self._fluid
        vp, ap = X @ v, X @ a
        v_f, a_f = X[:3, :3] @ G[1], X[:3, :3] @ G[2]        # the current in the load's frame
        nu_r = vp.copy()
        nu_r[:3] -= v_f
        f = h.added_mass @ (ap + relative_acceleration_bias(vp[3:], v_f, a_f))
        if self.model.coriolis:
            f = f - coriolis_wrench(h.added_mass, nu_r)
        d = h.drag
        if d is not None:
            if box:
                f = f - box_drag(nu_r, d.size, d.area, d.coef, d.rot_coef, self.model.rho)
            else:
                f = f - cylinder_drag(nu_r, d.center, d.axis, d.half_length, d.radius, d.coef, self.model.rho)
        return X.T @ f

    def regressor(self, state, tau, nu_dot, qdd, current=None):
        """(Y, y): n x 14 and n with y = Y theta + noise (module docstring) at one sample."""
        return self._sample(state, tau, nu_dot, qdd, current)[:2]

    def _sample(self, state, tau, nu_dot, qdd, current=None):
        """(Y, y, A, h): the regressor and, for the bias compensation, how both move with the
        measured accelerations alpha = [nu_dot; qdd] (both are affine in alpha):
        dY/dalpha_k = A[k] (n x 14), dy/dalpha_k = -h[:, k]."""
        tau = checks.vector(tau, self.n, "tau (measured joint torques)", default_zero=False)
        inv = rnea(self.model, self.data, state, nu_dot=nu_dot, qdd=qdd, current=current)
        d, b = self.data, self.body
        v, a, G = d.v[b], d.a[b], d.G[b]
        Yf = load_regressor(a, v, G[0])
        y = tau - inv.tau
        if self._fluid is not None:
            f = self._fluid_wrench(v, a, G)
        n = self.n
        Y = np.zeros((n, N_PARAMETERS))
        rows = np.zeros((n, 6))                          # tau_load = rows f_load
        Jb = np.zeros((6, 6 + n))                        # d a_b / d [nu_dot; qdd]
        M = np.eye(6)                                    # X_{b <- k}
        S = self.model.S
        for k in self._chain:
            rows[k - 1] = S[k] @ M.T
            Jb[:, 5 + k] = M @ S[k]
            M = M @ d.X[k]
        Jb[:, :6] = M
        Y = rows @ Yf
        if self._fluid is not None:
            y -= rows @ f
        if not np.any(self.acc_var):
            return Y, y, None, None
        h = crba(self.model, self.data)[6:, :]           # d tau_0 / d alpha: the arm's own inertia
        if self._fluid is not None:
            X, fl, _ = self._fluid
            h = h + rows @ (X.T @ fl.added_mass @ X) @ Jb
        A = np.einsum("ij,jpk,kc->cip", rows, _LINEAR, Jb, optimize=True)   # (6 + n) x n x 14
        return Y, y, A, h

    def update(self, state, tau, nu_dot, qdd, current=None):
        """One RLS step with a sample: the state (q, qd, eta, nu), the measured joint torques, the
        vehicle's acceleration estimate nu_dot and the joint accelerations (a filtered
        derivative); current as ``aba``. Returns the ``PayloadEstimate``."""
        Y, y, A, h = self._sample(state, tau, nu_dot, qdd, current)
        lam, th = self.forgetting, self.theta
        if A is None:
            W = np.linalg.inv(self.R)
            info, b = lam * self._info + Y.T @ W @ Y, lam * self._b + Y.T @ W @ y
        else:
            # residual y - Y theta moves with the acceleration noise by -(h_k + A_k theta) per unit
            G = h + (A @ th).T
            W = np.linalg.inv(self.R + (G * self.acc_var) @ G.T)
            info, b = lam * self._info + Y.T @ W @ Y, lam * self._b + Y.T @ W @ y
            WA = W @ A                                                   # (6 + n) x n x 14
            info = info - np.einsum("k,kip,kiq->pq", self.acc_var, A, WA)    # E[dY^T W dY]
            b = b + np.einsum("k,kip,ik->p", self.acc_var, WA, h)            # -E[dY^T W dy]
            # the subtraction is right on average; in a direction the data barely excite it can
            # leave the information indefinite: floor its eigenvalues at the prior's (decayed)
            floor = lam ** (self.updates + 1) * self._info_floor
            ev, V = np.linalg.eigh(0.5 * (info + info.T))
            if ev[0] < floor:
                info = (V * np.maximum(ev, floor)) @ V.T
        self._info, self._b = 0.5 * (info + info.T), b
        self.theta = np.linalg.solve(self._info, b)
        self.P = np.linalg.inv(self._info)
        self.P = 0.5 * (self.P + self.P.T)
        self.updates += 1
        return self.estimate

    @property
    def estimate(self):
        t, P = self.theta, self.P
        w, hw = float(t[10]), t[11:14].copy()
        I = np.array(((t[4], t[5], t[6]), (t[5], t[7], t[8]), (t[6], t[8], t[9])))
        return PayloadEstimate(wet_mass=w, wet_mass_std=float(np.sqrt(P[10, 10])), wet_first_moment=hw,
                               wet_center=hw / w if w != 0 else np.full(3, np.nan), mass=float(t[0]),
                               first_moment=t[1:4].copy(), inertia=I, theta=t.copy(), P=P.copy(),
                               updates=self.updates)

    def as_payload(self, name="payload", inertia=(1e-3, 1e-3, 1e-3)):
        """The estimate as a ``Payload`` for ``URVM.with_payload(body, ...)`` (a controller's model):
        wet mass and centre, in the frame of the fluid prior (if any) with its added mass and drag;
        the rigid mass is taken as the wet mass (the buoyancy is folded into it: exact in the
        static terms, m_f short in the inertial ones) and the rotational inertia is ``inertia``
        about the centre (rarely observable from slow motions). Refuses a wet mass <= 0."""
        e = self.estimate
        if not e.wet_mass > 0:
            raise ValueError(f"as_payload: the estimated wet mass is {e.wet_mass:.4g} kg (<= 0)")
        f = self._fluid_payload
        if f is None:
            return Payload(mass=e.wet_mass, com=e.wet_center, inertia=inertia, name=name, body=self.body)
        hydro = None if f.hydro is None else Hydro(added_mass=f.hydro.added_mass, displaced_mass=0.0,
                                                   buoyancy_center=np.zeros(3), drag=f.hydro.drag)
        R = f.rotation
        return Payload(mass=e.wet_mass, com=R.T @ (e.wet_center - f.pos), inertia=inertia, hydro=hydro,
                       pos=f.pos, quat=f.quat, name=name, body=self.body)
