"""Attitude (Euler angles 1-2-3) and gyro-bias estimation: CDEKF, CDUKF and CDEnKF.

The model, frames and noise semantics are those of ``PROBLEM.md``; the timing
of ``Estimator.step`` is that of the ``AttitudeEstimator`` FMU (``INTERFACE.md``).

>>> from estimator import Estimator, EstimatorParams
>>> est = Estimator(EstimatorParams(filter="ukf"))
>>> out = est.initialize(acc=[0, 0, 9.81], mag=[0, 20, -45])
>>> out = est.step(gyro=[0, 0, 0], acc=[0, 0, 9.81], mag=[0, 20, -45], dt=0.01)
"""

from .base import AttitudeFilter
from .batch import BatchResult, run_batch
from .ekf import CDEKF
from .enkf import CDEnKF
from .model import AttitudeModel
from .online import OUTPUT_NAMES, STATE_NAMES, Estimator, Output, make_filter
from .params import FILTERS, EstimatorParams, ParameterError
from .status import Status
from .ukf import CDUKF

__all__ = [
    "CDEKF",
    "CDUKF",
    "FILTERS",
    "OUTPUT_NAMES",
    "STATE_NAMES",
    "AttitudeFilter",
    "AttitudeModel",
    "BatchResult",
    "CDEnKF",
    "Estimator",
    "EstimatorParams",
    "Output",
    "ParameterError",
    "Status",
    "make_filter",
    "run_batch",
]
