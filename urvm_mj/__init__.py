"""urvm-mj: underwater robotic vehicle-manipulator systems on MuJoCo."""
from .model import URVM, ArticulatedBodyModel
from .plant import Plant, SimulationDiverged
from .state import State

__all__ = ["Plant", "State", "SimulationDiverged", "URVM", "ArticulatedBodyModel"]


def _version():
    """The installed distribution's version: pyproject.toml is its one source."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("urvm-mj")
    except PackageNotFoundError:   # imported from a checkout that was never installed
        return "unknown (not installed)"


__version__ = _version()
