"""The system description of a URVM: vehicle, modified-DH serial arm, hydrodynamics, thrusters.

Immutable data (frozen dataclasses, validated on construction); the algorithms live in
``aba.py``/``rnea.py``. Conventions (same as the plant and its MJCF annotations):

- Vehicle body frame {0}: the state's eta/nu refer to it. ``Vehicle.com`` is the CoM in {0}
  (thesis: the frame is at the CoM, com = 0). Wrenches at the API are at the CoM.
- Link i frame {i}: Craig's modified DH frame (eq 2.22-2.24): origin on joint axis i, z along
  it. ``Link.alpha, a`` are alpha_{i-1}, a_{i-1}; ``d, theta`` the constant parts of d_i,
  theta_i; the joint variable q_i adds to theta_i (revolute) or d_i (prismatic).
- Link mass properties: CoM in {i}, 3x3 inertia about the CoM in {i} axes (READING-NOTES #9).
- Hydrodynamics per body: added mass 6x6 in Fossen order at the body frame origin, displaced
  mass and centre of buoyancy (body frame), drag geometry (a box for the vehicle, a cylinder
  for a link) and coefficients; ``hydro=None`` means the body feels no fluid.
- Thrusters: position about the vehicle CoM and unit direction, vehicle body frame; Healey
  parameters (Appendix E.3).
"""
from dataclasses import dataclass, field, replace
from typing import Optional

import numpy as np

from ..hydro import added_mass_matrix
from ..thrusters import HealeyParams, thruster_map
from .spatial import quat_of_rotation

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


def inertia_matrix(values, where):
    """A validated 3x3 rotational inertia about the CoM: 3 numbers (principal, in the body axes)
    or a 3x3 matrix. Must be symmetric, positive definite and satisfy the triangle inequality."""
    a = np.array(values, dtype=float)
    if a.shape == (3,):
        a = np.diag(a)
    elif a.shape != (3, 3):
        raise ValueError(f"{where}: inertia must be 3 numbers (diagonal) or a 3x3 matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: inertia is not finite: {a.tolist()}")
    scale = max(1.0, float(np.max(np.abs(a))))
    if np.max(np.abs(a - a.T)) > 1e-12 * scale:
        i, j = np.unravel_index(np.argmax(np.abs(a - a.T)), a.shape)
        raise ValueError(f"{where}: inertia is not symmetric: I[{i},{j}] = {a[i, j]} but I[{j},{i}] = {a[j, i]}")
    a = 0.5 * (a + a.T)
    ev = np.linalg.eigvalsh(a)
    if ev[0] <= 0.0:
        raise ValueError(f"{where}: inertia is singular or not positive definite "
                         f"(principal moments {ev.tolist()}); every body needs three positive moments")
    if ev[0] + ev[1] < ev[2] * (1.0 - 1e-9):
        raise ValueError(f"{where}: principal moments {ev.tolist()} violate the triangle inequality "
                         f"(I1 + I2 >= I3); no rigid body has this inertia")
    return _frozen(a)


@dataclass(frozen=True, eq=False)
class BoxDrag:
    """Strip-theory drag of a box centred on and aligned with the body frame (eq 4.8-4.10)."""
    size: np.ndarray        # edge lengths L W H (m)
    area: np.ndarray        # frontal areas A_x A_y A_z (m^2)
    coef: np.ndarray        # C_x C_y C_z
    rot_coef: np.ndarray    # 3x3: row = rotation axis, column = face normal (diagonal unused)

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
        ax = _vec(self.axis, 3, "CylinderDrag.axis")
        if np.linalg.norm(ax) == 0:
            raise ValueError("CylinderDrag.axis must be a non-zero vector")
        object.__setattr__(self, "axis", _frozen(ax / np.linalg.norm(ax)))
        object.__setattr__(self, "half_length", _scalar(self.half_length, "CylinderDrag.half_length", positive=True))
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
    drag: Optional[object] = None   # BoxDrag | CylinderDrag | None

    def __post_init__(self):
        object.__setattr__(self, "added_mass", _frozen(added_mass_matrix(self.added_mass, "Hydro.added_mass")))
        object.__setattr__(self, "displaced_mass", _scalar(self.displaced_mass, "Hydro.displaced_mass", nonneg=True))
        object.__setattr__(self, "buoyancy_center", _vec(self.buoyancy_center, 3, "Hydro.buoyancy_center"))
        if self.drag is not None and not isinstance(self.drag, (BoxDrag, CylinderDrag)):
            raise ValueError(f"Hydro.drag must be a BoxDrag, a CylinderDrag or None, got {type(self.drag).__name__}")

    def scaled(self, s):
        """Added mass and drag coefficients times s (buoyancy is geometry, not a coefficient)."""
        return replace(self, added_mass=self.added_mass * s, drag=None if self.drag is None else self.drag.scaled(s))


def _check_name(name, what):
    if not isinstance(name, str) or not name or any(c in name for c in ':"<>& \t\n'):
        raise ValueError(f"{what} name must be a non-empty string without spaces, ':', quotes, '<', '>' or '&'; "
                         f"got {name!r}")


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
    """The URV (link 0). ``size``: hull box L W H for drawing (the drag box lives in ``hydro``)."""
    mass: float
    inertia: np.ndarray
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    hydro: Optional[Hydro] = None
    size: np.ndarray = field(default_factory=lambda: np.array([0.6, 0.4, 0.15]))
    name: str = "vehicle"

    def __post_init__(self):
        _body_fields(self, "vehicle")
        object.__setattr__(self, "size", _vec(self.size, 3, f"vehicle {self.name!r}: size", positive=True))


@dataclass(frozen=True, eq=False)
class Link:
    """One manipulator link and its inboard joint, modified DH (eq 2.22-2.23)."""
    name: str
    joint: str                      # "revolute" | "prismatic"
    alpha: float                    # alpha_{i-1} (rad)
    a: float                        # a_{i-1} (m)
    d: float                        # constant part of d_i (m)
    theta: float                    # constant part of theta_i (rad)
    mass: float
    com: np.ndarray
    inertia: np.ndarray             # about the CoM, link-frame axes
    hydro: Optional[Hydro] = None
    radius: float = 0.0327          # drawing (and geometry-derived presets)
    length: float = 0.298           # drawing: cylinder from the joint along x

    def __post_init__(self):
        _body_fields(self, "link")
        if self.joint not in JOINT_TYPES:
            raise ValueError(f"link {self.name!r}: joint type must be one of {JOINT_TYPES}, got {self.joint!r}")
        for f in ("alpha", "a", "d", "theta"):
            object.__setattr__(self, f, _scalar(getattr(self, f), f"link {self.name!r}: DH {f}"))
        object.__setattr__(self, "radius", _scalar(self.radius, f"link {self.name!r}: radius", nonneg=True))
        object.__setattr__(self, "length", _scalar(self.length, f"link {self.name!r}: length", nonneg=True))

    def transform(self, q):
        """(R, p): orientation and origin of frame i in frame i-1 at joint value q (eq 2.23-2.24)."""
        th, d = (self.theta + q, self.d) if self.joint == "revolute" else (self.theta, self.d + q)
        ca, sa = np.cos(self.alpha), np.sin(self.alpha)
        ct, st = np.cos(th), np.sin(th)
        R = np.array(((ct, -st, 0.0), (st * ca, ct * ca, -sa), (st * sa, ct * sa, ca)))
        return R, np.array((self.a, -sa * d, ca * d))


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
        d = _vec(self.direction, 3, f"thruster {self.name!r}: direction")
        if np.linalg.norm(d) == 0:
            raise ValueError(f"thruster {self.name!r}: direction must be a non-zero vector")
        object.__setattr__(self, "direction", _frozen(d / np.linalg.norm(d)))
        if not isinstance(self.params, HealeyParams):
            raise ValueError(f"thruster {self.name!r}: params must be HealeyParams, got {type(self.params).__name__}")
        self.params.validate(f"thruster {self.name!r}")


def dh_links(dh, joint_types=None, *, names=None, **link_kwargs):
    """Links from a modified-DH table: one row [alpha_{i-1}, a_{i-1}, d_i, theta_i] per link
    (the constant parts; the joint variable adds to theta or d). ``joint_types``: one of
    "revolute"/"prismatic" per row (default all revolute); ``link_kwargs``: mass, com, inertia,
    hydro, radius, length shared by every link (or a Python list with one entry per link)."""
    table = np.asarray(dh, dtype=float)
    if table.ndim != 2 or table.shape[1] != 4:
        raise ValueError(f"DH table must have shape (n, 4) with rows [alpha_(i-1), a_(i-1), d_i, theta_i], "
                         f"got shape {table.shape}")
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
        links.append(Link(name=names[i], joint=jt, alpha=row[0], a=row[1], d=row[2], theta=row[3], **kw))
    return tuple(links)


# -- the thesis URVM (Appendix E, Table 5.1; the numbers of mjcf/urvm.xml) -------------------------
_THESIS_VEHICLE_DRAG = BoxDrag(size=(0.596, 0.444, 0.154), area=(0.061, 0.085, 0.2646), coef=(1.07, 1.07, 1.07),
                               rot_coef=((0, 2.646, 2.093), (2.046, 0, 2.205), (2.646, 1.555, 0)))
_L = 0.298
_LINK_HYDRO = Hydro(added_mass=(0, 0.1078, 0.1078, 0, 0.0017, 0.0017), displaced_mass=1.0,
                    buoyancy_center=(0.11, 0, 0),
                    drag=CylinderDrag(center=(_L / 2, 0, 0), axis=(1, 0, 0), half_length=_L / 2, radius=0.0327,
                                      coef=1.1))
# READING-NOTES #9: the thesis' 0.0137 is about the joint; about the CoM 0.0137 - 1 * 0.11^2 = 0.0016;
# axial inertia 1/2 m r^2 = 5.35e-4 with r = 0.0327 m (zero is no rigid body).
_LINK_MASS = dict(mass=1.0, com=(0.11, 0, 0), inertia=(0.000535, 0.0016, 0.0016))


def _thesis_vehicle():
    return Vehicle(mass=32.0, inertia=(0.498, 0.878, 1.254), com=(0, 0, 0), size=(0.596, 0.444, 0.154),
                   hydro=Hydro(added_mass=(16.54, 18, 115.8, 2.654, 3.438, 0.249), displaced_mass=32.0,
                               buoyancy_center=(0, 0, -0.0254), drag=_THESIS_VEHICLE_DRAG))


def _thesis_thrusters():
    # Layout of mjcf/urvm.xml (READING-NOTES #14): two surge (differential for yaw), two sway.
    return (Thruster("surge_port", (-0.25, -0.15, 0), (1, 0, 0)),
            Thruster("surge_stbd", (-0.25, 0.15, 0), (1, 0, 0)),
            Thruster("sway_fwd", (0.2, 0, 0), (0, 1, 0)),
            Thruster("sway_aft", (-0.2, 0, 0), (0, 1, 0)))


def _chain_alphas(n):
    # Table 5.1 for the first three (0, -pi/2, 0), then alternating so that long chains stay spatial.
    pattern = (0.0, -np.pi / 2, 0.0, np.pi / 2)
    return [pattern[i % 4] for i in range(n)]


@dataclass(frozen=True, eq=False)
class URVM:
    """A complete URVM description. Build with ``URVM.thesis()``, ``URVM.serial_chain(n)``,
    ``URVM.from_dh(...)`` or directly; derive with ``.estimated(...)``, ``.dry()``."""
    vehicle: Vehicle
    links: tuple = ()
    thrusters: tuple = ()
    end_effector: Optional[np.ndarray] = None   # in the last link frame (m)
    density: float = 998.0                       # rho (kg/m^3)
    gravity: float = 9.81                        # g, along world +z (z down)
    thruster_dynamics: bool = True               # False: no Healey states (estimated(thrusters=False))
    added_mass_coriolis: bool = True             # False: -C_A(nu_r) nu_r dropped (estimated model)
    name: str = "urvm"

    def __post_init__(self):
        if not isinstance(self.vehicle, Vehicle):
            raise ValueError(f"URVM.vehicle must be a Vehicle, got {type(self.vehicle).__name__}")
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "thrusters", tuple(self.thrusters))
        for i, l in enumerate(self.links):
            if not isinstance(l, Link):
                raise ValueError(f"URVM.links[{i}] must be a Link, got {type(l).__name__}")
        for i, t in enumerate(self.thrusters):
            if not isinstance(t, Thruster):
                raise ValueError(f"URVM.thrusters[{i}] must be a Thruster, got {type(t).__name__}")
        names = [self.vehicle.name] + [l.name for l in self.links]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"URVM: body names must be unique, repeated: {dup}")
        tn = [t.name for t in self.thrusters]
        if len(set(tn)) != len(tn):
            raise ValueError(f"URVM: thruster names must be unique, got {tn}")
        if self.end_effector is not None:
            if not self.links:
                raise ValueError("URVM.end_effector needs at least one link")
            object.__setattr__(self, "end_effector", _vec(self.end_effector, 3, "URVM.end_effector"))
        object.__setattr__(self, "density", _scalar(self.density, "URVM.density", nonneg=True))
        object.__setattr__(self, "gravity", _scalar(self.gravity, "URVM.gravity"))
        _check_name(self.name, "URVM")

    # -- queries ----------------------------------------------------------------------------
    @property
    def n_joints(self):
        return len(self.links)

    @property
    def n_thrusters(self):
        return len(self.thrusters)

    @property
    def joint_names(self):
        return tuple(f"q{i + 1}" for i in range(self.n_joints))

    @property
    def thruster_names(self):
        return tuple(t.name for t in self.thrusters)

    def thruster_map(self):
        """Lambda (eq 4.46), 6 x h, body frame, about the vehicle CoM."""
        if not self.thrusters:
            return np.zeros((6, 0))
        return thruster_map(np.array([t.position for t in self.thrusters]),
                            np.array([t.direction for t in self.thrusters]))

    # -- presets ----------------------------------------------------------------------------
    @classmethod
    def thesis(cls):
        """Appendix E / Table 5.1 with READING-NOTES #6-#9 and #14: the system of mjcf/urvm.xml."""
        return cls.serial_chain(3)

    @classmethod
    def from_dh(cls, dh, joint_types=None, *, vehicle=None, thrusters=None, end_effector=None, names=None,
                **link_kwargs):
        """A URVM from a modified-DH table (see ``dh_links``). Vehicle, thrusters and the link
        properties not given (mass, com, inertia, hydro, radius, length) default to the thesis'."""
        kw = dict(_LINK_MASS, hydro=_LINK_HYDRO)
        kw.update(link_kwargs)
        links = dh_links(dh, joint_types, names=names, **kw)
        return cls(vehicle=_thesis_vehicle() if vehicle is None else vehicle, links=links,
                   thrusters=_thesis_thrusters() if thrusters is None else thrusters,
                   end_effector=end_effector if end_effector is not None or not links else (_L, 0, 0))

    @classmethod
    def serial_chain(cls, n_links, *, joint_types=None, link_length=_L, **overrides):
        """The thesis vehicle carrying an n-link arm of thesis links (for scaling studies).
        Links 1-3 are Table 5.1 (alpha 0, -pi/2, 0; mount 0.298 m ahead of the CoM); further
        links alternate alpha = +pi/2, 0, -pi/2, 0. Link properties can be overridden (mass, com,
        inertia, hydro, radius, length), e.g. ``joint_types=["revolute", "prismatic", ...]``."""
        if int(n_links) != n_links or n_links < 0:
            raise ValueError(f"n_links must be a non-negative integer, got {n_links!r}")
        n = int(n_links)
        dh = np.array([[al, link_length, 0.0, 0.0] for al in _chain_alphas(n)]).reshape(n, 4)
        kw = dict(_LINK_MASS, hydro=_LINK_HYDRO, radius=0.0327, length=link_length)
        if link_length != _L and "hydro" not in overrides:
            kw["hydro"] = replace(_LINK_HYDRO, drag=replace(_LINK_HYDRO.drag, center=(link_length / 2, 0, 0),
                                                            half_length=link_length / 2))
        kw.update(overrides)
        return cls.from_dh(dh, joint_types, end_effector=(link_length, 0, 0) if n else None, **kw)

    # -- derived descriptions ---------------------------------------------------------------
    def _map_hydro(self, fn):
        v = replace(self.vehicle, hydro=None if self.vehicle.hydro is None else fn(self.vehicle.hydro))
        links = tuple(replace(l, hydro=None if l.hydro is None else fn(l.hydro)) for l in self.links)
        return replace(self, vehicle=v, links=links)

    def estimated(self, scale=1.6, added_mass_coriolis=False, thrusters=False):
        """A controller's estimate of this system: added-mass and drag coefficients times ``scale``
        (the thesis' comparative study uses 60% error, scale 1.6), optionally without the added-mass
        Coriolis terms and without thruster dynamics (thrust is then an input through ``wrench``;
        the thrusters' geometry and parameters stay, so ``thruster_map()`` still works)."""
        s = _scalar(scale, "estimated(scale)", nonneg=True)
        out = self._map_hydro(lambda h: h.scaled(s))
        return replace(out, added_mass_coriolis=bool(added_mass_coriolis) and self.added_mass_coriolis,
                       thruster_dynamics=bool(thrusters) and self.thruster_dynamics)

    def dry(self):
        """The same rigid system with no fluid at all: no added mass, drag, buoyancy or fluid-
        acceleration forces, density 0 (so the propellers produce no thrust either)."""
        return replace(self._map_hydro(lambda h: None), density=0.0)

    # -- MJCF -------------------------------------------------------------------------------
    def to_mjcf(self, path=None):
        """An annotated MJCF of this description that ``urvm_mj.Plant`` loads (same frames,
        inertias, hydrodynamic and thruster annotations). Returns the XML text; writes it to
        ``path`` if given. Estimated-model flags (no added-mass Coriolis, no thruster dynamics)
        have no MJCF counterpart and are refused."""
        if not (self.added_mass_coriolis and self.thruster_dynamics):
            raise ValueError("to_mjcf: this description drops added-mass Coriolis terms or thruster dynamics "
                             "(an estimated model); the plant's MJCF always has both")
        xml = _MJCFWriter(self).xml()
        if path is not None:
            with open(path, "w") as f:
                f.write(xml)
        return xml


# -- MJCF writer ------------------------------------------------------------------------------
def _f(x):
    return " ".join(repr(float(v)) for v in np.asarray(x, dtype=float).ravel())


class _MJCFWriter:
    def __init__(self, desc):
        self.d = desc
        self.custom = [f'    <numeric name="urvm:fluid:density" data="{_f([desc.density])}"/>']

    def _inertial(self, body):
        I = body.inertia
        return (f'<inertial pos="{_f(body.com)}" mass="{_f([body.mass])}" '
                f'fullinertia="{_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>')

    def _hydro(self, name, h):
        if h is None:
            self.custom.append(f'    <numeric name="urvm:{name}:dry" data="1"/>')
            return
        self.custom.append(f'    <numeric name="urvm:{name}:added_mass" data="{_f(h.added_mass)}"/>')
        self.custom.append(f'    <numeric name="urvm:{name}:displaced_mass" data="{_f([h.displaced_mass])}"/>')
        self.custom.append(f'    <numeric name="urvm:{name}:buoyancy_center" data="{_f(h.buoyancy_center)}"/>')
        g = h.drag
        if isinstance(g, BoxDrag):
            self.custom.append(f'    <numeric name="urvm:{name}:drag_coef" data="{_f(g.coef)}"/>')
            self.custom.append(f'    <numeric name="urvm:{name}:drag_area" data="{_f(g.area)}"/>')
            self.custom.append(f'    <numeric name="urvm:{name}:rot_drag_coef" data="{_f(g.rot_coef)}"/>')
        elif isinstance(g, CylinderDrag):
            self.custom.append(f'    <numeric name="urvm:{name}:drag_coef" data="{_f([g.coef])}"/>')

    def _vehicle_geom(self, v):
        drag = v.hydro.drag if v.hydro is not None else None
        size = drag.size if isinstance(drag, BoxDrag) else v.size
        return f'<geom name="{v.name}_hull" type="box" size="{_f(np.asarray(size) / 2)}" rgba="0.95 0.75 0.1 1"/>'

    def _link_geom(self, link):
        drag = link.hydro.drag if link.hydro is not None else None
        if isinstance(drag, BoxDrag):   # the plant's box drag: a box centred on the body frame
            return f'<geom name="{link.name}" type="box" size="{_f(np.asarray(drag.size) / 2)}" rgba="0.3 0.5 0.9 1"/>'
        if isinstance(drag, CylinderDrag):
            c, e, h = drag.center, drag.axis, drag.half_length
            return (f'<geom name="{link.name}" type="cylinder" fromto="{_f(np.concatenate((c - h * e, c + h * e)))}" '
                    f'size="{_f([drag.radius])}" rgba="0.3 0.5 0.9 1"/>')
        if link.length > 0 and link.radius > 0:
            return (f'<geom name="{link.name}" type="cylinder" fromto="0 0 0 {_f([link.length])} 0 0" '
                    f'size="{_f([link.radius])}" rgba="0.3 0.5 0.9 1"/>')
        return f'<geom name="{link.name}" type="sphere" size="0.01" rgba="0.3 0.5 0.9 1"/>'

    def xml(self):
        d = self.d
        v = d.vehicle
        lines = [f'<mujoco model="{d.name}">',
                 '  <!-- Written by urvm_mj.model.URVM.to_mjcf(): world z down; each link body frame is its',
                 '       modified-DH frame; hydrodynamic and thruster parameters in <custom> (Fossen order). -->',
                 '  <compiler angle="radian" autolimits="true"/>',
                 f'  <option timestep="0.001" integrator="RK4" gravity="0 0 {_f([d.gravity])}" density="0" viscosity="0">',
                 '    <flag contact="disable"/>',
                 '  </option>',
                 '  <default>',
                 '    <geom contype="0" conaffinity="0" density="0"/>',
                 '    <site group="3"/>',
                 '  </default>',
                 '  <worldbody>',
                 f'    <body name="{v.name}" pos="0 0 0">',
                 f'      <freejoint name="{v.name}"/>',
                 f'      {self._inertial(v)}',
                 f'      {self._vehicle_geom(v)}']
        self._hydro(v.name, v.hydro)
        for t in d.thrusters:
            dvec = t.direction
            helper = np.array([0.0, 0.0, 1.0]) if abs(dvec[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
            y = np.cross(helper, dvec)
            y /= np.linalg.norm(y)
            R = np.column_stack((dvec, y, np.cross(dvec, y)))
            lines.append(f'      <site name="{t.name}" pos="{_f(v.com + t.position)}" quat="{_f(quat_of_rotation(R))}"/>')
            self.custom.append(f'    <numeric name="urvm:thruster:{t.name}" data="{_f(t.params.as_vector())}"/>')
        indent = "      "
        for i, link in enumerate(d.links):
            R, p = link.transform(0.0)
            lines.append(f'{indent}<body name="{link.name}" pos="{_f(p)}" quat="{_f(quat_of_rotation(R))}">')
            indent += "  "
            kind = "hinge" if link.joint == "revolute" else "slide"
            lines.append(f'{indent}<joint name="q{i + 1}" type="{kind}" axis="0 0 1"/>')
            lines.append(f'{indent}{self._inertial(link)}')
            lines.append(f'{indent}{self._link_geom(link)}')
            self._hydro(link.name, link.hydro)
        if d.links and d.end_effector is not None:
            lines.append(f'{indent}<site name="end_effector" pos="{_f(d.end_effector)}" group="0" size="0.015"/>')
        for _ in d.links:
            indent = indent[:-2]
            lines.append(f'{indent}</body>')
        lines += ['    </body>', '  </worldbody>', '  <actuator>']
        lines += [f'    <motor name="tau{i + 1}" joint="q{i + 1}"/>' for i in range(d.n_joints)]
        lines += [f'    <general name="{t.name}" site="{t.name}" dyntype="user" actdim="2" gaintype="fixed" '
                  f'gainprm="0" biastype="user"/>' for t in d.thrusters]
        lines += ['  </actuator>', '  <custom>'] + self.custom + ['  </custom>', '</mujoco>', '']
        return "\n".join(lines)
