"""The station keeper's model-based prediction f_hat: the vehicle's acceleration at zero control
(eq 6.9) from the articulated-body model. Its comparator, the Newton-Euler prediction, is
``newton_euler.NewtonEulerPredictor``. Both the Python keeper (``station_keeper``) and the
compiled one (``compiled_keeper``, which packs the predictor's kind) import this module."""
import numpy as np


class ABAPredictor:
    """f_hat = nu_dot of the articulated-body model at zero control (eq 6.9)."""

    def __init__(self, model):
        self.model = model
        self.last = {}

    def acceleration(self, m):
        out = self.model.forward_dynamics(m.state(), tau=m.tau, voltage=None, wrench=None,
                                          current=m.current_or_still())
        self.last = {"I0": out.I0}
        return np.asarray(out.nu_dot, dtype=float)

    def inverse_inertia(self):
        """I0^-1 (last call): the articulated response nu_dot = I0^-1 f0 to a control wrench f0."""
        return np.linalg.inv(self.last["I0"])
