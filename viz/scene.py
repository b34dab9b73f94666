"""The 3D scene, built from the MuJoCo model itself: every visible geom of every body, replayed
from recorded ``qpos`` with ``mj_kinematics`` on a private MjData.

Entity layout under ``world/<case>/``: one entity per body carrying the body's whole world pose
each sample (flat, so a body never inherits a stale parent), the body's geoms as static children,
``thrusters`` (arrows along each thruster's axis, length ``THRUST_SCALE`` m per N of thrust),
``ee_path`` and ``vehicle_trail`` (chunked growing strips, see ``paths.py``), ``current`` (the water
velocity, ``CURRENT_SCALE`` m per m/s, drawn above the vehicle).
"""
from dataclasses import dataclass

import mujoco
import numpy as np
import rerun as rr

from urvm_mj.plant.annotations import parse

THRUST_SCALE = 0.05     # m of arrow per N of thrust (7 N -> 0.35 m, about half the hull length)
CURRENT_SCALE = 0.5     # m of arrow per m/s of current
CURRENT_LIFT = 0.45     # the current arrow starts this far above (world -z) the vehicle
HIDDEN_GROUP = 3        # MuJoCo's viewers hide geom groups >= 3 by default; so do we

_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_SOLID = rr.components.FillMode.Solid
_WIRE = rr.components.FillMode.MajorWireframe


def part(name):
    """An entity-path component for a MuJoCo name or a case name (spaces, slashes escaped)."""
    return rr.escape_entity_path_part(str(name))


def wxyz_to_xyzw(q):
    """MuJoCo stores quaternions w first, Rerun x first."""
    q = np.asarray(q)
    return q[..., [1, 2, 3, 0]]


@dataclass(frozen=True)
class Poses:
    """World poses at a run of samples (T first): bodies, thruster sites and their thrust axes."""
    body_pos: np.ndarray       # T x nbody x 3
    body_quat: np.ndarray      # T x nbody x 4, xyzw
    thruster_pos: np.ndarray   # T x h x 3
    thruster_axis: np.ndarray  # T x h x 3 (unit, world frame)
    end_effector: np.ndarray   # T x 3 (the "end_effector" site; empty if the model has none)


def _name(m, objtype, i, fallback):
    n = mujoco.mj_id2name(m, objtype, i)
    return n if n else f"{fallback}{i}"


def _rgba(m, g):
    mat = m.geom_matid[g]
    default_grey = np.allclose(m.geom_rgba[g], [0.5, 0.5, 0.5, 1.0])
    rgba = m.mat_rgba[mat] if mat >= 0 and default_grey else m.geom_rgba[g]
    return np.round(255 * np.clip(rgba, 0, 1)).astype(np.uint8)


def geom_archetype(m, g, ghost=False):
    """The Rerun archetype drawing geom ``g`` in its own frame, or None (planes without extent,
    height fields, SDFs: nothing to draw from the model alone). ``ghost``: wireframe, for a
    second robot drawn over the first (comparisons)."""
    t = m.geom_type[g]
    size = m.geom_size[g]
    c = [_rgba(m, g)]
    fill = _WIRE if ghost else _SOLID
    G = mujoco.mjtGeom
    if t == G.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=c, fill_mode=fill)
    if t == G.mjGEOM_CYLINDER:      # MuJoCo: radius, half-length along z; Rerun: centred, full length
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=c, fill_mode=fill)
    if t == G.mjGEOM_CAPSULE:       # Rerun's capsule runs from the origin along +z
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]],
                             colors=c, fill_mode=fill)
    if t == G.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=c, fill_mode=fill)
    if t == G.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=c, fill_mode=fill)
    if t == G.mjGEOM_PLANE and size[0] > 0 and size[1] > 0:
        return rr.Boxes3D(half_sizes=[[size[0], size[1], 0.0]], colors=c, fill_mode=fill)
    if t == G.mjGEOM_MESH:
        k = m.geom_dataid[g]
        va, vn = m.mesh_vertadr[k], m.mesh_vertnum[k]
        fa, fn = m.mesh_faceadr[k], m.mesh_facenum[k]
        return rr.Mesh3D(vertex_positions=m.mesh_vert[va:va + vn], triangle_indices=m.mesh_face[fa:fa + fn],
                         albedo_factor=c[0])
    return None


def _annotations(m):
    """The model's urvm annotations, or None for a model without them (still drawn)."""
    try:
        return parse(m)
    except ValueError:
        return None


def _thrusters(m, spec):
    """(names, site ids, unit thrust directions in the site frame) of the model's thrusters: the
    annotated ones, else every actuator with a site transmission."""
    if spec is not None:
        return ([t.name for t in spec.thrusters], np.array([t.site_id for t in spec.thrusters], dtype=int),
                np.array([t.direction for t in spec.thrusters]).reshape(-1, 3))
    ids = [a for a in range(m.nu) if m.actuator_trntype[a] == int(mujoco.mjtTrn.mjTRN_SITE)]
    gear = np.array([m.actuator_gear[a, :3] for a in ids]).reshape(-1, 3)
    norm = np.linalg.norm(gear, axis=1, keepdims=True)
    return ([_name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator") for a in ids],
            np.array([m.actuator_trnid[a, 0] for a in ids], dtype=int),
            np.divide(gear, norm, out=np.tile([1.0, 0, 0], (len(ids), 1)), where=norm > 0))


class Scene:
    """What the model looks like and where its parts are, for one MjModel (not mutated)."""

    def __init__(self, model):
        m = self.model = model
        self._data = mujoco.MjData(m)   # private: replaying never touches a Plant's data
        self.body_names = [_name(m, mujoco.mjtObj.mjOBJ_BODY, b, "body") for b in range(m.nbody)]
        self.geoms = {}                 # body id -> [(geom name, geom id)]
        for g in range(m.ngeom):
            if m.geom_group[g] >= HIDDEN_GROUP or m.geom_rgba[g, 3] == 0:
                continue
            name = _name(m, mujoco.mjtObj.mjOBJ_GEOM, g, "geom")
            self.geoms.setdefault(int(m.geom_bodyid[g]), []).append((name, g))
        self.moving = [b for b in sorted(self.geoms) if b != 0]
        spec = _annotations(m)
        self.thruster_names, self._thr_site, self._thr_dir = _thrusters(m, spec)
        free = [j for j in range(m.njnt) if m.jnt_type[j] == _FREE]
        if spec is not None:
            self.vehicle_body = spec.vehicle_body_id
        else:
            self.vehicle_body = int(m.jnt_bodyid[free[0]]) if free else (1 if m.nbody > 1 else 0)
        self.joint_names = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in range(m.njnt)
                            if m.jnt_type[j] != _FREE]
        self._free_qpos = int(m.jnt_qposadr[free[0]]) if free else None
        self.ee_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "end_effector")

    # -- static -----------------------------------------------------------------------------
    def body_path(self, root, b):
        return f"{root}/{part(self.body_names[b])}"

    def log_static(self, rec, root, ghost=False):
        """Every geom once, static, in its body's frame (pose relative to the body)."""
        m = self.model
        for b, geoms in self.geoms.items():
            for name, g in geoms:
                arch = geom_archetype(m, g, ghost)
                if arch is None:
                    continue
                path = f"{self.body_path(root, b)}/{part(name)}"
                rec.log(path,
                        rr.Transform3D(translation=m.geom_pos[g], quaternion=wxyz_to_xyzw(m.geom_quat[g])),
                        arch, static=True)

    # -- replay -----------------------------------------------------------------------------
    def qpos_for(self, qpos):
        """Recorded qpos as this model's qpos (T x nq), or None when it cannot be replayed.

        A fixed-base run (vehicle welded, free joint removed) records only the arm: its qpos is
        padded with the vehicle's reference pose so it replays on the free-floating model too."""
        qpos = np.asarray(qpos, dtype=float)
        if qpos.ndim != 2:
            return None
        nq = self.model.nq
        if qpos.shape[1] == nq:
            return qpos
        if self._free_qpos == 0 and qpos.shape[1] == nq - 7:
            head = np.broadcast_to(self.model.qpos0[:7], (len(qpos), 7))
            return np.hstack([head, qpos])
        return None

    def replay(self, qpos):
        """World poses of every body and thruster at each row of ``qpos`` (mj_kinematics only:
        positions need no hydrodynamic callbacks)."""
        m, d = self.model, self._data
        T = len(qpos)
        h = len(self._thr_site)
        bp = np.empty((T, m.nbody, 3)); bq = np.empty((T, m.nbody, 4))
        tp = np.empty((T, h, 3)); ta = np.empty((T, h, 3))
        ee = np.empty((T, 3)) if self.ee_site >= 0 else np.empty((0, 3))
        for k in range(T):
            d.qpos[:] = qpos[k]
            mujoco.mj_kinematics(m, d)
            bp[k] = d.xpos
            bq[k] = d.xquat
            if self.ee_site >= 0:
                ee[k] = d.site_xpos[self.ee_site]
            if h:
                tp[k] = d.site_xpos[self._thr_site]
                R = d.site_xmat[self._thr_site].reshape(h, 3, 3)
                ta[k] = np.einsum("hij,hj->hi", R, self._thr_dir)
        return Poses(bp, wxyz_to_xyzw(bq), tp, ta, ee)

    def log_poses(self, rec, root, index, poses):
        """The whole world transform of every moving body at each sample of ``index``."""
        for b in self.moving:
            rec.send_columns(self.body_path(root, b), indexes=[index],
                             columns=rr.Transform3D.columns(translation=poses.body_pos[:, b],
                                                            quaternion=poses.body_quat[:, b]))

    def log_thrust(self, rec, root, index, poses, thrust):
        """One arrow per thruster along its thrust axis, THRUST_SCALE m per N (reverse thrust
        points backwards)."""
        h = len(self._thr_site)
        thrust = np.asarray(thrust, dtype=float)
        if h == 0 or thrust.ndim != 2 or thrust.shape[1] != h:
            return False
        T = len(thrust)
        vec = poses.thruster_axis * (THRUST_SCALE * thrust)[:, :, None]
        rec.send_columns(f"{root}/thrusters", indexes=[index],
                         columns=rr.Arrows3D.columns(origins=poses.thruster_pos.reshape(-1, 3),
                                                     vectors=vec.reshape(-1, 3)).partition([h] * T))
        return True

    def log_thrusters_static(self, rec, root):
        if len(self._thr_site):
            rec.log(f"{root}/thrusters",
                    rr.Arrows3D.from_fields(labels=self.thruster_names, show_labels=False,
                                                                 colors=[[230, 60, 40]] * len(self._thr_site),
                                                                 radii=[0.008] * len(self._thr_site)),
                    static=True)


def log_current(rec, path, index, anchor, velocity):
    """The water velocity (world frame) as one arrow above ``anchor`` (T x 3)."""
    origin = np.asarray(anchor, dtype=float) + [0.0, 0.0, -CURRENT_LIFT]
    rec.send_columns(path, indexes=[index],
                     columns=rr.Arrows3D.columns(origins=origin,
                                                 vectors=CURRENT_SCALE * np.asarray(velocity, float)))
