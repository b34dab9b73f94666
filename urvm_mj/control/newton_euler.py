"""The Newton-Euler comparator (thesis 6.5, after Dunnigan & Russell; assumption A15).

Vehicle and arm are modelled separately, with the same estimated description as the
articulated-body controller, and without a vehicle acceleration measurement (no IMU):

1. Arm joint accelerations. The arm is simulated on its own, on a base that moves with the
   measured vehicle velocity nu and is taken as unaccelerated: M_arm(q) qdd + h(nu, q, qd) = tau,
   with tau the commanded joint torques. M_arm and h come from the hydrodynamic RNEA of
   ``urvm_mj.model`` (RNEA is linear in the accelerations at a given state, so n + 1 calls give
   h and the columns of M_arm). This is the arm model's forward dynamics; it is not measured
   (the measurement carries no accelerations) and not differentiated from qd (no noise, no lag).
2. The arm's reaction on the vehicle for that motion, with zero vehicle acceleration:
   c_NE = c(nu_dot = 0, qdd) (eq 3.46-3.49, the RNEA's coupling wrench).
3. The vehicle alone: M_v nu_dot = n_v(eta, nu) + c_NE + u, so the prediction at zero control
   is f_hat = M_v^-1 (n_v + c_NE). The full RNEA's vehicle wrench at zero vehicle acceleration is
   W(0, qdd) = -n_v - c(0, qdd), so f_hat = -M_v^-1 W(0, qdd) (one formula, no second model).
   M_v (vehicle rigid inertia + estimated added mass, body frame, constant) is identified once
   from the RNEA: M_v e_i = W(e_i, 0) - W(0, 0) + c(e_i, 0) - c(0, 0).

What it misses, and the ABA captures: the arm's response to the vehicle's acceleration (its
inertial and added-mass loads when the vehicle is accelerated, e.g. by a current pulse).
"""
import numpy as np

from ..model import rnea
from ..state import State


class NewtonEulerPredictor:
    """f_hat (6,) for a Measurement, from ``rnea`` on an ArticulatedBodyModel's Model and Data
    (see module doc)."""

    def __init__(self, model):
        self.model = model
        self.last = {}
        self._Mv_inv = None

    def rnea(self, st, **kw):
        return rnea(self.model.model, self.model.data, st, **kw)

    def _vehicle_inertia(self, n):
        """M_v from the RNEA at the reference configuration, at rest, in still water."""
        st = State(eta=np.zeros(6), nu=np.zeros(6), q=np.zeros(n), qd=np.zeros(n))
        still = (np.zeros(3), np.zeros(3))
        qdd = np.zeros(n)

        def w_and_c(nu_dot):
            full = self.rnea(st, nu_dot=nu_dot, qdd=qdd, current=still)
            arm = self.rnea(st, nu_dot=nu_dot, qdd=qdd, current=still, base_only_reaction=True)
            return np.asarray(full.wrench) + np.asarray(arm.coupling_wrench)

        base = w_and_c(np.zeros(6))
        M = np.column_stack([w_and_c(e) - base for e in np.eye(6)])
        return 0.5 * (M + M.T)

    def acceleration(self, m):
        n = m.q.size
        if self._Mv_inv is None:
            self.Mv = self._vehicle_inertia(n)
            self._Mv_inv = np.linalg.inv(self.Mv)
        st = m.state()
        cur = m.current_or_still()
        z6 = np.zeros(6)
        r0 = self.rnea(st, nu_dot=z6, qdd=np.zeros(n), current=cur)
        tau0, W0 = np.asarray(r0.tau), np.asarray(r0.wrench)
        dT, dW = [], []
        for e in np.eye(n):
            r = self.rnea(st, nu_dot=z6, qdd=e, current=cur)
            dT.append(np.asarray(r.tau) - tau0)
            dW.append(np.asarray(r.wrench) - W0)
        M_arm = np.column_stack(dT)
        qdd = np.linalg.solve(M_arm, m.tau - tau0)                      # step 1
        W = W0 + np.column_stack(dW) @ qdd                              # RNEA is linear in qdd
        f_hat = -self._Mv_inv @ W                                       # step 3
        self.last = {"qdd": qdd, "wrench_zero_accel": W}
        return f_hat

    def inverse_inertia(self):
        """M_v^-1: the vehicle-only response to a control wrench."""
        return self._Mv_inv
