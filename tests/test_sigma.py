"""``estimator.sigma.psd_sqrt``: Cholesky, and a fallback that says when it was needed."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimator import sigma


def _rotation(seed: int) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((6, 6)))
    return q


def test_positive_definite_takes_cholesky_silently():
    V = _rotation(0)
    P = V @ np.diag([1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8]) @ V.T
    before = sigma.fallback_count()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails the test
        L = sigma.psd_sqrt(P)
    assert sigma.fallback_count() == before
    np.testing.assert_array_equal(L, np.tril(L))
    np.testing.assert_allclose(L @ L.T, P, rtol=0, atol=1e-15)


def test_indefinite_falls_back_is_counted_and_warns():
    V = _rotation(1)
    w = np.array([1e-2, 1e-3, 1e-4, 1e-5, 1e-6, -1e-12])  # round-off made it indefinite
    P = V @ np.diag(w) @ V.T
    before = sigma.fallback_count()
    with pytest.warns(sigma.CovarianceWarning, match="not positive definite"):
        S = sigma.psd_sqrt(P)
    assert sigma.fallback_count() == before + 1
    # The nearest positive semi-definite matrix: the same eigenvectors, the negative one at 0.
    np.testing.assert_allclose(S @ S.T, V @ np.diag(np.clip(w, 0, None)) @ V.T, rtol=0,
                               atol=1e-15)
