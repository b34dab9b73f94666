"""The system description of a URVM: a vehicle carrying a kinematic tree of links, their
hydrodynamics and the thrusters. Immutable data (frozen dataclasses, validated on construction);
the algorithms live in ``model.py``/``aba.py``/``rnea.py``/``crba.py``.

Conventions (the same as the plant and its MJCF, ``mjcf_read.py``):

- Bodies are indexed 0 = vehicle, k = ``links[k - 1]``. ``Link.parent`` is the index of the body
  it hangs from (< k, so parents come first; a serial chain has parent k - 1).
- Vehicle body frame {0}: the state's eta/nu refer to it. ``Vehicle.com`` is the CoM in {0}
  (thesis: the frame is at the CoM, com = 0). Wrenches at the API are at the CoM.
- Link k: its body frame at q = 0 sits at ``pos`` with orientation ``quat`` ([w x y z]) in the
  parent's body frame (the MJCF body pos/quat). The joint moves it: a revolute joint turns it
  by q about ``axis`` (a unit vector in the link frame) through the point ``anchor`` (link frame;
  MuJoCo's joint pos); a prismatic joint translates it by q along ``axis``. Modified DH
  (eq 2.22-2.24) is one way to fill these: ``dh_links``/``URVM.from_dh``.
- Mass properties: CoM in the body frame, 3x3 inertia about the CoM in body axes (assumption A9).
- Hydrodynamics per body: added mass 6x6 in Fossen order at the body frame origin, displaced
  mass and centre of buoyancy (body frame), drag geometry (a box centred on and aligned with the
  body frame, or a cylinder) and coefficients; ``hydro=None`` means the body feels no fluid.
  These classes are the plant's too (``urvm_mj.plant.annotations``).
- Payloads: rigid loads welded to a body (``Payload``, ``URVM.with_payload``), in their own frame
  placed in that body's; they add no body index and no state (``Model`` merges them).
- Thrusters: on the vehicle; position about the vehicle CoM and unit direction, vehicle body
  frame; Healey parameters (Appendix E.3).
"""

import functools
from dataclasses import dataclass, field, fields, replace
from typing import Optional

import numpy as np

from ..hydro import added_mass_matrix
from ..thrusters import HealeyParams, thruster_map

JOINT_TYPES = ("revolute", "prismatic")


def _vec(x, n, where, positive=False, nonneg=False):
    a = np.array(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{where}: expected {n} numbers, got {a.size}: {np.asarray(x).tolist()}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: not finite: {a.tolist()}")
    if positive and np.any(a <= 0):
        raise ValueError(f"{where}: must be > 0, got {a.tolist()}")
    if nonneg and np.any(a < 0):
        raise ValueError(f"{where}: must be >= 0, got {a.tolist()}")
    a.setflags(write=False)
    return a


def _scalar(x, where, positive=False, nonneg=False):
    return float(_vec([x], 1, where, positive, nonneg)[0])


def _frozen(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _unit(x, where):
    a = _vec(x, 3, where)
    n = float(np.linalg.norm(a))
    if n == 0.0:
        raise ValueError(f"{where} must be a non-zero vector")
    return a if n == 1.0 else _frozen(a / n)


def _quat(x, where):
    q = _vec(x, 4, where)
    n = float(np.linalg.norm(q))
    if n == 0.0:
        raise ValueError(f"{where}: a quaternion [w x y z] must be non-zero")
    # MuJoCo leaves a quaternion within 1e-15 of unit length as it is: so do we (exact round trip)
    return q if abs(n - 1.0) <= 1e-15 else _frozen(q / n)


def rotation_of_quat(q):
    """3x3 rotation of a unit quaternion [w x y z] (MuJoCo's mju_quat2Mat)."""
    w, x, y, z = (float(v) for v in q)
    return np.array(
        (
            (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
        )
    )


def inertia_matrix(values, where):
    """A validated 3x3 rotational inertia about the CoM: 3 numbers (principal, in the body axes)
    or a 3x3 matrix. Must be symmetric, positive definite and satisfy the triangle inequality."""
    a = np.array(values, dtype=float)
    if a.shape == (3,):
        a = np.diag(a)
    elif a.shape != (3, 3):
        raise ValueError(
            f"{where}: inertia must be 3 numbers (diagonal) or a 3x3 matrix, got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: inertia is not finite: {a.tolist()}")
    scale = max(1.0, float(np.max(np.abs(a))))
    if np.max(np.abs(a - a.T)) > 1e-12 * scale:
        i, j = np.unravel_index(np.argmax(np.abs(a - a.T)), a.shape)
        raise ValueError(
            f"{where}: inertia is not symmetric: I[{i},{j}] = {a[i, j]} but I[{j},{i}] = {a[j, i]}"
        )
    a = 0.5 * (a + a.T)
    ev = np.linalg.eigvalsh(a)
    if ev[0] <= 0.0:
        raise ValueError(
            f"{where}: inertia is singular or not positive definite "
            f"(principal moments {ev.tolist()}); every body needs three positive moments"
        )
    if ev[0] + ev[1] < ev[2] * (1.0 - 1e-9):
        raise ValueError(
            f"{where}: principal moments {ev.tolist()} violate the triangle inequality "
            f"(I1 + I2 >= I3); no rigid body has this inertia"
        )
    return _frozen(a)


@dataclass(frozen=True, eq=False)
class BoxDrag:
    """Strip-theory drag of a box centred on and aligned with the body frame (eq 4.8-4.10)."""

    size: np.ndarray  # edge lengths L W H (m)
    area: np.ndarray  # frontal areas A_x A_y A_z (m^2)
    coef: np.ndarray  # C_x C_y C_z
    rot_coef: np.ndarray  # 3x3: row = rotation axis, column = face normal (diagonal unused)

    def __post_init__(self):
        object.__setattr__(self, "size", _vec(self.size, 3, "BoxDrag.size", positive=True))
        object.__setattr__(self, "area", _vec(self.area, 3, "BoxDrag.area", nonneg=True))
        object.__setattr__(self, "coef", _vec(self.coef, 3, "BoxDrag.coef", nonneg=True))
        rc = _vec(np.asarray(self.rot_coef).reshape(-1), 9, "BoxDrag.rot_coef (3x3)", nonneg=True)
        object.__setattr__(self, "rot_coef", _frozen(rc.reshape(3, 3)))

    def scaled(self, s):
        return replace(self, coef=self.coef * s, rot_coef=self.rot_coef * s)


@dataclass(frozen=True, eq=False)
class CylinderDrag:
    """Normal-flow strip drag of a cylinder (eq 4.11): axis through ``center``, body frame."""

    center: np.ndarray
    axis: np.ndarray
    half_length: float
    radius: float
    coef: float

    def __post_init__(self):
        object.__setattr__(self, "center", _vec(self.center, 3, "CylinderDrag.center"))
        object.__setattr__(self, "axis", _unit(self.axis, "CylinderDrag.axis"))
        object.__setattr__(
            self, "half_length", _scalar(self.half_length, "CylinderDrag.half_length", positive=True)
        )
        object.__setattr__(self, "radius", _scalar(self.radius, "CylinderDrag.radius", positive=True))
        object.__setattr__(self, "coef", _scalar(self.coef, "CylinderDrag.coef", nonneg=True))

    def scaled(self, s):
        return replace(self, coef=self.coef * s)


@dataclass(frozen=True, eq=False)
class Hydro:
    """A body's hydrodynamic parameters (thesis 4.2): added mass 6x6 (Fossen order, at the body
    frame origin; 6 numbers = diagonal), displaced fluid mass, centre of buoyancy, drag."""

    added_mass: np.ndarray
    displaced_mass: float
    buoyancy_center: np.ndarray
    drag: Optional[object] = None  # BoxDrag | CylinderDrag | None

    def __post_init__(self):
        object.__setattr__(
            self, "added_mass", _frozen(added_mass_matrix(self.added_mass, "Hydro.added_mass"))
        )
        object.__setattr__(
            self, "displaced_mass", _scalar(self.displaced_mass, "Hydro.displaced_mass", nonneg=True)
        )
        object.__setattr__(self, "buoyancy_center", _vec(self.buoyancy_center, 3, "Hydro.buoyancy_center"))
        if self.drag is not None and not isinstance(self.drag, (BoxDrag, CylinderDrag)):
            raise ValueError(
                f"Hydro.drag must be a BoxDrag, a CylinderDrag or None, got {type(self.drag).__name__}"
            )

    def scaled(self, s):
        """Added mass and drag coefficients times s (buoyancy is geometry, not a coefficient)."""
        return replace(
            self, added_mass=self.added_mass * s, drag=None if self.drag is None else self.drag.scaled(s)
        )


def _check_name(name, what):
    if not isinstance(name, str) or not name or any(c in name for c in ':"<>& \t\n'):
        raise ValueError(
            f"{what} name must be a non-empty string without spaces, ':', quotes, '<', '>' or '&'; "
            f"got {name!r}"
        )


def _body_fields(obj, what):
    _check_name(obj.name, what)
    where = f"{what} {obj.name!r}"
    object.__setattr__(obj, "mass", _scalar(obj.mass, f"{where}: mass", positive=True))
    object.__setattr__(obj, "com", _vec(obj.com, 3, f"{where}: com"))
    object.__setattr__(obj, "inertia", inertia_matrix(obj.inertia, f"{where}: inertia"))
    if obj.hydro is not None and not isinstance(obj.hydro, Hydro):
        raise ValueError(f"{where}: hydro must be a Hydro or None, got {type(obj.hydro).__name__}")
    if obj.hydro is not None and isinstance(obj.hydro.drag, CylinderDrag) and what == "vehicle":
        raise ValueError(f"{where}: vehicle drag must be a BoxDrag (eq 4.8-4.10)")


@dataclass(frozen=True, eq=False)
class Vehicle:
    """The URV (body 0)."""

    mass: float
    inertia: np.ndarray
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    hydro: Optional[Hydro] = None
    name: str = "vehicle"

    def __post_init__(self):
        _body_fields(self, "vehicle")


@dataclass(frozen=True, eq=False)
class Link:
    """One link and its inboard joint (see the module docstring for the frames)."""

    name: str
    joint: str  # "revolute" | "prismatic"
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # about the CoM, link-frame axes
    hydro: Optional[Hydro] = None
    parent: Optional[int] = None  # body index; None: the previous body (a serial chain)
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))  # in the parent frame, q = 0
    quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))  # [w x y z], parent frame
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0, 1]))  # unit, link frame
    anchor: np.ndarray = field(default_factory=lambda: np.zeros(3))  # on the joint axis, link frame
    joint_name: Optional[str] = None  # None: "q<k>"
    # the joint's own passive terms (MuJoCo's joint armature, damping, stiffness, springref):
    # tau_joint = tau - damping qd - stiffness (q - springref), plus armature qdd on the joint's inertia
    armature: float = 0.0
    damping: float = 0.0
    stiffness: float = 0.0
    springref: float = 0.0

    def __post_init__(self):
        _body_fields(self, "link")
        where = f"link {self.name!r}"
        if self.joint not in JOINT_TYPES:
            raise ValueError(f"{where}: joint type must be one of {JOINT_TYPES}, got {self.joint!r}")
        if self.parent is not None and (not isinstance(self.parent, (int, np.integer)) or self.parent < 0):
            raise ValueError(
                f"{where}: parent must be a body index >= 0 (0 = the vehicle), got {self.parent!r}"
            )
        object.__setattr__(self, "pos", _vec(self.pos, 3, f"{where}: pos"))
        object.__setattr__(self, "quat", _quat(self.quat, f"{where}: quat"))
        object.__setattr__(self, "axis", _unit(self.axis, f"{where}: joint axis"))
        object.__setattr__(self, "anchor", _vec(self.anchor, 3, f"{where}: joint anchor"))
        if self.joint_name is not None:
            _check_name(self.joint_name, f"{where}: joint")
        for f in ("armature", "damping", "stiffness"):
            object.__setattr__(self, f, _scalar(getattr(self, f), f"{where}: joint {f}", nonneg=True))
        object.__setattr__(self, "springref", _scalar(self.springref, f"{where}: joint springref"))

    @property
    def rotation(self):
        """Orientation of the link frame in the parent frame at q = 0."""
        return rotation_of_quat(self.quat)

    def transform(self, q):
        """(R, p): orientation and origin of the link frame in the parent frame at joint value q."""
        R0 = self.rotation
        if self.joint == "prismatic":
            return R0, self.pos + R0 @ (self.axis * q)
        Rq = axis_rotation(self.axis, q)
        return R0 @ Rq, self.pos + R0 @ (self.anchor - Rq @ self.anchor)


def axis_rotation(axis, angle):
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    K = np.array(((0.0, -axis[2], axis[1]), (axis[2], 0.0, -axis[0]), (-axis[1], axis[0], 0.0)))
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


@dataclass(frozen=True, eq=False)
class Thruster:
    """A thruster on the vehicle: thrust along ``direction`` applied at ``position`` (about the CoM)."""

    name: str
    position: np.ndarray
    direction: np.ndarray
    params: HealeyParams = field(default_factory=HealeyParams)

    def __post_init__(self):
        _check_name(self.name, "thruster")
        object.__setattr__(self, "position", _vec(self.position, 3, f"thruster {self.name!r}: position"))
        object.__setattr__(self, "direction", _unit(self.direction, f"thruster {self.name!r}: direction"))
        if not isinstance(self.params, HealeyParams):
            raise ValueError(
                f"thruster {self.name!r}: params must be HealeyParams, got {type(self.params).__name__}"
            )
        self.params.validate(f"thruster {self.name!r}")


@dataclass(frozen=True, eq=False)
class Payload:
    """A rigid load welded to a body of the URVM (what the arm holds; thesis 7.3). It moves with
    that body and enters every algorithm exactly as a jointless child body would: its rigid
    inertia and added mass are transformed to the body's frame and added to the body's, its
    buoyancy merged with the body's, its drag evaluated in its own frame and added (``Model``).

    Its frame sits at ``pos`` with orientation ``quat`` ([w x y z]) in the frame of body ``body``
    (0 = the vehicle, k = links[k - 1], -1 = the last link); with the defaults it is that body's
    frame. ``com`` and ``inertia`` (about the CoM), and ``hydro`` (added mass at the payload frame
    origin, displaced mass, centre of buoyancy, drag on a box centred on and aligned with the
    payload frame or a cylinder) are in the payload frame, as for any body (module docstring).
    ``URVM.with_payload(body, payload)`` attaches one; ``Payload.sphere`` builds a solid sphere.
    """

    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.full(3, 1e-3))
    hydro: Optional[Hydro] = None
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))
    name: str = "payload"
    body: int = -1

    def __post_init__(self):
        _body_fields(self, "payload")
        where = f"payload {self.name!r}"
        object.__setattr__(self, "pos", _vec(self.pos, 3, f"{where}: pos"))
        object.__setattr__(self, "quat", _quat(self.quat, f"{where}: quat"))
        if not isinstance(self.body, (int, np.integer)) or isinstance(self.body, bool) or self.body < -1:
            raise ValueError(f"{where}: body must be a body index >= 0 or -1 (the last link), "
                             f"got {self.body!r}")

    @property
    def rotation(self):
        """Orientation of the payload frame in its body's frame."""
        return rotation_of_quat(self.quat)

    @property
    def wet_mass(self):
        """m - m_f: what the load weighs in water divided by g (kg; negative if it floats)."""
        return self.mass - (0.0 if self.hydro is None else self.hydro.displaced_mass)

    @classmethod
    def sphere(cls, mass, radius, *, fluid_density=998.0, drag_coef=0.47, added_mass_coef=0.5,
               pos=(0.0, 0.0, 0.0), name="payload", body=-1):
        """A solid homogeneous sphere centred at ``pos``: inertia 2/5 m r^2, displaced mass
        rho 4/3 pi r^3 with the centre of buoyancy at the centre, added mass
        ``added_mass_coef`` rho V on each translation (0.5: potential flow), no rotational added
        mass or drag, and quadratic drag -1/2 rho C_d pi r^2 |v| v written as a ``BoxDrag`` with
        the same area and coefficient on the three axes (``box_drag`` then is exactly the
        sphere's law: -1/2 rho A C v_j |v|)."""
        r = _scalar(radius, "Payload.sphere(radius)", positive=True)
        m = _scalar(mass, "Payload.sphere(mass)", positive=True)
        rho = _scalar(fluid_density, "Payload.sphere(fluid_density)", nonneg=True)
        cd = _scalar(drag_coef, "Payload.sphere(drag_coef)", nonneg=True)
        ca = _scalar(added_mass_coef, "Payload.sphere(added_mass_coef)", nonneg=True)
        mf = rho * 4.0 / 3.0 * np.pi * r**3
        drag = BoxDrag(size=np.full(3, 2 * r), area=np.full(3, np.pi * r * r), coef=np.full(3, cd),
                       rot_coef=np.zeros((3, 3)))
        hydro = Hydro(added_mass=[ca * mf] * 3 + [0.0] * 3, displaced_mass=mf,
                      buoyancy_center=np.zeros(3), drag=drag)
        return cls(mass=m, inertia=np.full(3, 0.4 * m * r * r), hydro=hydro, pos=pos, name=name, body=body)


def dh_rows(dh):
    table = np.asarray(dh, dtype=float)
    if table.ndim != 2 or table.shape[1] != 4:
        raise ValueError(
            f"DH table must have shape (n, 4) with rows [alpha_(i-1), a_(i-1), d_i, theta_i], "
            f"got shape {table.shape}"
        )
    return table


def dh_placement(alpha, a, d, theta):
    """(quat, pos) of a modified-DH frame in its parent at q = 0 (eq 2.23): R_x(alpha) R_z(theta)
    and origin (a, -sin(alpha) d, cos(alpha) d)."""
    ca, sa = np.cos(alpha / 2), np.sin(alpha / 2)
    ct, st = np.cos(theta / 2), np.sin(theta / 2)
    quat = (ca * ct, sa * ct, -sa * st, ca * st)  # q_x(alpha) * q_z(theta)
    return quat, (a, -np.sin(alpha) * d, np.cos(alpha) * d)


def dh_links(dh, joint_types=None, *, names=None, **link_kwargs):
    """A serial chain of links from a modified-DH table: one row [alpha_{i-1}, a_{i-1}, d_i, theta_i]
    per link (the constant parts; the joint variable adds to theta or d, so the joint axis is
    the link frame's z through its origin). ``joint_types``: one of "revolute"/"prismatic" per row
    (default all revolute); ``link_kwargs``: mass, com, inertia, hydro shared by every link (or a
    Python list with one entry per link)."""
    table = dh_rows(dh)
    n = table.shape[0]
    for k, v in link_kwargs.items():
        if isinstance(v, list) and len(v) != n:
            raise ValueError(f"link property {k!r}: a list needs one entry per link ({n}), got {len(v)}")
    types = ("revolute",) * n if joint_types is None else tuple(joint_types)
    if len(types) != n:
        raise ValueError(f"joint_types has {len(types)} entries for a DH table of {n} rows")
    names = tuple(names) if names is not None else tuple(f"link{i + 1}" for i in range(n))
    links = []
    for i, (row, jt) in enumerate(zip(table, types)):
        kw = {k: (v[i] if isinstance(v, list) else v) for k, v in link_kwargs.items()}
        quat, pos = dh_placement(*row)
        links.append(Link(name=names[i], joint=jt, parent=i, pos=pos, quat=quat, **kw))
    return tuple(links)


def _chain_alphas(n):
    # Table 5.1 for the first three (0, -pi/2, 0), then alternating so that long chains stay spatial.
    pattern = (0.0, -np.pi / 2, 0.0, np.pi / 2)
    return [pattern[i % 4] for i in range(n)]


@functools.lru_cache(maxsize=1)
def _thesis():
    from .mjcf_read import read_mjcf, shipped_thesis_mjcf

    return read_mjcf(shipped_thesis_mjcf())


@dataclass(frozen=True, eq=False)
class URVM:
    """A complete URVM description. Build with ``URVM.from_mjcf(...)``, ``URVM.thesis()``,
    ``URVM.serial_chain(n)``, ``URVM.from_dh(...)`` or directly; derive with ``.estimated(...)``,
    ``.dry()``, ``.with_payload(body, Payload(...))``, ``.without_payloads()``; write with
    ``.to_mjcf()``."""

    vehicle: Vehicle
    links: tuple = ()
    thrusters: tuple = ()
    end_effector: Optional[np.ndarray] = None  # in the frame of body end_effector_body (m)
    density: float = 998.0  # rho (kg/m^3)
    gravity: float = 9.81  # g, along world +z (z down)
    thruster_dynamics: bool = True  # False: no Healey states (estimated(thrusters=False))
    added_mass_coriolis: bool = True  # False: -C_A(nu_r) nu_r dropped (estimated model)
    name: str = "urvm"
    end_effector_body: int = -1  # body index (0 = vehicle); -1: the last link
    payloads: tuple = ()  # Payloads welded to bodies (with_payload); each one's .body is resolved

    def __post_init__(self):
        if not isinstance(self.vehicle, Vehicle):
            raise ValueError(f"URVM.vehicle must be a Vehicle, got {type(self.vehicle).__name__}")
        links = []
        for i, l in enumerate(self.links):
            if not isinstance(l, Link):
                raise ValueError(f"URVM.links[{i}] must be a Link, got {type(l).__name__}")
            k = i + 1
            parent = k - 1 if l.parent is None else int(l.parent)
            if parent >= k:
                raise ValueError(
                    f"link {l.name!r} (body {k}): parent {parent} must be an earlier body "
                    f"(0 = the vehicle, k = links[k-1]; parents come first)"
                )
            if l.parent != parent or l.joint_name is None:
                l = replace(l, parent=parent, joint_name=l.joint_name or f"q{k}")
            links.append(l)
        object.__setattr__(self, "links", tuple(links))
        object.__setattr__(self, "thrusters", tuple(self.thrusters))
        for i, t in enumerate(self.thrusters):
            if not isinstance(t, Thruster):
                raise ValueError(f"URVM.thrusters[{i}] must be a Thruster, got {type(t).__name__}")
        names = [self.vehicle.name] + [l.name for l in self.links]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"URVM: body names must be unique, repeated: {dup}")
        jn = [l.joint_name for l in self.links]
        if len(set(jn)) != len(jn):
            raise ValueError(f"URVM: joint names must be unique, got {jn}")
        tn = [t.name for t in self.thrusters]
        if len(set(tn)) != len(tn):
            raise ValueError(f"URVM: thruster names must be unique, got {tn}")
        nb = len(self.links) + 1
        eb = self.end_effector_body
        if not isinstance(eb, (int, np.integer)) or not -1 <= eb < nb:
            raise ValueError(
                f"URVM.end_effector_body must be a body index in [0, {nb - 1}] or -1 (the last "
                f"link), got {eb!r}"
            )
        if self.end_effector is not None:
            if eb == -1 and not self.links:
                raise ValueError("URVM.end_effector needs at least one link (or end_effector_body=0)")
            object.__setattr__(self, "end_effector", _vec(self.end_effector, 3, "URVM.end_effector"))
            object.__setattr__(self, "end_effector_body", nb - 1 if eb == -1 else int(eb))
        else:
            object.__setattr__(self, "end_effector_body", -1)
        object.__setattr__(self, "density", _scalar(self.density, "URVM.density", nonneg=True))
        object.__setattr__(self, "gravity", _scalar(self.gravity, "URVM.gravity"))
        _check_name(self.name, "URVM")
        self._check_payloads(names, nb)

    def _check_payloads(self, body_names, nb):
        out = []
        for i, p in enumerate(tuple(self.payloads)):
            if not isinstance(p, Payload):
                raise ValueError(f"URVM.payloads[{i}] must be a Payload, got {type(p).__name__}")
            b = nb - 1 if p.body == -1 else int(p.body)
            if p.body == -1 and nb == 1:
                raise ValueError(f"payload {p.name!r}: body -1 means the last link, but there are no links "
                                 f"(attach it to the vehicle with body 0)")
            if not 0 <= b < nb:
                raise ValueError(f"payload {p.name!r}: body {p.body} is not a body index in [0, {nb - 1}]")
            out.append(p if p.body == b else replace(p, body=b))
        names = body_names + [p.name for p in out]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"URVM: payload names must differ from each other and from the bodies' "
                             f"(they name MJCF bodies), repeated: {dup}")
        object.__setattr__(self, "payloads", tuple(out))

    # -- queries ----------------------------------------------------------------------------
    @property
    def bodies(self):
        """(vehicle, link 1, ..., link n): index = body index."""
        return (self.vehicle,) + self.links

    @property
    def parents(self):
        """Parent body index of every body (-1 for the vehicle)."""
        return (-1,) + tuple(l.parent for l in self.links)

    @property
    def n_joints(self):
        return len(self.links)

    @property
    def n_thrusters(self):
        return len(self.thrusters)

    @property
    def joint_names(self):
        return tuple(l.joint_name for l in self.links)

    @property
    def thruster_names(self):
        return tuple(t.name for t in self.thrusters)

    def thruster_map(self):
        """Lambda (eq 4.46), 6 x h, body frame, about the vehicle CoM."""
        if not self.thrusters:
            return np.zeros((6, 0))
        return thruster_map(
            np.array([t.position for t in self.thrusters]), np.array([t.direction for t in self.thrusters])
        )

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def from_mjcf(cls, mjcf, source=None):
        """The description of an annotated MJCF: a path, an XML string, an ``mujoco.MjSpec`` or a
        compiled ``mujoco.MjModel`` (see ``urvm_mj.model.mjcf_read`` for the rules)."""
        from .mjcf_read import read_mjcf

        return read_mjcf(mjcf, source)

    @classmethod
    def thesis(cls):
        """The shipped ``mjcf/urvm.xml`` (Appendix E / Table 5.1 with assumptions A6-A9, A14)."""
        return _thesis()

    @classmethod
    def from_dh(
        cls,
        dh,
        joint_types=None,
        *,
        vehicle=None,
        thrusters=None,
        end_effector=None,
        names=None,
        **link_kwargs,
    ):
        """A URVM from a modified-DH table (see ``dh_links``). Vehicle, thrusters and the link
        properties not given (mass, com, inertia, hydro) default to the thesis file's (link 1)."""
        th = cls.thesis()
        l1 = th.links[0]
        kw = dict(mass=l1.mass, com=l1.com, inertia=l1.inertia, hydro=l1.hydro)
        kw.update(link_kwargs)
        links = dh_links(dh, joint_types, names=names, **kw)
        if end_effector is None and links:
            end_effector = th.end_effector
        return cls(
            vehicle=th.vehicle if vehicle is None else vehicle,
            links=links,
            thrusters=th.thrusters if thrusters is None else thrusters,
            end_effector=end_effector,
            density=th.density,
            gravity=th.gravity,
        )

    @classmethod
    def serial_chain(cls, n_links, *, joint_types=None, link_length=None, **overrides):
        """The thesis vehicle carrying an n-link arm of thesis links (for scaling studies).
        Links 1-3 are Table 5.1 (alpha 0, -pi/2, 0; mount a link length ahead of the CoM); further
        links alternate alpha = +pi/2, 0, -pi/2, 0. Link properties can be overridden (mass, com,
        inertia, hydro), e.g. ``joint_types=["revolute", "prismatic", ...]``."""
        if int(n_links) != n_links or n_links < 0:
            raise ValueError(f"n_links must be a non-negative integer, got {n_links!r}")
        n = int(n_links)
        th = cls.thesis()
        L = float(th.links[0].pos[0]) if link_length is None else float(link_length)
        dh = np.array([[al, L, 0.0, 0.0] for al in _chain_alphas(n)]).reshape(n, 4)
        hydro = th.links[0].hydro
        if L != th.links[0].pos[0] and "hydro" not in overrides and isinstance(hydro.drag, CylinderDrag):
            hydro = replace(hydro, drag=replace(hydro.drag, center=(L / 2, 0, 0), half_length=L / 2))
        kw = dict(hydro=hydro)
        kw.update(overrides)
        return cls.from_dh(dh, joint_types, end_effector=(L, 0, 0) if n else None, **kw)

    def body_index(self, body):
        """The index of a body given by index (0 = vehicle, -1 = the last link) or by name."""
        nb = len(self.links) + 1
        if isinstance(body, str):
            names = [b.name for b in self.bodies]
            if body not in names:
                raise ValueError(f"no body named {body!r}; bodies: {names}")
            return names.index(body)
        if not isinstance(body, (int, np.integer)) or isinstance(body, bool) or not -1 <= body < nb:
            raise ValueError(f"body must be a name or an index in [0, {nb - 1}] or -1 (the last link), "
                             f"got {body!r}")
        if body == -1 and nb == 1:
            raise ValueError("body -1 means the last link, but this URVM has no links")
        return nb - 1 if body == -1 else int(body)

    def payloads_of(self, body):
        """The payloads welded to ``body`` (index or name)."""
        b = self.body_index(body)
        return tuple(p for p in self.payloads if p.body == b)

    # -- derived descriptions ---------------------------------------------------------------
    def with_payload(self, body, payload):
        """A new description with ``payload`` welded to ``body`` (index, -1 = the last link, or
        name); this one is unchanged (descriptions are immutable)."""
        if not isinstance(payload, Payload):
            raise ValueError(f"with_payload needs a Payload, got {type(payload).__name__}")
        return replace(self, payloads=self.payloads + (replace(payload, body=self.body_index(body)),))

    def without_payloads(self):
        """The same URVM holding nothing (a payload-blind controller's model)."""
        return replace(self, payloads=())

    def _map_hydro(self, fn):
        v = replace(self.vehicle, hydro=None if self.vehicle.hydro is None else fn(self.vehicle.hydro))
        links = tuple(replace(l, hydro=None if l.hydro is None else fn(l.hydro)) for l in self.links)
        loads = tuple(replace(p, hydro=None if p.hydro is None else fn(p.hydro)) for p in self.payloads)
        return replace(self, vehicle=v, links=links, payloads=loads)

    def estimated(self, scale=1.6, added_mass_coriolis=False, thrusters=False):
        """A controller's estimate of this system: added-mass and drag coefficients times ``scale``
        (the thesis' comparative study uses 60% error, scale 1.6), optionally without the added-mass
        Coriolis terms and without thruster dynamics (thrust is then an input through ``wrench``;
        the thrusters' geometry and parameters stay, so ``thruster_map()`` still works)."""
        s = _scalar(scale, "estimated(scale)", nonneg=True)
        out = self._map_hydro(lambda h: h.scaled(s))
        return replace(
            out,
            added_mass_coriolis=bool(added_mass_coriolis) and self.added_mass_coriolis,
            thruster_dynamics=bool(thrusters) and self.thruster_dynamics,
        )

    def dry(self):
        """The same rigid system with no fluid at all: no added mass, drag, buoyancy or fluid-
        acceleration forces, density 0 (so the propellers produce no thrust either)."""
        return replace(self._map_hydro(lambda h: None), density=0.0)

    # -- MJCF -------------------------------------------------------------------------------
    def to_mjcf(self, path=None):
        """An annotated MJCF of this description that ``urvm_mj.Plant`` loads and ``from_mjcf``
        reads back (general frames: body pos/quat, joint axis/pos). Returns the XML text; writes it
        to ``path`` if given. Estimated-model flags (no added-mass Coriolis, no thruster dynamics)
        have no MJCF counterpart and are refused."""
        if not (self.added_mass_coriolis and self.thruster_dynamics):
            raise ValueError(
                "to_mjcf: this description drops added-mass Coriolis terms or thruster dynamics "
                "(an estimated model); the plant's MJCF always has both"
            )
        from .mjcf_write import write_mjcf

        xml = write_mjcf(self)
        if path is not None:
            with open(path, "w") as f:
                f.write(xml)
        return xml


def differences(a, b, rtol=0.0, atol=0.0, where="URVM"):
    """Field-by-field differences of two descriptions (or any of their parts): a list of
    "path: a != b" strings, empty when equal. Floats compare with |a - b| <= atol + rtol |b|."""
    out = []
    if type(a) is not type(b):
        return [f"{where}: {type(a).__name__} != {type(b).__name__}"]
    if isinstance(a, (tuple, list)):
        if len(a) != len(b):
            return [f"{where}: {len(a)} entries != {len(b)}"]
        for i, (x, y) in enumerate(zip(a, b)):
            out += differences(x, y, rtol, atol, f"{where}[{i}]")
        return out
    if hasattr(a, "__dataclass_fields__") and not isinstance(a, HealeyParams):
        for f in fields(a):
            out += differences(getattr(a, f.name), getattr(b, f.name), rtol, atol, f"{where}.{f.name}")
        return out
    if isinstance(a, HealeyParams):
        a, b = a.as_vector(), b.as_vector()
    if isinstance(a, (np.ndarray, float)):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.shape != b.shape or not np.all(np.abs(a - b) <= atol + rtol * np.abs(b)):
            out.append(f"{where}: {a.tolist()} != {b.tolist()}")
        return out
    if a != b:
        out.append(f"{where}: {a!r} != {b!r}")
    return out
