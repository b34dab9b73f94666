"""Read the plant's hydrodynamic and thruster parameters from an MJCF's <custom> section.

The MJCF is the single source of truth for the plant. Names (README "Annotating your own vehicle"):

    urvm:fluid:density            rho (kg/m^3), default 998
    urvm:<body>:added_mass        6 (diagonal) or 36 (full, row-major) numbers, Fossen order, at the body frame
    urvm:<body>:displaced_mass    m_f (kg)
    urvm:<body>:buoyancy_center   3 numbers, body frame (default: the body's centre of mass)
    urvm:<body>:drag_coef         box: 3 (C_x C_y C_z); cylinder/capsule: 1
    urvm:<body>:drag_area         box only: 3 frontal areas (default: the box faces)
    urvm:<body>:rot_drag_coef     box only: 9 numbers, 3x3, row = rotation axis, column = face normal
    urvm:<body>:dry               1: this body is deliberately not annotated (no fluid forces)
    text urvm:<body>:drag_geom    the geom drag is computed on (default: the body's first box/cylinder/capsule)
    urvm:thruster                 Healey parameters for every thruster (HealeyParams.ORDER)
    urvm:thruster:<actuator>      per-thruster override

Thrusters are the actuators with dyntype="user", actdim="2" and a site transmission.
Every body of the model except the world must carry added_mass and displaced_mass (or dry).
"""
from dataclasses import dataclass
from typing import Optional

import mujoco
import numpy as np

from ..hydro import added_mass_matrix
from ..thrusters import HealeyParams
from ..state import quat_to_rotation

PREFIX = "urvm:"
BODY_FIELDS = {"added_mass", "displaced_mass", "buoyancy_center", "drag_coef", "drag_area",
               "rot_drag_coef", "dry"}


@dataclass(frozen=True)
class BoxDrag:
    size: np.ndarray        # edge lengths L W H (m)
    area: np.ndarray        # frontal areas (m^2)
    coef: np.ndarray        # C_x C_y C_z
    rot_coef: np.ndarray    # 3x3


@dataclass(frozen=True)
class CylinderDrag:
    center: np.ndarray      # body frame
    axis: np.ndarray        # unit, body frame
    half_length: float
    radius: float
    coef: float


@dataclass(frozen=True)
class BodyHydro:
    name: str
    body_id: int
    added_mass: np.ndarray  # 6x6, Fossen order, at the body frame origin
    displaced_mass: float
    buoyancy_center: np.ndarray
    drag: Optional[object]  # BoxDrag | CylinderDrag | None


@dataclass(frozen=True)
class Thruster:
    name: str
    actuator_id: int
    site_id: int
    act_adr: int
    direction: np.ndarray   # unit thrust direction in the site frame (actuator gear)
    params: HealeyParams


@dataclass(frozen=True)
class HydroSpec:
    """Everything the hydrodynamic layer needs, read once from the compiled model."""
    density: float
    bodies: tuple
    thrusters: tuple
    vehicle_body_id: int          # the body carrying the free joint (or the base of the arm when welded)
    vehicle_name: str
    end_effector_site_id: int     # -1 if the model has none
    arm_joint_ids: tuple          # hinge/slide joints, in order


def _numerics(m):
    out = {}
    for i in range(m.nnumeric):
        name = m.numeric(i).name
        adr, size = m.numeric_adr[i], m.numeric_size[i]
        out[name] = np.array(m.numeric_data[adr:adr + size], dtype=float)
    return out


def _texts(m):
    out = {}
    for i in range(m.ntext):
        t = m.text(i)
        out[t.name] = t.data
    return out


def _vehicle_body(m, source):
    for j in range(m.njnt):
        if m.jnt_type[j] == int(mujoco.mjtJoint.mjJNT_FREE):
            return int(m.jnt_bodyid[j])
    # Welded (fixed-base) variant: the vehicle is the first body below the world.
    for b in range(1, m.nbody):
        if m.body_parentid[b] == 0:
            return b
    raise ValueError(f"{source}: no body below the world; nothing to simulate")


def _drag_geom(m, body, texts, where):
    key = f"{PREFIX}{body}:drag_geom"
    bid = m.body(body).id
    if key in texts:
        gname = texts[key].strip()
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, gname)
        if gid < 0 or m.geom_bodyid[gid] != bid:
            raise ValueError(f"{where}: {key} names geom {gname!r}, which is not a geom of body {body!r}")
        return gid
    kinds = (int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_CAPSULE))
    for g in range(m.body_geomadr[bid], m.body_geomadr[bid] + m.body_geomnum[bid]):
        if m.geom_type[g] in kinds:
            return g
    raise ValueError(f"{where}: body {body!r} has drag_coef but no box, cylinder or capsule geom to compute drag on")


def _drag(m, body, num, texts, where):
    key = f"{PREFIX}{body}:drag_coef"
    if key not in num:
        return None
    g = _drag_geom(m, body, texts, where)
    coef = num[key]
    if not np.all(np.isfinite(coef)) or np.any(coef < 0):
        raise ValueError(f"{where}: {key} must be finite and >= 0, got {coef.tolist()}")
    gtype = m.geom_type[g]
    if gtype == int(mujoco.mjtGeom.mjGEOM_BOX):
        R = quat_to_rotation(m.geom_quat[g])
        if np.max(np.abs(m.geom_pos[g])) > 1e-12 or np.max(np.abs(R - np.eye(3))) > 1e-12:
            raise ValueError(f"{where}: box drag needs body {body!r}'s box geom centred on and aligned "
                             f"with the body frame (pos {m.geom_pos[g].tolist()}, quat {m.geom_quat[g].tolist()})")
        size = 2.0 * m.geom_size[g].copy()
        if coef.size != 3:
            raise ValueError(f"{where}: {key} for a box needs 3 numbers (C_x C_y C_z), got {coef.size}")
        area = num.get(f"{PREFIX}{body}:drag_area", np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]]))
        if area.size != 3 or np.any(area < 0) or not np.all(np.isfinite(area)):
            raise ValueError(f"{where}: {PREFIX}{body}:drag_area needs 3 finite areas >= 0, got {area.tolist()}")
        rot = num.get(f"{PREFIX}{body}:rot_drag_coef", np.zeros(9))
        if rot.size != 9 or not np.all(np.isfinite(rot)) or np.any(rot < 0):
            raise ValueError(f"{where}: {PREFIX}{body}:rot_drag_coef needs 9 finite numbers >= 0 (3x3), got {rot.tolist()}")
        return BoxDrag(size=size, area=area, coef=coef, rot_coef=rot.reshape(3, 3))
    if coef.size != 1:
        raise ValueError(f"{where}: {key} for a cylinder needs 1 number, got {coef.size}")
    R = quat_to_rotation(m.geom_quat[g])
    return CylinderDrag(center=m.geom_pos[g].copy(), axis=R[:, 2].copy(), half_length=float(m.geom_size[g][1]),
                        radius=float(m.geom_size[g][0]), coef=float(coef[0]))


def parse(m: mujoco.MjModel, source: str = "MJCF") -> HydroSpec:
    """Validate and collect the annotations of a compiled model. Errors name body, field and value."""
    num = _numerics(m)
    texts = _texts(m)
    body_names = {m.body(b).name for b in range(1, m.nbody)}
    act_names = {m.actuator(a).name for a in range(m.nu)}
    for key in list(num) + list(texts):
        if not key.startswith(PREFIX):
            continue
        parts = key[len(PREFIX):].split(":")
        if parts[0] == "fluid" and parts[1:] == ["density"]:
            continue
        if parts[0] == "thruster" and (len(parts) == 1 or (len(parts) == 2 and parts[1] in act_names)):
            continue
        if len(parts) == 2 and parts[0] in body_names and (parts[1] in BODY_FIELDS or parts[1] == "drag_geom"):
            continue
        raise ValueError(f"{source}: unknown annotation {key!r} (bodies: {sorted(body_names)}, "
                         f"body fields: {sorted(BODY_FIELDS | {'drag_geom'})})")

    rho = num.get(f"{PREFIX}fluid:density", np.array([998.0]))
    if rho.size != 1 or not np.isfinite(rho[0]) or rho[0] < 0:
        raise ValueError(f"{source}: {PREFIX}fluid:density must be one finite number >= 0, got {rho.tolist()}")

    bodies = []
    for b in range(1, m.nbody):
        name = m.body(b).name
        where = f"{source}, body {name!r}"
        if not name:
            raise ValueError(f"{source}: body #{b} has no name; hydrodynamic annotations are keyed by body name")
        if num.get(f"{PREFIX}{name}:dry", np.zeros(1))[0] == 1:
            continue
        missing = [f for f in ("added_mass", "displaced_mass") if f"{PREFIX}{name}:{f}" not in num]
        if missing:
            raise ValueError(f"{where}: missing hydrodynamic annotation(s) "
                             f"{', '.join(PREFIX + name + ':' + f for f in missing)} "
                             f"(or mark it dry with <numeric name=\"{PREFIX}{name}:dry\" data=\"1\"/>)")
        MA = added_mass_matrix(num[f"{PREFIX}{name}:added_mass"], f"{where}, field {PREFIX}{name}:added_mass")
        mf = num[f"{PREFIX}{name}:displaced_mass"]
        if mf.size != 1 or not np.isfinite(mf[0]) or mf[0] < 0:
            raise ValueError(f"{where}: {PREFIX}{name}:displaced_mass must be one finite number >= 0 kg, got {mf.tolist()}")
        cb = num.get(f"{PREFIX}{name}:buoyancy_center", m.body_ipos[b].copy())
        if cb.size != 3 or not np.all(np.isfinite(cb)):
            raise ValueError(f"{where}: {PREFIX}{name}:buoyancy_center must be 3 finite numbers, got {cb.tolist()}")
        bodies.append(BodyHydro(name=name, body_id=b, added_mass=MA, displaced_mass=float(mf[0]),
                                buoyancy_center=cb, drag=_drag(m, name, num, texts, where)))

    default = num.get(f"{PREFIX}thruster")
    thrusters = []
    for a in range(m.nu):
        if not (m.actuator_dyntype[a] == int(mujoco.mjtDyn.mjDYN_USER) and m.actuator_actnum[a] == 2
                and m.actuator_trntype[a] == int(mujoco.mjtTrn.mjTRN_SITE)):
            continue
        name = m.actuator(a).name
        vec = num.get(f"{PREFIX}thruster:{name}", default)
        if vec is None:
            raise ValueError(f"{source}: thruster actuator {name!r} has no Healey parameters "
                             f"({PREFIX}thruster or {PREFIX}thruster:{name})")
        gear = m.actuator_gear[a]
        if np.any(gear[3:] != 0) or not np.any(gear[:3] != 0):
            raise ValueError(f"{source}: thruster {name!r} gear must be a pure force direction [gx gy gz 0 0 0], "
                             f"got {gear.tolist()}")
        thrusters.append(Thruster(name=name, actuator_id=a, site_id=int(m.actuator_trnid[a, 0]),
                                  act_adr=int(m.actuator_actadr[a]), direction=gear[:3] / np.linalg.norm(gear[:3]),
                                  params=HealeyParams.from_vector(vec, f"{source}, thruster {name!r}")))

    vb = _vehicle_body(m, source)
    arm = tuple(j for j in range(m.njnt) if m.jnt_type[j] in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)))
    ee = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "end_effector")
    return HydroSpec(density=float(rho[0]), bodies=tuple(bodies), thrusters=tuple(thrusters),
                     vehicle_body_id=vb, vehicle_name=m.body(vb).name, end_effector_site_id=int(ee),
                     arm_joint_ids=arm)
