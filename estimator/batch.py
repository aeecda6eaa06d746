"""Run the online estimator over a whole recorded sequence."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .engine import make_estimator
from .params import EstimatorParams


@dataclass(frozen=True)
class BatchResult:
    """Estimates at every sample time of a sequence.

    Row ``i`` is the estimate at ``time[i]`` given the samples before it
    (row 0 is the initial estimate), which is what the FMU reports at that
    communication point.

    Attributes
    ----------
    time : (N,) s.
    x : (N, 6) phi, theta, psi (rad) and bias (rad/s).
    std : (N, 6) one-sigma of ``x``.
    nis : (N,) NIS of the update whose result the row shows (0 when none).
    status : (N,) ``Status`` bits of that step.
    P : (N, 6, 6) covariances, only when asked for (``keep_covariance``).
    """

    time: np.ndarray
    x: np.ndarray
    std: np.ndarray
    nis: np.ndarray
    status: np.ndarray
    P: np.ndarray | None = None


def run_batch(
    params: EstimatorParams,
    time: np.ndarray,
    gyro: np.ndarray,
    acc: np.ndarray,
    mag: np.ndarray,
    acc_valid: np.ndarray | None = None,
    mag_valid: np.ndarray | None = None,
    *,
    keep_covariance: bool = False,
    reference: bool = False,
) -> BatchResult:
    """Estimate attitude and bias over a sequence of samples.

    Parameters
    ----------
    params : estimator parameters.
    time : (N,) s, strictly increasing sample times.
    gyro : (N, 3) rad/s; acc : (N, 3) m/s^2; mag : (N, 3) uT; all body axes.
    acc_valid, mag_valid : (N,) bool, optional per-sample validity (default all true).
    keep_covariance : also return the full covariance of every estimate.
    reference : run the numpy ``Estimator`` even when the compiled core is available
        (``engine.make_estimator``; both give the same estimates within 1e-9).

    The samples at ``time[i]`` are processed by the step from ``time[i]`` to
    ``time[i + 1]``; the last sample's accelerometer and magnetometer would
    only affect an estimate after the end, so they are not used.
    """
    time = np.asarray(time, dtype=float)
    n = len(time)
    if n < 1 or np.any(np.diff(time) <= 0):
        raise ValueError("time must be a non-empty, strictly increasing sequence")
    gyro, acc, mag = (np.asarray(v, dtype=float).reshape(n, 3) for v in (gyro, acc, mag))
    acc_valid = np.ones(n, bool) if acc_valid is None else np.asarray(acc_valid, bool)
    mag_valid = np.ones(n, bool) if mag_valid is None else np.asarray(mag_valid, bool)

    estimator = make_estimator(params, reference=reference)
    x, P, nis, status = estimator.run(time, gyro, acc, mag, acc_valid, mag_valid)
    return BatchResult(time=time, x=x, std=np.sqrt(np.diagonal(P, axis1=1, axis2=2)), nis=nis,
                       status=status, P=P if keep_covariance else None)
