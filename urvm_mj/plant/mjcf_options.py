"""What a Plant takes from its MJCF's ``<option>``: the MJCF's settings are the plant's, unless the
caller asks for another, and then it is said.

``timestep`` and ``integrator`` (``Plant(..., integrator=None, timestep=None)``): the MJCF's value
where its ``<option>`` writes the attribute, else the project's defaults (``DEFAULTS``: RK4, 1 ms,
the thesis' runs). A value the caller gives is used; where it differs from one the MJCF writes, a
``MJCFOptionOverridden`` warning names the file, the field, the MJCF's value and the one used.
The Plant also always disables MuJoCo's autoreset (a non-finite state raises ``SimulationDiverged``
instead of silently restarting the run): an MJCF that writes ``<flag autoreset="enable"/>`` is told
so the same way. ``gravity=False`` is a term switch like ``drag=False`` (the caller's explicit
choice), not an override of the MJCF's gravity vector, which is otherwise kept as written.

"Written" is read from the XML itself (the file and the files it ``<include>``s, or the XML string):
MuJoCo's parsed spec cannot tell a written default from an absent attribute. For an ``MjSpec``
given directly (no XML to read), and wherever the XML cannot be read back, a value that differs
from MuJoCo's own default (0.002 s, Euler) counts as written. Tests: tests/plant/test_mjcf_options.py.
"""
import os
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco

from .. import checks
from .model_io import default_mjcf

INTEGRATORS = {"rk4": mujoco.mjtIntegrator.mjINT_RK4, "euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
# MJCF spelling of each of MuJoCo's integrators (the ones a Plant does not take included, to name them)
_MJCF_NAME = {int(mujoco.mjtIntegrator.mjINT_EULER): "Euler", int(mujoco.mjtIntegrator.mjINT_RK4): "RK4",
              int(mujoco.mjtIntegrator.mjINT_IMPLICIT): "implicit",
              int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST): "implicitfast"}
_NAME_OF = {int(v): k for k, v in INTEGRATORS.items()}
DEFAULTS = {"timestep": 0.001, "integrator": "rk4"}     # where the MJCF writes none
_MUJOCO_DEFAULTS = {"timestep": 0.002, "integrator": int(mujoco.mjtIntegrator.mjINT_EULER)}
# the longest time step a Plant takes (s): 1e300 is "positive", but no integrator steps this model
# that far in one go (already at 1 s the first steps diverge)
MAX_TIMESTEP = 1.0
_MAX_INCLUDES = 64


class MJCFOptionOverridden(UserWarning):
    """A Plant uses another value than the one its MJCF's ``<option>`` writes (the caller asked)."""


def check_integrator(integrator, where="integrator"):
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise ValueError(f"{where} must be one of {sorted(INTEGRATORS)}, got {integrator!r}")
    return integrator


def check_timestep(timestep, where="timestep (s)"):
    timestep = checks.scalar(timestep, where, positive=True)
    if timestep > MAX_TIMESTEP:
        raise ValueError(f"{where} must be <= {MAX_TIMESTEP:g} s, got {timestep!r} (the thruster "
                         f"dynamics act within milliseconds; the thesis' runs use 1 ms)")
    return timestep


def _xml_of(mjcf):
    """(XML text, folder its includes are relative to) of a Plant's ``mjcf`` argument, or None."""
    if mjcf is None:
        mjcf = default_mjcf()
    if isinstance(mjcf, (bytes, bytearray)):
        return bytes(mjcf).decode("utf-8-sig"), Path.cwd()
    if isinstance(mjcf, str) and mjcf.lstrip("\ufeff").lstrip().startswith("<"):
        return mjcf.lstrip("\ufeff"), Path.cwd()
    if isinstance(mjcf, (str, os.PathLike)):
        p = Path(mjcf)
        return p.read_text(encoding="utf-8-sig"), p.parent
    return None


def _written(text, base, depth=0):
    """{attribute: text} of every ``<option>`` attribute and ``<option><flag>`` attribute (as
    "flag:name") the XML writes, includes followed in document order (a later one wins, as in
    MuJoCo)."""
    out = {}
    for el in ET.fromstring(text).iter():
        if el.tag == "option":
            out.update(el.attrib)
            for flag in el.iter("flag"):
                out.update({f"flag:{k}": v for k, v in flag.attrib.items()})
        elif el.tag == "include" and "file" in el.attrib:
            if depth >= _MAX_INCLUDES:
                raise ValueError("includes nested too deep")
            path = base / el.attrib["file"]
            out.update(_written(path.read_text(encoding="utf-8-sig"), base, depth + 1))
    return out


def written_options(spec, mjcf):
    """{field: value} of what the MJCF writes for the fields a Plant sets: "timestep" (s),
    "integrator" (mjtIntegrator int) and "autoreset" (True when it writes it enabled)."""
    values = {"timestep": float(spec.option.timestep), "integrator": int(spec.option.integrator)}
    differ = {k: v for k, v in values.items() if v != _MUJOCO_DEFAULTS[k]}     # written, surely
    try:
        xml = _xml_of(mjcf)
        # parsed only when it can tell more (a large MJCF is not read twice for nothing)
        needed = xml is not None and (len(differ) < len(values)
                                      or "autoreset" in xml[0] or "include" in xml[0])
        attrs = _written(*xml) if needed else None
    except (OSError, UnicodeError, ET.ParseError, ValueError):
        attrs = None       # the XML cannot be read back: a value other than MuJoCo's default is written
    if attrs is None:
        return differ
    out = {k: v for k, v in values.items() if k in attrs or v != _MUJOCO_DEFAULTS[k]}
    if attrs.get("flag:autoreset", "").strip() == "enable":
        out["autoreset"] = True
    return out


def _said(source, field, mjcf_value, used, why):
    warnings.warn(f"{source}: the MJCF's <option {field}> is {mjcf_value}; the Plant uses {used} ({why})",
                  MJCFOptionOverridden, stacklevel=4)


def resolve(spec, mjcf, source, *, integrator, timestep):
    """(integrator name, timestep) for a Plant built from ``spec`` (parsed from ``mjcf``, named
    ``source``) with the caller's ``integrator`` and ``timestep`` (None: the MJCF's, else
    ``DEFAULTS``); warns where an explicit value replaces one the MJCF writes, or the MJCF writes
    autoreset enabled."""
    if integrator is not None:
        check_integrator(integrator)
    if timestep is not None:
        timestep = check_timestep(timestep)
    written = written_options(spec, mjcf)
    if "integrator" in written:
        mine = written["integrator"]
        if integrator is None:
            if mine not in _NAME_OF:
                raise ValueError(f"{source}: its <option integrator=\"{_MJCF_NAME.get(mine, mine)}\"> is not "
                                 f"one a Plant steps with ({sorted(INTEGRATORS)}): pass integrator=... to "
                                 f"choose one")
            integrator = _NAME_OF[mine]
        elif _NAME_OF.get(mine) != integrator:
            _said(source, "integrator", f'"{_MJCF_NAME.get(mine, mine)}"', f"integrator={integrator!r}",
                  "asked for by the caller")
    if "timestep" in written:
        if timestep is None:
            timestep = check_timestep(written["timestep"], f"{source}: its <option timestep> (s)")
        elif timestep != written["timestep"]:
            _said(source, "timestep", f"{written['timestep']!r} s", f"timestep={timestep!r} s",
                  "asked for by the caller")
    if written.get("autoreset"):
        _said(source, "flag autoreset", '"enable"', "autoreset disabled",
              "a Plant raises SimulationDiverged at a non-finite state instead of restarting the run")
    return (DEFAULTS["integrator"] if integrator is None else integrator,
            DEFAULTS["timestep"] if timestep is None else timestep)
