"""Square roots of covariance matrices, shared by the sigma-point and ensemble filters."""

from __future__ import annotations

import numpy as np


def psd_sqrt(P: np.ndarray) -> np.ndarray:
    """A lower-triangular ``L`` with ``L L' = P`` (Cholesky).

    If round-off has made ``P`` slightly indefinite, falls back to the
    symmetric square root of ``P`` with its negative eigenvalues set to zero,
    which is the nearest positive semi-definite matrix (Higham 1988).
    """
    try:
        return np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(0.5 * (P + P.T))
        return V * np.sqrt(np.clip(w, 0.0, None))
