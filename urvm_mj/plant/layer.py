"""The Python hydrodynamic layer: MuJoCo callbacks that make the plant wet (thesis 4.2-4.3).

Inside ``mjcb_passive`` (run by MuJoCo after the mass matrix is built and factorised, before
anything uses it), for every annotated body i with body-frame Jacobian J_i (6 x nv, Fossen order):

    d.M          += J_i^T M_A,i J_i          exact added-mass inertia, then mj_factorM
    qfrc_passive += J_i^T f_i                f_i = -M_A,i (Jdot_i qvel + relative_acceleration_bias)
                                                   + coriolis_wrench(M_A,i, nu_r,i)      (eq 4.5)
                                                   + drag (eq 4.8-4.11) + buoyancy (eq 4.12-4.13)

and, in the actuation stage, the thrusters' Healey dynamics (eq 5.17-5.26) are evaluated once for
all thrusters; the actuator callbacks hand MuJoCo their [Omega_dot, u_a_dot] (act_dot) and thrust
(actuator force),
so MuJoCo's own integrator (Euler or RK4) integrates the thruster states with the rigid bodies.

MuJoCo callbacks are process-global: one dispatcher serves every Plant, keyed by the model's
address, and it is installed only while a Plant computes (``callbacks()``): MuJoCo cannot compile
a model while Python callbacks are installed, so they must not stay installed between calls. A second run of the passive stage on the same position stage (mj_forwardSkip past
mjSTAGE_POS) is detected by comparing d.M with what this layer last wrote, so M_A is never
added twice.
"""
import contextlib
import weakref

import mujoco
import numpy as np

from ..hydro import (box_drag, buoyancy_wrench, coriolis_wrench, cylinder_drag,
                     relative_acceleration_bias)
from ..hydro.current import Constant
from ..plant.annotations import BoxDrag
from ..spatial3 import cross
from ..thrusters import HealeyParams, thruster_derivatives

_LAYERS = weakref.WeakValueDictionary()   # model address -> HydroLayer


def _passive(m, d):
    layer = _LAYERS.get(m._address)
    if layer is not None:
        layer.passive(m, d)


def _act_dyn(m, d, i):
    layer = _LAYERS.get(m._address)
    if layer is None:
        return 0.0
    return layer.act_dyn(d, i)


def _act_bias(m, d, i):
    layer = _LAYERS.get(m._address)
    if layer is None:
        return 0.0
    return layer.thrust_of(d, i)


@contextlib.contextmanager
def callbacks():
    """Install the dispatcher for the duration of a block; restore what was there before."""
    prev = (mujoco.get_mjcb_passive(), mujoco.get_mjcb_act_dyn(), mujoco.get_mjcb_act_bias())
    if prev[0] is _passive:
        yield
        return
    mujoco.set_mjcb_passive(_passive)
    mujoco.set_mjcb_act_dyn(_act_dyn)
    mujoco.set_mjcb_act_bias(_act_bias)
    try:
        yield
    finally:
        mujoco.set_mjcb_passive(prev[0])
        mujoco.set_mjcb_act_dyn(prev[1])
        mujoco.set_mjcb_act_bias(prev[2])


class _DataCache:
    """Per-MjData scratch: the last augmented M, the thruster outputs of this stage."""

    def __init__(self, m, n_thr):
        self.M_aug = None
        self.act_dot = np.zeros(m.na)
        self.thrust = np.zeros(m.nu)
        self.u0 = np.zeros(n_thr)


class HydroLayer:
    """Hydrodynamics and thrusters for one compiled model. Configuration is immutable after
    construction except the inputs a scenario changes: the current and the external wrench."""

    def __init__(self, m, spec, *, added_mass=True, drag=True, buoyancy=True, thrusters=True):
        self.spec = spec
        self.added_mass, self.drag, self.buoyancy, self.thrusters = added_mass, drag, buoyancy, thrusters
        self.current = Constant()
        self.wrench = np.zeros(6)   # external body-frame wrench at the vehicle CoM
        self.nv = m.nv
        rows, cols = [], []
        for i in range(m.nv):
            for k in range(m.M_rownnz[i]):
                rows.append(i)
                cols.append(m.M_colind[m.M_rowadr[i] + k])
        self._M_rows, self._M_cols = np.array(rows), np.array(cols)
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._gravity = m.opt.gravity.copy()
        th = spec.thrusters
        self._thr_act = np.array([t.actuator_id for t in th], dtype=int)
        self._thr_adr = np.array([t.act_adr for t in th], dtype=int)
        self._thr_site = np.array([t.site_id for t in th], dtype=int)
        self._thr_dir = np.array([t.direction for t in th]).reshape(-1, 3)
        vec = np.array([t.params.as_vector() for t in th]).reshape(-1, len(HealeyParams.ORDER))
        self._healey = HealeyParams(*vec.T)   # array-valued fields broadcast over thrusters
        self._actuator_to_thruster = {t.actuator_id: k for k, t in enumerate(th)}
        self._caches = {}
        self._vel6 = np.zeros(6)
        _LAYERS[m._address] = self
        self._model_ref = m

    def callbacks(self):
        """Context in which MuJoCo calls may run on this model (installs the Python dispatcher)."""
        return callbacks()

    def cache(self, d):
        c = self._caches.get(d._address)
        if c is None:
            c = self._caches[d._address] = _DataCache(self._model_ref, len(self.spec.thrusters))
        return c

    # -- kinematics of one body -------------------------------------------------------------
    def body_jacobian(self, m, d, b):
        """R (body to world) and the body-frame Jacobian J (6 x nv, [linear; angular])."""
        mujoco.mj_jacBody(m, d, self._jacp, self._jacr, b)
        R = d.xmat[b].reshape(3, 3)
        J = np.empty((6, m.nv))
        np.matmul(R.T, self._jacp, out=J[:3])
        np.matmul(R.T, self._jacr, out=J[3:])
        return R, J

    def body_bias(self, m, d, b, R, nu):
        """Jdot qvel in body coordinates: the body-frame acceleration at zero qacc."""
        mujoco.mj_jacDot(m, d, self._jacp, self._jacr, d.xpos[b], b)
        lin = R.T @ (self._jacp @ d.qvel) - cross(nu[3:], nu[:3])
        ang = R.T @ (self._jacr @ d.qvel)
        return np.concatenate((lin, ang))

    def current_body(self, d, R, flow=None):
        v_f, a_f = self.current(d.time) if flow is None else flow
        return R.T @ v_f, R.T @ a_f

    def body_terms(self, m, d, bh, R, J, flow=None):
        """Per-term velocity-dependent wrenches on body ``bh`` (body frame, at its origin).
        ``flow``: the current's world-frame (v_f, a_f) at d.time if already evaluated."""
        nu = J @ d.qvel
        v_f, a_f = self.current_body(d, R, flow)
        nu_r = nu.copy()
        nu_r[:3] -= v_f
        terms = {}
        if self.added_mass:
            acc = relative_acceleration_bias(nu[3:], v_f, a_f) + self.body_bias(m, d, bh.body_id, R, nu)
            terms["added_mass"] = -bh.added_mass @ acc + coriolis_wrench(bh.added_mass, nu_r)
        if self.drag and bh.drag is not None:
            g = bh.drag
            if isinstance(g, BoxDrag):
                terms["drag"] = box_drag(nu_r, g.size, g.area, g.coef, g.rot_coef, self.spec.density)
            else:
                terms["drag"] = cylinder_drag(nu_r, g.center, g.axis, g.half_length, g.radius, g.coef,
                                              self.spec.density)
        if self.buoyancy:
            terms["buoyancy"] = buoyancy_wrench(bh.displaced_mass, bh.buoyancy_center, a_f, R.T @ self._gravity)
        return nu, terms

    # -- the callbacks ----------------------------------------------------------------------
    def passive(self, m, d):
        c = self.cache(d)
        augment = self.added_mass and not (c.M_aug is not None and np.array_equal(d.M, c.M_aug))
        Madd = np.zeros((m.nv, m.nv)) if augment else None
        qfrc = np.zeros(m.nv)
        flow = self.current(d.time)
        for bh in self.spec.bodies:
            R, J = self.body_jacobian(m, d, bh.body_id)
            _, terms = self.body_terms(m, d, bh, R, J, flow=flow)
            if terms:
                qfrc += J.T @ sum(terms.values())
            if augment:
                Madd += J.T @ bh.added_mass @ J
        if np.any(self.wrench):
            vb = self.spec.vehicle_body_id
            R, J = self.body_jacobian(m, d, vb)
            f = self.wrench[:3]
            qfrc += J.T @ np.concatenate((f, self.wrench[3:] + cross(m.body_ipos[vb], f)))
        d.qfrc_passive += qfrc
        if augment:
            d.M += Madd[self._M_rows, self._M_cols]
            mujoco.mj_factorM(m, d)
            if d.nefc:
                mujoco.mj_projectConstraint(m, d)
            c.M_aug = d.M.copy()

    def _thruster_stage(self, m, d, c, v_f):
        if not self.spec.thrusters:
            return
        if not self.thrusters:
            c.act_dot[:] = 0.0
            c.thrust[:] = 0.0
            return
        u0 = c.u0
        for k, (s, dr) in enumerate(zip(self._thr_site, self._thr_dir)):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, s, self._vel6, 0)
            axis = d.site_xmat[s].reshape(3, 3) @ dr
            u0[k] = (self._vel6[3:] - v_f) @ axis
        om = d.act[self._thr_adr]
        ua = d.act[self._thr_adr + 1]
        od, uad, thrust = thruster_derivatives(self._healey, self.spec.density, om, ua,
                                               d.ctrl[self._thr_act], u0)
        c.act_dot[self._thr_adr] = od
        c.act_dot[self._thr_adr + 1] = uad
        c.thrust[self._thr_act] = thrust

    def act_dyn(self, d, i):
        c = self.cache(d)
        if i == self._thr_act[0]:
            # All thrusters at once, in the actuation stage (MuJoCo calls the dynamics callback of
            # every actuator before any bias callback), so a re-run from mjSTAGE_VEL after a change
            # of act or ctrl (finite differences) sees fresh thrust.
            m = self._model_ref
            self._thruster_stage(m, d, c, self.current(d.time)[0])
        adr = self._thr_adr[self._actuator_to_thruster[i]]
        d.act_dot[adr:adr + 2] = c.act_dot[adr:adr + 2]
        return float(c.act_dot[adr])

    def thrust_of(self, d, i):
        return float(self.cache(d).thrust[i])

    def forget(self, d):
        """Drop the per-data cache (the data is being reset or freed)."""
        self._caches.pop(d._address, None)
