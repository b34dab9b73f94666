"""The parameters an identification can fit, chosen by name from an annotated MJCF, and the MJCF
with new values written into it (docs/identify.md, "Parameters").

Names (``NAME`` below; ``urvm-mj identify --params NAME ...``):

    BODY:mass                       the <inertial mass> of BODY (kg)
    BODY:com:x|y|z                  its <inertial pos> (m, body frame)
    BODY:displaced_mass             urvm:BODY:displaced_mass (kg)
    BODY:buoyancy_center:x|y|z      urvm:BODY:buoyancy_center (m, body frame)
    BODY:added_mass:X|Y|Z|K|M|N     a diagonal entry of urvm:BODY:added_mass (kg, kg m^2)
    BODY:added_mass:scale           the whole 6x6 urvm:BODY:added_mass times this factor (keeps it SPD)
    BODY:drag_coef[:x|y|z]          urvm:BODY:drag_coef (cylinder: one number; box: per face)
    BODY:rot_drag_coef:K|M|N        a row of urvm:BODY:rot_drag_coef (box), as the mean of its non-zero
                                    entries; the row is scaled, its shape kept
    joint:JOINT:damping|armature    the MJCF joint attribute (N m s/rad, kg m^2)
    imu:roll, imu:pitch             the IMU mount rotation (rad): the IMU frame is the body frame turned
                                    by M = Ry(pitch) Rx(roll) (ours, FRD; the IMU reads R M for a body
                                    at R); the measured attitude is corrected
                                    by it before anything is compared (``residuals.corrected_trial``)
    time_offset                     one per training trial, ``time_offset:ID`` (s): the IMU and mocap
                                    clocks' lag behind the joint clock

Every parameter has bounds and a Gaussian prior (mean = the file's value, sigma = a documented
default per kind, ``DEFAULTS``); ``select(..., priors={NAME: (mean, sigma)}, bounds={NAME: (lo, hi)})``
overrides them. Nothing global changes: ``ModelSource.xml(values)`` returns a new MJCF string (the file
as parsed, comments kept); the file itself is never written.
"""
import copy
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from ..model.mjcf_read import PREFIX
from ..resources import mjcf_path, shipped_mjcf

FOSSEN = "XYZKMN"
AXES = "xyz"
ROT_ROWS = "KMN"


class ParameterError(ValueError):
    """A parameter name, prior or bound that cannot be used; the message names it and the valid ones."""


@dataclass(frozen=True)
class Parameter:
    """One fitted number: where it lives, its prior N(mean, sigma) and its bounds."""
    name: str
    kind: str          # mass | com | numeric | numeric_row | added_mass_scale | joint | imu | time_offset
    nominal: float     # the file's value (the prior mean unless overridden)
    mean: float
    sigma: float
    lower: float
    upper: float
    unit: str
    target: tuple = () # kind-specific address (body, index, joint, trial id ...)

    @property
    def global_(self):
        """Whether every trial depends on it (a time offset belongs to one trial)."""
        return self.kind != "time_offset"


# (prior sigma, bounds) per kind, relative to the nominal value where it says rel. Why these numbers:
# docs/identify.md "Priors".
DEFAULTS = {
    "mass": dict(rel_sigma=0.02, rel_bound=0.2),           # weighed: a few percent
    "com": dict(sigma=0.005, bound=0.05),                   # m
    "displaced_mass": dict(rel_sigma=0.01, rel_bound=0.1),  # the authors tuned buoyancy to the resting roll
    "buoyancy_center": dict(sigma=0.005, bound=0.05),       # m
    "added_mass": dict(rel_sigma=0.5, lo=0.0, rel_hi=4.0),  # Wu vs von Benzon differ by up to 45 %
    "added_mass_scale": dict(sigma=0.5, lo=0.0, hi=4.0),
    "drag_coef": dict(rel_sigma=0.5, lo=0.0, rel_hi=5.0),
    "rot_drag_coef": dict(rel_sigma=0.5, lo=0.0, rel_hi=5.0),
    "damping": dict(sigma=0.05, lo=0.0, hi=2.0),            # N m s/rad; the shipped joints have none
    "armature": dict(sigma=1e-3, lo=0.0, hi=0.05),          # kg m^2
    "imu": dict(sigma=math.radians(1.0), bound=math.radians(5.0)),   # IMU - mocap: -0.7 ... +1.7 deg
    "time_offset": dict(sigma=0.1, bound=0.5),              # s
}
_FLOOR = 1e-6     # a sigma for a relative prior on a zero nominal value


def resolve_mjcf(spec):
    """A path from a path or the name of a shipped MJCF (``bluerov2-alpha5.xml`` or ``bluerov2-alpha5``)."""
    p = Path(spec)
    if p.is_file():
        return p
    names = shipped_mjcf()
    for n in (str(spec), f"{spec}.xml"):
        if n in names:
            return mjcf_path(n)
    raise FileNotFoundError(f"--mjcf {spec}: no such file and not a shipped model (shipped: "
                            f"{', '.join(names)})")


def _floats(text, where):
    try:
        return [float(v) for v in text.split()]
    except ValueError:
        raise ParameterError(f"{where}: data {text!r} is not a list of numbers") from None


def _fmt(x):
    return repr(float(x))


class ModelSource:
    """An annotated MJCF as an element tree: the parameters it offers and its text with new values."""

    def __init__(self, mjcf):
        self.path = resolve_mjcf(mjcf)
        self.text = self.path.read_text(encoding="utf-8-sig")
        try:
            builder = ET.TreeBuilder(insert_comments=True)
            self.root = ET.fromstring(self.text, parser=ET.XMLParser(target=builder))
        except ET.ParseError as e:
            raise ParameterError(f"{self.path}: not XML: {e}") from None
        if self.root.tag != "mujoco":
            raise ParameterError(f"{self.path}: the root element is <{self.root.tag}>, not <mujoco>")
        if self.root.find(".//include") is not None:
            raise ParameterError(f"{self.path}: <include> is not supported by identify (the parameters must "
                                 f"be in one file); merge the included files")
        start = re.search(r"<mujoco[\s>]", self.text)
        self.prolog = self.text[:start.start()] if start else ""
        try:
            self.model = mujoco.MjModel.from_xml_string(self.text) if not self._has_assets() else \
                mujoco.MjModel.from_xml_path(str(self.path))
        except Exception as e:
            raise ParameterError(f"{self.path}: MuJoCo could not compile it: {e}") from None
        self._absolute_asset_dirs()
        self.catalogue = self._catalogue()

    # -- what the file offers --------------------------------------------------------------------
    def _has_assets(self):
        return any(el.get("file") for el in self.root.iter()
                   if el.tag in ("mesh", "texture", "hfield", "skin"))

    def _absolute_asset_dirs(self):
        """Replays read the perturbed model from a string: asset folders must not depend on where it is."""
        if not self._has_assets():
            return
        comp = self.root.find("compiler")
        if comp is None:
            comp = ET.Element("compiler")
            self.root.insert(0, comp)
        base = self.path.resolve().parent
        for key in ("meshdir", "texturedir", "assetdir"):
            if comp.get(key) is not None and not Path(comp.get(key)).is_absolute():
                comp.set(key, str(base / comp.get(key)))
        if not any(comp.get(k) for k in ("meshdir", "texturedir", "assetdir")):
            comp.set("assetdir", str(base))

    def _numerics(self):
        out = {}
        for custom in self.root.findall("custom"):
            for el in custom.findall("numeric"):
                name = el.get("name", "")
                if name.startswith(PREFIX):
                    out[name] = el
        return out

    def _bodies(self):
        return {el.get("name"): el for el in self.root.iter("body") if el.get("name")}

    def _joints(self):
        return {el.get("name"): el for el in self.root.iter("joint") if el.get("name")
                and el.get("type", "hinge") in ("hinge", "slide")}

    def _catalogue(self):
        """{name: Parameter} of everything this file offers (priors and bounds at their defaults)."""
        cat = {}
        src = str(self.path)
        for body, el in self._bodies().items():
            inertial = el.find("inertial")
            if inertial is not None and inertial.get("mass") is not None:
                m = float(inertial.get("mass"))
                d = DEFAULTS["mass"]
                cat[f"{body}:mass"] = _rel(f"{body}:mass", "mass", m, d, "kg", (body,), lo_abs=0.0)
                pos = _floats(inertial.get("pos", "0 0 0"), f"{src}: body {body!r} <inertial pos>")
                for i, a in enumerate(AXES):
                    cat[f"{body}:com:{a}"] = _abs(f"{body}:com:{a}", "com", pos[i], DEFAULTS["com"], "m",
                                                  (body, i))
        for key, el in self._numerics().items():
            parts = key[len(PREFIX):].split(":")
            if len(parts) != 2 or parts[0] in ("fluid", "thruster"):
                continue
            body, field = parts
            data = _floats(el.get("data", ""), f"{src}: numeric {key!r}")
            tgt = (key,)
            if field == "displaced_mass" and len(data) == 1:
                cat[f"{body}:displaced_mass"] = _rel(f"{body}:displaced_mass", "numeric", data[0],
                                                     DEFAULTS["displaced_mass"], "kg", (key, 0), lo_abs=0.0)
            elif field == "buoyancy_center" and len(data) == 3:
                for i, a in enumerate(AXES):
                    n = f"{body}:buoyancy_center:{a}"
                    cat[n] = _abs(n, "numeric", data[i], DEFAULTS["buoyancy_center"], "m", (key, i))
            elif field == "added_mass" and len(data) in (6, 36):
                step = 1 if len(data) == 6 else 7
                for i, a in enumerate(FOSSEN):
                    unit = "kg" if i < 3 else "kg m^2"
                    cat[f"{body}:added_mass:{a}"] = _rel(f"{body}:added_mass:{a}", "numeric", data[i * step],
                                                         DEFAULTS["added_mass"], unit, (key, i * step))
                d = DEFAULTS["added_mass_scale"]
                cat[f"{body}:added_mass:scale"] = Parameter(f"{body}:added_mass:scale", "added_mass_scale",
                                                            1.0, 1.0, d["sigma"], d["lo"], d["hi"], "", tgt)
            elif field == "drag_coef" and len(data) == 1:
                n = f"{body}:drag_coef"
                cat[n] = _rel(n, "numeric", data[0], DEFAULTS["drag_coef"], "", (key, 0))
            elif field == "drag_coef" and len(data) == 3:
                for i, a in enumerate(AXES):
                    cat[f"{body}:drag_coef:{a}"] = _rel(f"{body}:drag_coef:{a}", "numeric", data[i],
                                                        DEFAULTS["drag_coef"], "", (key, i))
            elif field == "rot_drag_coef" and len(data) == 9:
                for i, a in enumerate(ROT_ROWS):
                    row = np.array(data[3 * i:3 * i + 3])
                    if np.any(row != 0):
                        cat[f"{body}:rot_drag_coef:{a}"] = _rel(f"{body}:rot_drag_coef:{a}", "numeric_row",
                                                                float(row[row != 0].mean()),
                                                                DEFAULTS["rot_drag_coef"], "", (key, i))
        for j in self._joints():
            jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, j)
            dof = int(self.model.jnt_dofadr[jid])
            for field, arr in (("damping", self.model.dof_damping), ("armature", self.model.dof_armature)):
                d = DEFAULTS[field]
                v = float(arr[dof])
                cat[f"joint:{j}:{field}"] = Parameter(f"joint:{j}:{field}", "joint", v, v, d["sigma"],
                                                      d["lo"], max(d["hi"], 2 * v), "N m s/rad" if field ==
                                                      "damping" else "kg m^2", (j, field))
        d = DEFAULTS["imu"]
        for i, a in enumerate(("roll", "pitch")):
            cat[f"imu:{a}"] = Parameter(f"imu:{a}", "imu", 0.0, 0.0, d["sigma"], -d["bound"], d["bound"],
                                        "rad", (i,))
        return cat

    def names(self):
        """The parameter names this file offers (``time_offset`` expands per training trial)."""
        return sorted(self.catalogue) + ["time_offset"]

    # -- choosing ----------------------------------------------------------------------------------
    def select(self, names, *, trials=(), priors=None, bounds=None):
        """Parameters by name, in the order given; ``time_offset`` becomes one per trial ID of ``trials``.
        ``priors={NAME: (mean, sigma)}``, ``bounds={NAME: (lower, upper)}`` override the defaults."""
        names = list(names)
        if not names:
            raise ParameterError(f"{self.path}: no parameter named; valid names: {self._valid()}")
        if len(set(names)) != len(names):
            twice = sorted({n for n in names if names.count(n) > 1})
            raise ParameterError(f"parameters named twice: {twice}")
        out = []
        for n in names:
            if n == "time_offset":
                if not trials:
                    raise ParameterError("time_offset needs the training trials (one offset per trial)")
                d = DEFAULTS["time_offset"]
                out += [Parameter(f"time_offset:{t}", "time_offset", 0.0, 0.0, d["sigma"], -d["bound"],
                                  d["bound"], "s", (t,)) for t in trials]
            elif n in self.catalogue:
                out.append(self.catalogue[n])
            else:
                why = ""
                if re.fullmatch(r"joint:[^:]+:frictionloss", n):
                    why = (" (joint friction loss is refused by urvm-mj's model reader: the controller's "
                           "model has no dry friction)")
                raise ParameterError(f"{self.path}: no parameter {n!r}{why}; valid names: {self._valid()}")
        known = {p.name for p in out}
        for what, given in (("priors", priors or {}), ("bounds", bounds or {})):
            bad = sorted(set(given) - known)
            if bad:
                raise ParameterError(f"{what} given for {bad}, which are not selected ({sorted(known)})")
        final = []
        for p in out:
            if p.name in (priors or {}):
                mean, sigma = (float(v) for v in priors[p.name])
                p = replace(p, mean=mean, sigma=sigma)
            if p.name in (bounds or {}):
                lo, hi = (float(v) for v in bounds[p.name])
                p = replace(p, lower=lo, upper=hi)
            if not (np.isfinite(p.sigma) and p.sigma > 0):
                raise ParameterError(f"parameter {p.name}: prior sigma must be > 0, got {p.sigma}")
            if not (p.lower < p.upper) or not (p.lower <= p.mean <= p.upper) or not np.isfinite(p.mean):
                raise ParameterError(f"parameter {p.name}: needs lower < upper and the prior mean inside, "
                                     f"got [{p.lower}, {p.upper}] and mean {p.mean}")
            final.append(p)
        return final

    def _valid(self):
        return ", ".join(self.names())

    # -- writing -----------------------------------------------------------------------------------
    def xml(self, params, values, header=None):
        """The MJCF text with ``values`` (one per parameter of ``params``; IMU and time-offset
        parameters do not live in the model and are skipped) and an optional header comment."""
        root = copy.deepcopy(self.root)
        bodies = {el.get("name"): el for el in root.iter("body") if el.get("name")}
        joints = {el.get("name"): el for el in root.iter("joint") if el.get("name")}
        numerics = {}
        for custom in root.findall("custom"):
            for el in custom.findall("numeric"):
                numerics[el.get("name", "")] = el
        data = {}

        def numeric(key):
            if key not in data:
                data[key] = np.array(_floats(numerics[key].get("data", ""), key))
            return data[key]

        for p, v in zip(params, values):
            v = float(v)
            if p.kind == "mass":
                bodies[p.target[0]].find("inertial").set("mass", _fmt(v))
            elif p.kind == "com":
                el = bodies[p.target[0]].find("inertial")
                pos = _floats(el.get("pos", "0 0 0"), p.name)
                pos[p.target[1]] = v
                el.set("pos", " ".join(_fmt(x) for x in pos))
            elif p.kind == "numeric":
                numeric(p.target[0])[p.target[1]] = v
            elif p.kind == "numeric_row":
                row = numeric(p.target[0])[3 * p.target[1]:3 * p.target[1] + 3]
                row *= v / p.nominal if p.nominal else 0.0
            elif p.kind == "added_mass_scale":
                numeric(p.target[0])[:] *= v
            elif p.kind == "joint":
                joints[p.target[0]].set(p.target[1], _fmt(v))
        for key, arr in data.items():
            numerics[key].set("data", " ".join(_fmt(x) for x in arr))
        body = ET.tostring(root, encoding="unicode")
        head = f"<!--\n{header}\n-->\n" if header else ""
        return head + self.prolog + body + "\n"


def _rel(name, kind, v, d, unit, target, lo_abs=None):
    sigma = max(abs(v) * d["rel_sigma"], _FLOOR)
    if "rel_bound" in d:
        lo, hi = v - abs(v) * d["rel_bound"], v + abs(v) * d["rel_bound"]
    else:
        lo, hi = d["lo"], max(abs(v) * d["rel_hi"], 1e-3)
    if lo_abs is not None:
        lo = max(lo, lo_abs)
    return Parameter(name, kind, v, v, sigma, lo, hi, unit, target)


def _abs(name, kind, v, d, unit, target):
    return Parameter(name, kind, v, v, d["sigma"], v - d["bound"], v + d["bound"], unit, target)
