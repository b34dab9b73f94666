"""The plant's hydrodynamic and thruster configuration of a compiled MJCF.

The ``urvm:`` annotations are read once, by ``URVM.from_mjcf`` (``urvm_mj.model.mjcf_read``,
where the names and rules are listed); this module only binds that description to the compiled
model's ids (bodies, sites, actuators, activation addresses, joints).
"""

from dataclasses import dataclass

import mujoco
import numpy as np

from ..model import URVM, BoxDrag, CylinderDrag, Hydro
from ..model.mjcf_read import BODY_FIELDS, PREFIX, thruster_actuators
from ..thrusters import HealeyParams

__all__ = [
    "PREFIX",
    "BODY_FIELDS",
    "BoxDrag",
    "CylinderDrag",
    "BodyHydro",
    "ThrusterActuator",
    "HydroSpec",
    "parse",
]


@dataclass(frozen=True)
class BodyHydro:
    """A wet body of the description and its MuJoCo body id."""

    name: str
    body_id: int
    hydro: Hydro

    @property
    def added_mass(self):  # 6x6, Fossen order, at the body frame origin
        return self.hydro.added_mass

    @property
    def displaced_mass(self):
        return self.hydro.displaced_mass

    @property
    def buoyancy_center(self):
        return self.hydro.buoyancy_center

    @property
    def drag(self):  # BoxDrag | CylinderDrag | None
        return self.hydro.drag


@dataclass(frozen=True)
class ThrusterActuator:
    """A thruster of the description and its MuJoCo ids."""

    name: str
    actuator_id: int
    site_id: int
    act_adr: int
    direction: np.ndarray  # unit thrust direction in the site frame (actuator gear)
    params: HealeyParams


@dataclass(frozen=True)
class HydroSpec:
    """Everything the hydrodynamic layer needs: the description and where its parts are."""

    density: float
    bodies: tuple
    thrusters: tuple
    vehicle_body_id: int  # the body carrying the free joint (or the base of the arm when welded)
    end_effector_site_id: int  # -1 if the model has none
    arm_joint_ids: tuple  # the links' hinge/slide joints, in state order
    description: URVM


def parse(m: mujoco.MjModel, source: str = "MJCF") -> HydroSpec:
    """Validate the annotations of a compiled model (errors name body, field and value) and bind
    its description to the model's ids."""
    desc = URVM.from_mjcf(m, source)
    # a payload (a jointless body welded to a link) is a wet body of its own in MuJoCo's tree
    wet = tuple(desc.bodies) + tuple(desc.payloads)
    body = {b.name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b.name) for b in wet}
    bodies = tuple(
        BodyHydro(name=b.name, body_id=body[b.name], hydro=b.hydro)
        for b in wet
        if b.hydro is not None
    )
    acts = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a): a for a in thruster_actuators(m)}
    thrusters = []
    for t in desc.thrusters:
        a = acts[t.name]
        gear = m.actuator_gear[a, :3]
        direction = gear / np.linalg.norm(gear)
        direction.setflags(write=False)     # HydroSpec is shared by a Plant and its copies
        thrusters.append(
            ThrusterActuator(
                name=t.name,
                actuator_id=a,
                site_id=int(m.actuator_trnid[a, 0]),
                act_adr=int(m.actuator_actadr[a]),
                direction=direction,
                params=t.params,
            )
        )
    joints = tuple(int(m.body_jntadr[body[link.name]]) for link in desc.links)
    ee = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "end_effector")
    return HydroSpec(
        density=desc.density,
        bodies=bodies,
        thrusters=tuple(thrusters),
        vehicle_body_id=body[desc.vehicle.name],
        end_effector_site_id=int(ee),
        arm_joint_ids=joints,
        description=desc,
    )
