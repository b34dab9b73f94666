"""The MuJoCo-hosted URVM plant: MJCF model + hydrodynamic layer + Healey thrusters."""
from .mjcf_options import MJCFOptionOverridden
from .plant import Plant, SimulationDiverged
from .threads import ConcurrentUse

__all__ = ["ConcurrentUse", "MJCFOptionOverridden", "Plant", "SimulationDiverged"]
