"""The thesis experiments as functions (returning ExperimentResult) and as ``urvm-mj experiment NAME``."""
from .arm_coupling import fixed_base, mobile_base
from .pilot import THESIS as THESIS_TORQUES, PiecewiseTorque, SinusoidTorque
from .registry import EXPERIMENTS, names
from .result import ExperimentResult
from .runner import run_experiment
from .thruster_step import simulate as thruster_step

__all__ = ["fixed_base", "mobile_base", "thruster_step", "run_experiment", "EXPERIMENTS", "names",
           "ExperimentResult", "PiecewiseTorque", "SinusoidTorque", "THESIS_TORQUES"]
from .thruster_control import simulate as thruster_control
from .station_keeping import simulate as station_keeping
from .comparative import simulate as comparative
__all__ += ["thruster_control", "station_keeping", "comparative"]
