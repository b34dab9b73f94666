"""System identification of an annotated MJCF from logged trials, with uncertainty (docs/identify.md).

``identify(mjcf, train, validate, params)`` fits parameters chosen by name (``params.ModelSource.names``)
to the trials' measured attitude (and position), replayed by ``pool_replay.replay_many``; the ``Fit``
it returns has the values, their sigma (Gauss-Newton and a trial bootstrap), correlations, the
parameters the data could not determine (held at their prior) and the RMSE before and after on the
training and validation trials. ``urvm-mj identify`` is the command (``cli``); ROS 2 bags are read by
``bags``. scipy, rosbags and pyyaml are the identify extra (imported where used).
"""
from .fit import Fit, attitude_rmse, identify
from .params import DEFAULTS, ModelSource, Parameter, ParameterError, resolve_mjcf
from .residuals import Resting, corrected_trial, equilibrium, load_resting

__all__ = ["Fit", "identify", "attitude_rmse", "DEFAULTS", "ModelSource", "Parameter", "ParameterError",
           "resolve_mjcf", "Resting", "corrected_trial", "equilibrium", "load_resting"]
