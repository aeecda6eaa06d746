"""Error metrics against a known truth: attitude errors, NEES and chi-square bounds."""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from .model import D
from .rotations import wrap_angle


def euler_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Estimated minus true Euler angles (rad), wrapped to ``(-pi, pi]``; shape ``(..., 3)``."""
    return wrap_angle(np.asarray(estimate)[..., :3] - np.asarray(truth)[..., :3])


def attitude_error_angle(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between estimated and true attitude.

    This is the total attitude error, free of the Euler parametrisation (it
    stays meaningful near theta = +-90 deg, where single angles are not).
    """
    D_err = D(np.asarray(estimate)[..., :3]) @ np.swapaxes(D(np.asarray(truth)[..., :3]), -1, -2)
    cos_angle = (np.trace(D_err, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos_angle, -1.0, 1.0))


def state_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Full 6-state error ``[euler_error, bias_error]``."""
    estimate, truth = np.asarray(estimate), np.asarray(truth)
    return np.concatenate([euler_error(estimate, truth), estimate[..., 3:] - truth[..., 3:]], -1)


def nees(error: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Normalised estimation error squared ``e' P^-1 e`` for stacks of errors and covariances."""
    error = np.asarray(error)
    return np.einsum("...i,...i->...", error, np.linalg.solve(P, error[..., None])[..., 0])


def chi2_mean_bounds(dof: int, samples: int, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided bounds of the mean of ``samples`` independent chi-square(``dof``) values.

    The mean NEES over ``M`` Monte Carlo runs of an ``n``-state filter that
    is consistent lies within ``chi2_mean_bounds(n, M)`` with the given
    probability (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4).
    """
    tail = (1.0 - confidence) / 2.0
    lo, hi = chi2.ppf([tail, 1.0 - tail], dof * samples) / samples
    return float(lo), float(hi)


def rmse(values: np.ndarray, axis: int | None = 0) -> np.ndarray:
    """Root mean square along ``axis`` (non-finite entries ignored)."""
    values = np.asarray(values, dtype=float)
    return np.sqrt(np.nanmean(np.where(np.isfinite(values), values, np.nan) ** 2, axis=axis))
