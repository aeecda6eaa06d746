"""Square roots of covariance matrices, shared by the sigma-point and ensemble filters."""

from __future__ import annotations

import warnings

import numpy as np


class CovarianceWarning(RuntimeWarning):
    """A covariance was not positive definite; a clipped square root was used instead."""


_fallbacks = 0


def fallback_count() -> int:
    """How many times ``psd_sqrt`` has fallen back to the clipped square root in this process.

    A caller reads it before and after its own calls to see whether its
    covariance needed the fallback (the count is shared by every filter).
    """
    return _fallbacks


def psd_sqrt(P: np.ndarray) -> np.ndarray:
    """A lower-triangular ``L`` with ``L L' = P`` (Cholesky).

    If round-off has made ``P`` slightly indefinite, falls back to the
    symmetric square root of ``P`` with its negative eigenvalues set to zero,
    which is the nearest positive semi-definite matrix (Higham 1988). The
    fallback is counted (``fallback_count``) and issues a ``CovarianceWarning``
    (shown once per calling line under Python's default warning filter): a
    filter whose covariance keeps needing it has lost positive definiteness
    by more than round-off.
    """
    try:
        return np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        global _fallbacks
        _fallbacks += 1
        warnings.warn("covariance not positive definite: Cholesky failed, negative "
                      "eigenvalues set to zero (estimator.sigma.psd_sqrt)",
                      CovarianceWarning, stacklevel=2)
        w, V = np.linalg.eigh(0.5 * (P + P.T))
        return V * np.sqrt(np.clip(w, 0.0, None))
