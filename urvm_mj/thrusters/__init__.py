"""Thruster force laws: Healey's four-quadrant model and the thruster map Lambda."""
from .healey import HealeyParams, propeller_loads, thruster_derivatives
from .mapping import thruster_map

__all__ = ["HealeyParams", "propeller_loads", "thruster_derivatives", "thruster_map"]
