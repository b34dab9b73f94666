"""urvm-mj: underwater robotic vehicle-manipulator systems on MuJoCo."""
from .model import URVM, ArticulatedBodyModel
from .plant import Plant, SimulationDiverged
from .state import State

__all__ = ["Plant", "State", "SimulationDiverged", "URVM", "ArticulatedBodyModel"]
__version__ = "0.1.0"
