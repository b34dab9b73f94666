"""urvm-mj: underwater robotic vehicle-manipulator systems on MuJoCo."""
from .state import State
from .plant import Plant, SimulationDiverged
from .model import URVM, ArticulatedBodyModel

__all__ = ["Plant", "State", "SimulationDiverged", "URVM", "ArticulatedBodyModel"]
__version__ = "0.1.0"
