"""The controller's own model of a URVM (thesis ch. 3-5), independent of MuJoCo.

``URVM`` describes the system (vehicle, modified-DH arm, hydrodynamics, thrusters);
``ArticulatedBodyModel`` runs the hydrodynamic articulated-body algorithm (eq 5.1-5.33);
``rnea`` the recursive Newton-Euler inverse dynamics with the same hydrodynamics;
``mass_matrix``/``dense_forward_dynamics`` the dense (CRBA + solve) alternative.
"""
from .description import (URVM, BoxDrag, CylinderDrag, Hydro, Link, Thruster, Vehicle, dh_links,
                          inertia_matrix, JOINT_TYPES)
from .aba import ArticulatedBodyModel, ForwardDynamics, hydrodynamic_bias
from .rnea import InverseDynamics, rnea
from .crba import dense_forward_dynamics, mass_matrix

__all__ = ["URVM", "Vehicle", "Link", "Thruster", "Hydro", "BoxDrag", "CylinderDrag", "dh_links",
           "inertia_matrix", "JOINT_TYPES", "ArticulatedBodyModel", "ForwardDynamics", "hydrodynamic_bias",
           "rnea", "InverseDynamics", "mass_matrix", "dense_forward_dynamics"]
