"""``Command``: one output of the centralized controller. Its own module because both the Python
controller (``centralized``) and its compiled twin (``compiled_centralized``) return it, and the
first imports the second."""
from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass(frozen=True)
class Command:
    """One control output: joint torques (N m), thruster voltages (V, None for a wrench actuator),
    thrusts (N, None for a wrench actuator), the vehicle wrench at the CoM the thrusts give."""
    tau: np.ndarray
    voltage: Optional[np.ndarray]
    thrust: Optional[np.ndarray]
    wrench: np.ndarray
