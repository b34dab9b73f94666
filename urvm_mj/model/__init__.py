"""The controller's own model of a URVM (thesis ch. 3-5), in the shape of Pinocchio/spatial_v2.

- ``URVM`` (``description.py``; its parts, ``parts.py``): the typed, immutable description -
  vehicle, a kinematic tree of links with general joint frames, hydrodynamics, thrusters.
  ``URVM.from_mjcf`` (``mjcf_read.py``, the only module here that imports MuJoCo) reads an
  annotated MJCF; ``to_mjcf`` (``mjcf_write.py``) writes one; the two build and read the parts and
  take the description class or object as an argument, so neither imports ``description.py``;
  ``URVM.thesis()`` is the shipped ``mjcf/urvm.xml``.
- ``Model(desc, fixed_base=False)`` (constant) and ``Data(model)`` (workspace), ``model.py``.
- Free functions: ``aba(model, data, state, ...)`` the hydrodynamic articulated-body algorithm
  (eq 5.1-5.33; the thesis <-> Featherstone name table is in ``aba.py``), ``rnea`` the recursive
  Newton-Euler inverse dynamics, ``crba`` the mass matrix and ``dense_forward_dynamics`` the
  dense solve, ``kinematics``, ``frames``, ``end_effector``.
- ``ArticulatedBodyModel(desc)``: a Model with its own Data, ``forward_dynamics = aba``.
"""
from .aba import ArticulatedBodyModel, ForwardDynamics, aba
from .crba import crba, dense_forward_dynamics
from .description import URVM
from .kinematics import end_effector, frames, hydrodynamic_bias, kinematics
from .model import Data, Model
from .parts import (
    JOINT_TYPES,
    BoxDrag,
    CylinderDrag,
    Hydro,
    Link,
    Payload,
    Thruster,
    Vehicle,
    dh_links,
    inertia_matrix,
)
from .rnea import InverseDynamics, rnea

__all__ = ["URVM", "Vehicle", "Link", "Payload", "Thruster", "Hydro", "BoxDrag", "CylinderDrag", "dh_links",
           "inertia_matrix", "JOINT_TYPES", "Model", "Data", "aba", "ForwardDynamics", "rnea",
           "InverseDynamics", "crba", "dense_forward_dynamics", "kinematics", "frames", "end_effector",
           "hydrodynamic_bias", "ArticulatedBodyModel"]
