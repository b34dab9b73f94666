"""The MuJoCo-hosted URVM plant: MJCF model + hydrodynamic layer + Healey thrusters."""
from .plant import Plant, SimulationDiverged

__all__ = ["Plant", "SimulationDiverged"]
