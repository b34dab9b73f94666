"""``URVM.to_mjcf()``: an annotated MJCF of a description, read back by ``mjcf_read`` to the same
description (general frames: body pos/quat, joint axis/pos; annotations of ``mjcf_read``)."""

import numpy as np

from .parts import BoxDrag, CylinderDrag


def _f(x):
    return " ".join(repr(float(v)) for v in np.asarray(x, dtype=float).ravel())


def _inertial(body):
    I = body.inertia
    if not np.any(I - np.diag(np.diag(I))):  # diagonal: written exactly as such
        return f'<inertial pos="{_f(body.com)}" mass="{_f([body.mass])}" diaginertia="{_f(np.diag(I))}"/>'
    return (
        f'<inertial pos="{_f(body.com)}" mass="{_f([body.mass])}" '
        f'fullinertia="{_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>'
    )


def _geom(name, hydro, rgba):
    g = None if hydro is None else hydro.drag
    if isinstance(g, BoxDrag):  # the plant's box drag: a box centred on and aligned with the body frame
        return f'<geom name="{name}" type="box" size="{_f(g.size / 2)}" rgba="{rgba}"/>'
    if isinstance(g, CylinderDrag):
        return (
            f'<geom name="{name}" type="cylinder" pos="{_f(g.center)}" zaxis="{_f(g.axis)}" '
            f'size="{_f([g.radius, g.half_length])}" rgba="{rgba}"/>'
        )
    return f'<geom name="{name}" type="sphere" size="0.01" rgba="{rgba}"/>'


def _passive(link):
    fields = ("armature", "damping", "stiffness", "springref")
    return "".join(f' {f}="{_f([getattr(link, f)])}"' for f in fields if getattr(link, f))


class _Writer:
    def __init__(self, desc):
        self.d = desc
        self.custom = [f'    <numeric name="urvm:fluid:density" data="{_f([desc.density])}"/>']
        self.children = {k: [] for k in range(len(desc.links) + 1)}
        for k, link in enumerate(desc.links, start=1):
            self.children[link.parent].append(k)

    def _hydro(self, name, h):
        c = self.custom
        if h is None:
            c.append(f'    <numeric name="urvm:{name}:dry" data="1"/>')
            return
        c.append(f'    <numeric name="urvm:{name}:added_mass" data="{_f(h.added_mass)}"/>')
        c.append(f'    <numeric name="urvm:{name}:displaced_mass" data="{_f([h.displaced_mass])}"/>')
        c.append(f'    <numeric name="urvm:{name}:buoyancy_center" data="{_f(h.buoyancy_center)}"/>')
        g = h.drag
        if isinstance(g, BoxDrag):
            c.append(f'    <numeric name="urvm:{name}:drag_coef" data="{_f(g.coef)}"/>')
            c.append(f'    <numeric name="urvm:{name}:drag_area" data="{_f(g.area)}"/>')
            c.append(f'    <numeric name="urvm:{name}:rot_drag_coef" data="{_f(g.rot_coef)}"/>')
        elif isinstance(g, CylinderDrag):
            c.append(f'    <numeric name="urvm:{name}:drag_coef" data="{_f([g.coef])}"/>')

    def _end_effector(self, k, indent):
        d = self.d
        if d.end_effector is not None and d.end_effector_body == k:
            return [f'{indent}<site name="end_effector" pos="{_f(d.end_effector)}" group="0" size="0.015"/>']
        return []

    def _payloads(self, k, indent):
        """The payloads of body k as welded (jointless) child bodies, which mjcf_read reads back."""
        lines = []
        for p in self.d.payloads_of(k) if self.d.payloads else ():
            lines += [
                f'{indent}<body name="{p.name}" pos="{_f(p.pos)}" quat="{_f(p.quat)}">',
                f"{indent}  {_inertial(p)}",
                f"{indent}  {_geom(p.name, p.hydro, '0.9 0.3 0.2 1')}",
                f"{indent}</body>",
            ]
            self._hydro(p.name, p.hydro)
        return lines

    def _body(self, k, indent):
        link = self.d.links[k - 1]
        kind = "hinge" if link.joint == "revolute" else "slide"
        lines = [
            f'{indent}<body name="{link.name}" pos="{_f(link.pos)}" quat="{_f(link.quat)}">',
            f'{indent}  <joint name="{link.joint_name}" type="{kind}" axis="{_f(link.axis)}" '
            f'pos="{_f(link.anchor)}"{_passive(link)}/>',
            f"{indent}  {_inertial(link)}",
            f"{indent}  {_geom(link.name, link.hydro, '0.3 0.5 0.9 1')}",
        ]
        self._hydro(link.name, link.hydro)
        lines += self._end_effector(k, indent + "  ")
        lines += self._payloads(k, indent + "  ")
        for c in self.children[k]:
            lines += self._body(c, indent + "  ")
        return lines + [f"{indent}</body>"]

    def xml(self):
        d = self.d
        v = d.vehicle
        lines = [
            f'<mujoco model="{d.name}">',
            "  <!-- Written by urvm_mj.model.URVM.to_mjcf(): world z down; hydrodynamic and thruster",
            "       parameters in <custom> (Fossen order); a thruster pushes along its actuator gear. -->",
            '  <compiler angle="radian" autolimits="true"/>',
            f'  <option timestep="0.001" integrator="RK4" gravity="0 0 {_f([d.gravity])}" density="0" '
            'viscosity="0">',
            '    <flag contact="disable"/>',
            "  </option>",
            "  <default>",
            '    <geom contype="0" conaffinity="0" density="0"/>',
            '    <site group="3"/>',
            "  </default>",
            "  <worldbody>",
            f'    <body name="{v.name}" pos="0 0 0">',
            f'      <freejoint name="{v.name}"/>',
            f"      {_inertial(v)}",
            f"      {_geom(v.name + '_hull', v.hydro, '0.95 0.75 0.1 1')}",
        ]
        self._hydro(v.name, v.hydro)
        for t in d.thrusters:
            lines.append(f'      <site name="{t.name}" pos="{_f(v.com + t.position)}"/>')
            self.custom.append(
                f'    <numeric name="urvm:thruster:{t.name}" data="{_f(t.params.as_vector())}"/>'
            )
        lines += self._end_effector(0, "      ")
        lines += self._payloads(0, "      ")
        for c in self.children[0]:
            lines += self._body(c, "      ")
        lines += ["    </body>", "  </worldbody>", "  <actuator>"]
        lines += [
            f'    <motor name="tau{k}" joint="{link.joint_name}"/>' for k, link in enumerate(d.links, start=1)
        ]
        lines += [
            f'    <general name="{t.name}" site="{t.name}" gear="{_f(t.direction)} 0 0 0" dyntype="user" '
            f'actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>'
            for t in d.thrusters
        ]
        lines += ["  </actuator>", "  <custom>"] + self.custom + ["  </custom>", "</mujoco>", ""]
        return "\n".join(lines)


def write_mjcf(desc):
    return _Writer(desc).xml()
