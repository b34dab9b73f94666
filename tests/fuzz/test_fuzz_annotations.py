"""Fuzz: the ``urvm:`` MJCF annotations of a small hand-written vehicle (a box hull on a free joint,
a one-link cylinder arm, one thruster), valid and mutated, loaded by both backends.

Mutations: a dropped entry, a wrong number of values, a negative, NaN, inf or huge value, an
unknown field, an unknown body, a typo in the prefix itself, a <text> given as <numeric> and the
reverse, a drag_geom naming a wrong geom, a dry flag. Contract (fuzz_helpers.py): the Plant builds
and steps to finite states, or raises ValueError naming the annotation (its key, or its body and
field) of one of the mutations; nothing on stderr but MuJoCo's own parser warning about a NaN
written in the XML.
"""
import math

import pytest
from fuzz_helpers import BACKENDS, Quiet, finite, state_vector
from hypothesis import given
from hypothesis import strategies as st

from urvm_mj import Plant, SimulationDiverged

pytestmark = pytest.mark.fuzz

MUJOCO_NAN_WARNING = "WARNING: XML contains a 'NaN'. Please check it carefully."

MODEL = """<mujoco model="fuzz-vehicle">
  <option timestep="0.001" integrator="RK4" gravity="0 0 9.81" density="0" viscosity="0">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" density="0"/></default>
  <worldbody>
    <body name="hull">
      <freejoint name="hull"/>
      <inertial pos="0 0 0" mass="10" diaginertia="0.2 0.3 0.4"/>
      <geom name="box" type="box" size="0.2 0.15 0.05"/>
      <site name="prop" pos="-0.2 0 0"/>
      <body name="arm" pos="0.2 0 0">
        <joint name="j1" type="hinge" axis="0 0 1"/>
        <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.0003 0.001 0.001"/>
        <geom name="rod" type="cylinder" fromto="0 0 0 0.2 0 0" size="0.02"/>
        <geom name="knob" type="sphere" pos="0.2 0 0" size="0.01"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="tau1" joint="j1"/>
    <general name="prop" site="prop" dyntype="user" actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>
  </actuator>
  <custom>
{custom}
  </custom>
</mujoco>
"""

# key -> (kind, data): the valid annotations of MODEL
VALID = {
    "urvm:fluid:density": ("numeric", [998.0]),
    "urvm:hull:added_mass": ("numeric", [5.0, 6.0, 20.0, 0.5, 0.6, 0.1]),
    "urvm:hull:displaced_mass": ("numeric", [10.0]),
    "urvm:hull:buoyancy_center": ("numeric", [0.0, 0.0, -0.01]),
    "urvm:hull:drag_coef": ("numeric", [1.0, 1.1, 1.2]),
    "urvm:hull:drag_area": ("numeric", [0.015, 0.02, 0.12]),
    "urvm:hull:rot_drag_coef": ("numeric", [0, 2.6, 2.1, 2.0, 0, 2.2, 2.6, 1.5, 0]),
    "urvm:arm:added_mass": ("numeric", [0.0, 0.01, 0.01, 0.0, 1e-4, 1e-4]),
    "urvm:arm:displaced_mass": ("numeric", [0.5]),
    "urvm:arm:buoyancy_center": ("numeric", [0.1, 0.0, 0.0]),
    "urvm:arm:drag_coef": ("numeric", [1.1]),
    "urvm:arm:drag_geom": ("text", "rod"),
    "urvm:thruster": ("numeric", [70.15, 1133.2, 17790, 0.954, 0.910, 0.0381, 2, 0.5236, 0.00445, 1.75, 1.2]),
}
NONNEG = ("added_mass", "displaced_mass", "drag_coef", "drag_area", "rot_drag_coef")   # >= 0 by physics
REQUIRED = {"urvm:hull:added_mass", "urvm:hull:displaced_mass", "urvm:arm:added_mass",
            "urvm:arm:displaced_mass", "urvm:thruster"}
NUMERIC_KEYS = sorted(k for k, (kind, _) in VALID.items() if kind == "numeric")
# the prefix mistyped in case, punctuation or spacing must be refused; a misspelt word may be
# another namespace, so either outcome is legal for those (but a refusal must name the key)
PREFIX_TYPOS = ("URVM:", "Urvm:", "urvm;", "urvm_", "urvm.", "urvm::", " urvm:", "urvm :")
PREFIX_OTHER = ("urvn:", "urv:")


def _fmt(v):
    return "nan" if isinstance(v, float) and math.isnan(v) else repr(float(v))


def xml(ann):
    lines = []
    for key, (kind, data) in ann.items():
        value = data if isinstance(data, str) else " ".join(_fmt(v) for v in data)
        lines.append(f'    <{kind} name="{key}" data="{value}"/>')
    return MODEL.replace("{custom}", "\n".join(lines))


def _field_names(key):
    """The spellings an error may use for this annotation: its key, or its body and field."""
    parts = key.split(":")
    return key, parts


values = st.one_of(st.floats(-1e3, 1e3), st.sampled_from((math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0)))


@st.composite
def mutation(draw):
    kind = draw(st.sampled_from(("drop", "length", "value", "unknown_field", "unknown_body", "prefix",
                                 "as_text", "drag_geom", "dry")))
    if kind == "drop":
        return kind, draw(st.sampled_from(sorted(VALID))), None
    if kind == "length":
        key = draw(st.sampled_from(NUMERIC_KEYS))
        n = len(VALID[key][1])
        # >= 1 value: MuJoCo's XML parser itself refuses an empty data="" (before urvm-mj sees it)
        m = draw(st.integers(1, 40).filter(lambda k: k != n and not (key.endswith("added_mass") and k == 36)))
        return kind, key, draw(st.lists(st.floats(0.0, 2.0), min_size=m, max_size=m))
    if kind == "value":
        key = draw(st.sampled_from(NUMERIC_KEYS))
        data = list(VALID[key][1])
        i = draw(st.integers(0, len(data) - 1))
        data[i] = draw(st.one_of(values, st.just(-abs(data[i]) - 1.0)))
        return kind, key, data
    if kind == "unknown_field":
        body = draw(st.sampled_from(("hull", "arm")))
        field = draw(st.sampled_from(("drag_coeff", "addedmass", "added_mass ", "mass", "Added_mass", "drag",
                                      "buoyancy", "dry_", "")))
        return kind, f"urvm:{body}:{field}", [1.0]
    if kind == "unknown_body":
        body = draw(st.sampled_from(("hul", "Hull", "vehicle", "knob", "rod", "world")))
        return kind, f"urvm:{body}:added_mass", [1.0] * 6
    if kind == "prefix":
        key = draw(st.sampled_from(sorted(VALID)))
        return kind, draw(st.sampled_from(PREFIX_TYPOS + PREFIX_OTHER)) + key[len("urvm:"):], key
    if kind == "as_text":
        key = draw(st.sampled_from(("urvm:hull:added_mass", "urvm:arm:drag_coef", "urvm:arm:drag_geom")))
        return kind, key, None
    if kind == "drag_geom":
        return kind, "urvm:arm:drag_geom", draw(st.sampled_from(("box", "knob", "nothing", "rod rod", "1")))
    return kind, "urvm:arm:dry", draw(st.sampled_from(([1.0], [0.0], [2.0], [-1.0], [math.nan], [1.0, 1.0])))


def apply(ann, mut):
    """The annotations with the mutation applied, or None when it does not apply (its key is gone)."""
    kind, key, arg = mut
    if kind in ("drop", "as_text") and key not in ann or kind == "prefix" and arg not in ann:
        return None
    ann = dict(ann)
    if kind == "drop":
        del ann[key]
    elif kind in ("length", "value", "unknown_field", "unknown_body"):
        ann[key] = ("numeric", arg)
    elif kind == "prefix":            # the original key is replaced by its mistyped twin
        ann[key] = ann.pop(arg)
    elif kind == "as_text":
        k, data = ann[key]
        ann[key] = ("numeric", [1.0]) if k == "text" else ("text", " ".join(map(str, data)))
    elif kind == "drag_geom":
        ann[key] = ("text", arg)
    else:
        ann[key] = ("numeric", arg)
    return ann


def must_refuse(mut):
    """Mutations that make the model invalid whatever else is in it."""
    kind, key, arg = mut
    if kind == "prefix":
        return not key.startswith(PREFIX_OTHER)
    if kind in ("unknown_field", "unknown_body", "as_text", "length"):
        return True
    if kind == "drop":
        return key in REQUIRED
    if kind == "value":
        if key == "urvm:fluid:density" and not arg[0] >= 0:
            # documented ">= 0" by both readers (mjcf_read and the C plugin): rho = 0 is the fluid-free
            # limit (no drag, no propeller loads) and steps finitely, so it may be accepted
            return True
        if not all(math.isfinite(v) for v in arg):
            return True
        if key.endswith(":added_mass"):
            # a PSD matrix up to rounding, as hydro.added_mass_matrix documents: its smallest
            # eigenvalue (here the smallest diagonal entry) may be -1e-9 max(1, largest)
            return min(arg) < -1e-9 * max(1.0, max(arg))
        return key.split(":")[-1] in NONNEG and min(arg) < 0
    if kind == "drag_geom":
        return arg != "rod"
    return arg != [0.0]   # dry: 1 on an annotated body, or not 0/1


def _target(mut):
    """The valid annotation a mutation changes (one mutation per annotation: none undoes another)."""
    kind, key, arg = mut
    return arg if kind == "prefix" else key


@pytest.mark.parametrize("backend", BACKENDS)
@given(muts=st.lists(mutation(), min_size=0, max_size=3, unique_by=_target))
def test_annotations(backend, muts, capfd):
    ann, applied = dict(VALID), []
    for mut in muts:
        new = apply(ann, mut)
        if new is not None:
            ann = new
            applied.append(mut)
    muts = applied
    with Quiet(capfd, allow=[MUJOCO_NAN_WARNING]):
        try:
            p = Plant(xml(ann), backend=backend)
        except ValueError as e:
            msg = str(e)
            named = []
            for _, key, arg in muts:
                for k in (key, arg if isinstance(arg, str) and arg.startswith("urvm:") else None):
                    if k:
                        full, parts = _field_names(k)
                        named.append(full in msg or (len(parts) == 3 and parts[1] in msg and parts[2] in msg)
                                     or (full == "urvm:thruster" and "thruster 'prop'" in msg))
            assert any(named), f"the error names none of the mutated annotations {muts}: {msg}"
            return
        refused = [m for m in muts if must_refuse(m)]
        assert not refused, f"accepted invalid annotation(s) {refused}"
        try:
            s = p.step(voltage=[3.0], tau=[0.1], n=5)
        except SimulationDiverged:   # legal for a valid but extreme model (a 1e300 coefficient)
            finite(state_vector(p.state))
            return
        finite(state_vector(s))


@pytest.mark.parametrize("backend", BACKENDS)
def test_valid_model_loads(backend, capfd):
    """The unmutated model is valid (so a refusal in the property above is the mutation's)."""
    with Quiet(capfd):
        p = Plant(xml(VALID), backend=backend)
        finite(state_vector(p.step(voltage=[3.0], tau=[0.1], n=5)))
    assert p.n_thrusters == 1 and p.n_joints == 1


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("typo", PREFIX_TYPOS + ("\turvm:", "  URVM :"))
def test_every_prefix_typo_is_refused(backend, typo, capfd):
    """Each mistyped prefix on its own, deterministically (the property above samples them); the
    leading-space ones were once silently ignored."""
    ann = dict(VALID)
    key = typo + "arm:buoyancy_center"
    ann[key] = ann.pop("urvm:arm:buoyancy_center")
    with Quiet(capfd), pytest.raises(ValueError) as e:
        Plant(xml(ann), backend=backend)
    assert repr(key) in str(e.value), str(e.value)
