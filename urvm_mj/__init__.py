"""urvm-mj: underwater robotic vehicle-manipulator systems on MuJoCo."""
import importlib.metadata

from . import checkout
from .model import URVM, ArticulatedBodyModel
from .plant import Plant, SimulationDiverged
from .state import State

checkout.install()   # urvm_mj.viz from a source checkout that was never installed

__all__ = ["Plant", "State", "SimulationDiverged", "URVM", "ArticulatedBodyModel"]


def _version():
    """The installed distribution's version: pyproject.toml is its one source."""
    try:
        return importlib.metadata.version("urvm-mj")
    except importlib.metadata.PackageNotFoundError:   # imported from a checkout that was never installed
        return "unknown (not installed)"


__version__ = _version()
