"""The thesis experiments as functions (returning ExperimentResult) and as ``urvm-mj experiment NAME``."""
from .arm_coupling import fixed_base, mobile_base
from .pilot import THESIS as THESIS_TORQUES, PiecewiseTorque, SinusoidTorque
from .registry import EXPERIMENTS, names
from .result import ExperimentResult
from .runner import run_experiment
from .thruster_step import simulate as thruster_step

__all__ = ["fixed_base", "mobile_base", "thruster_step", "run_experiment", "EXPERIMENTS", "names",
           "ExperimentResult", "PiecewiseTorque", "SinusoidTorque", "THESIS_TORQUES"]
