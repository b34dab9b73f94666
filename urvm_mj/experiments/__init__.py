"""The thesis experiments as functions (returning ExperimentResult) and as ``urvm-mj experiment NAME``."""
from ..records import ExperimentResult
from ..scenarios import THESIS_TORQUES, PiecewiseTorque, SinusoidTorque
from .arm_coupling import fixed_base, mobile_base
from .registry import EXPERIMENTS, names
from .runner import run_experiment
from .thruster_step import simulate as thruster_step

__all__ = ["fixed_base", "mobile_base", "thruster_step", "run_experiment", "EXPERIMENTS", "names",
           "ExperimentResult", "PiecewiseTorque", "SinusoidTorque", "THESIS_TORQUES"]
from .comparative import simulate as comparative
from .station_keeping import simulate as station_keeping
from .thruster_control import simulate as thruster_control

__all__ += ["thruster_control", "station_keeping", "comparative"]
