r"""Continuous-discrete unscented Kalman filter (CDUKF).

Prediction: sigma points of ``N(x, P)`` are carried through the deterministic
model ``dx/dt = f(x, u)`` over each substep (exactly, as in the CDEKF, since
the gyro sample is held), and the process noise of ``G Q G'`` accumulated over
the substep (``AttitudeModel.discrete_noise``) is added to the sigma-point
covariance. Update: the unscented transform of ``h``.

Scaled unscented transform (Wan & van der Merwe 2000), ``n = 6``:

.. math::

    \lambda = \alpha^2 (n + \kappa) - n, \quad
    \mathcal{X} = [x,\ x \pm \sqrt{n + \lambda}\, L_i], \quad
    W^m_0 = \frac{\lambda}{n+\lambda}, \quad
    W^c_0 = W^m_0 + 1 - \alpha^2 + \beta, \quad
    W_i = \frac{1}{2(n+\lambda)}
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .base import GaussianFilter, Measurement, substeps, symmetrize
from .innovation import Innovation
from .model import A, AttitudeModel, rotate_attitude
from .rotations import so3_exp
from .sigma import psd_sqrt

N_STATE = 6


class CDUKF(GaussianFilter):
    """CDUKF with the scaling parameters ``alpha``, ``beta``, ``kappa``."""

    def __init__(
        self,
        model: AttitudeModel,
        max_substep: float,
        *,
        alpha: float = 1.0,
        beta: float = 2.0,
        kappa: float = 0.0,
    ) -> None:
        super().__init__(model, max_substep)
        lam = alpha**2 * (N_STATE + kappa) - N_STATE
        self._scale = np.sqrt(N_STATE + lam)
        self.Wm = np.full(2 * N_STATE + 1, 0.5 / (N_STATE + lam))
        self.Wc = self.Wm.copy()
        self.Wm[0] = lam / (N_STATE + lam)
        self.Wc[0] = self.Wm[0] + 1.0 - alpha**2 + beta

    def sigma_points(self) -> np.ndarray:
        """The ``2n + 1`` sigma points of the current estimate, one per row."""
        L = self._scale * psd_sqrt(self.P)
        return self.x + np.concatenate([np.zeros((1, N_STATE)), L.T, -L.T])

    def _moments(self, X: np.ndarray, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean of ``Z`` and cross covariance of ``X`` (about ``x``) with ``Z``."""
        z_mean = self.Wm @ Z
        return z_mean, (X - self.Wm @ X).T @ (self.Wc[:, None] * (Z - z_mean))

    def predict(self, u: np.ndarray, dt: float, rotation: np.ndarray | None = None) -> None:
        count, step = substeps(dt, self.max_substep)
        E0 = np.eye(3) if rotation is None else so3_exp(rotation)
        for _ in range(count):
            X = self.sigma_points()
            X[:, :3] = rotate_attitude(X[:, :3], so3_exp(-(u - X[:, 3:]) * step) @ E0)
            self.x, P = self._moments(X, X)
            self.P = symmetrize(P) + self.model.discrete_noise(A(self.x[:3]), step)
            self._canonicalize()
            E0 = np.eye(3)

    def innovation(self, y: np.ndarray, rows: np.ndarray) -> Innovation:
        return self._unscented(
            lambda X: self.model.h(X)[:, rows], y[rows], rows, self.model.R_rows(rows)
        )

    def innovation_of(self, measurement: Measurement) -> Innovation:
        return self._unscented(measurement.h, measurement.y, measurement.rows, measurement.R)

    def _unscented(
        self, h: Callable[[np.ndarray], np.ndarray], y: np.ndarray, rows: np.ndarray, R: np.ndarray
    ) -> Innovation:
        """Unscented prediction of the measurement ``h`` (stacked over sigma points)."""
        X = self.sigma_points()
        Y = h(X)
        y_hat, Pxy = self._moments(X, Y)
        _, S = self._moments(Y, Y)
        return Innovation(rows=rows, y=y, y_hat=y_hat, S=S + R, Pxy=Pxy, R=R)
