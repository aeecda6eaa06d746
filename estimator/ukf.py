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

import numpy as np

from .base import GaussianFilter, substeps, symmetrize
from .innovation import Innovation
from .measurements import Measurement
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
        L = self._scale * psd_sqrt(self.state.P)
        return self.state.x + np.concatenate([np.zeros((1, N_STATE)), L.T, -L.T])

    def _moments(self, X: np.ndarray, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean of ``Z`` and cross covariance of ``X`` (about its mean) with ``Z``."""
        z_mean = self.Wm @ Z
        return z_mean, (X - self.Wm @ X).T @ (self.Wc[:, None] * (Z - z_mean))

    def predict(self, u: np.ndarray, dt: float, rotation: np.ndarray | None = None,
                rotation_variance: float = 0.0) -> None:
        count, step = substeps(dt, self.max_substep)
        E0 = np.eye(3) if rotation is None else so3_exp(rotation)
        for _ in range(count):
            X = self.sigma_points()
            X[:, :3] = rotate_attitude(X[:, :3], so3_exp(-(u - X[:, 3:]) * step) @ E0)
            x, P = self._moments(X, X)
            self.state.x = x
            self.state.P = symmetrize(P) + self.model.discrete_noise(
                A(x[:3]), step, rotation_variance / count)
            self._canonicalize()
            E0 = np.eye(3)

    def innovation(self, measurement: Measurement) -> Innovation:
        """Unscented prediction of ``measurement`` (``h`` stacked over the sigma points)."""
        X = self.sigma_points()
        Y = measurement.h(X)
        y_hat, Pxy = self._moments(X, Y)
        _, S = self._moments(Y, Y)
        return Innovation(y=measurement.y, y_hat=y_hat, S=S + measurement.R, Pxy=Pxy,
                          R=measurement.R)
