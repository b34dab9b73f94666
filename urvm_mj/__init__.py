"""urvm-mj: underwater robotic vehicle-manipulator systems on MuJoCo."""
from .state import State
from .plant import Plant, SimulationDiverged

__all__ = ["Plant", "State", "SimulationDiverged"]
__version__ = "0.1.0"
