r"""Continuous-discrete unscented Kalman filter (CDUKF), with sigma points drawn as body rotations.

The covariance ``P`` of the state is kept, like the CDEKF's, in the Euler
coordinates of ``PROBLEM.md``. The sigma points are drawn in the local
coordinates ``xi = [delta; d beta]`` of the mean instead: ``delta`` (rad,
body axes) is the small body rotation that takes the mean attitude to the
point's, ``D_i = exp(-[delta_i]x) D(alpha)``, and ``d beta`` (rad/s) the
bias offset. To first order ``delta = B(alpha) d alpha`` (``model.B``), so

.. math::  P_\xi = T P T^T, \qquad T = \mathrm{blkdiag}(B(\alpha), I),
           \qquad P = T^{-1} P_\xi T^{-T}, \quad T^{-1} = \mathrm{blkdiag}(A(\alpha), I).

In Euler coordinates the spread of the points would grow like
``1/cos(theta)`` near ``theta = +-90 deg``: with a degree of attitude
uncertainty, points tens of degrees apart in roll and yaw that stand for
rotations a few degrees apart, and an unscented transform far outside the
range where it approximates. In ``xi`` the points are the physical rotations
``+-sqrt(n + lambda)`` sigma about the mean, whatever the attitude (the
"unscented quaternion estimator" USQUE of Crassidis & Markley 2003 does the
same with quaternions).

Prediction: each point's attitude follows the exact held-rate solution
``D_i <- exp(-[u - beta_i]x dt) D_i`` over each substep (as in the CDEKF);
the weighted mean of the points' rotations ``delta_i = -log(D_i D_0^T)``
about the centre point gives the mean, their spread ``P_xi``, and the
process noise of ``G Q G'`` accumulated over the substep
(``AttitudeModel.discrete_noise``) is added in Euler coordinates. Update:
the unscented transform of ``h`` over the points, the gain in local
coordinates ``K_xi = P_xi,y S^-1``, and the correction ``K_xi nu`` applied as
a rotation of the mean (``D <- exp(-[delta]x) D``), so it is exact at any
``theta`` rather than a step in Euler angles.

Scaled unscented transform (Wan & van der Merwe 2000), ``n = 6``:

.. math::

    \lambda = \alpha^2 (n + \kappa) - n, \quad
    \xi_i = 0,\ \pm\sqrt{n + \lambda}\, L_i \ (L L^T = P_\xi), \quad
    W^m_0 = \frac{\lambda}{n+\lambda}, \quad
    W^c_0 = W^m_0 + 1 - \alpha^2 + \beta, \quad
    W_i = \frac{1}{2(n+\lambda)}
"""

from __future__ import annotations

import numpy as np

from .base import GaussianFilter, substeps, symmetrize
from .innovation import Innovation
from .measurements import Measurement
from .model import A, AttitudeModel, B, D
from .rotations import euler_from_dcm, so3_exp, so3_log
from .sigma import psd_sqrt

N_STATE = 6


def to_local(alpha: np.ndarray) -> np.ndarray:
    """``T = blkdiag(B(alpha), I)``: Euler-coordinate deviations to local ``[delta; d beta]``."""
    T = np.eye(N_STATE)
    T[:3, :3] = B(alpha)
    return T


def to_euler(alpha: np.ndarray) -> np.ndarray:
    """``T^-1 = blkdiag(A(alpha), I)``: local deviations to Euler coordinates."""
    T = np.eye(N_STATE)
    T[:3, :3] = A(alpha)
    return T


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

    def sigma_deviations(self) -> np.ndarray:
        """The ``2n + 1`` sigma points in local coordinates ``xi`` about the mean, one per row."""
        T = to_local(self.state.x[:3])
        L = self._scale * psd_sqrt(T @ self.state.P @ T.T)
        return np.concatenate([np.zeros((1, N_STATE)), L.T, -L.T])

    def _spread(self, Xi: np.ndarray, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean of ``Z`` and cross covariance of ``Xi`` (about its mean) with ``Z``."""
        z_mean = self.Wm @ Z
        return z_mean, (Xi - self.Wm @ Xi).T @ (self.Wc[:, None] * (Z - z_mean))

    def predict(self, u: np.ndarray, dt: float, rotation: np.ndarray | None = None,
                rotation_variance: float = 0.0) -> None:
        count, step = substeps(dt, self.max_substep)
        E0 = np.eye(3) if rotation is None else so3_exp(rotation)
        for _ in range(count):
            Xi = self.sigma_deviations()
            x = self.state.x
            bias = x[3:] + Xi[:, 3:]
            Di = so3_exp(-(u - bias) * step) @ E0 @ so3_exp(-Xi[:, :3]) @ D(x[:3])
            Xi[:, :3] = -so3_log(Di @ Di[0].T)  # rotations about the centre point
            xi_mean, P_xi = self._spread(Xi, Xi)
            alpha = euler_from_dcm(so3_exp(-xi_mean[:3]) @ Di[0])
            self.state.x = np.concatenate([alpha, x[3:] + xi_mean[3:]])
            T_inv = to_euler(alpha)
            self.state.P = symmetrize(T_inv @ P_xi @ T_inv.T) + self.model.discrete_noise(
                T_inv[:3, :3], step, rotation_variance / count)
            E0 = np.eye(3)

    def innovation(self, measurement: Measurement) -> Innovation:
        """Unscented prediction of ``measurement``; ``Pxy`` in Euler coordinates, as the CDEKF's."""
        Xi = self.sigma_deviations()
        x = self.state.x
        alpha = euler_from_dcm(so3_exp(-Xi[:, :3]) @ D(x[:3]))
        Y = measurement.h(np.column_stack([alpha, x[3:] + Xi[:, 3:]]))
        y_hat, Pxy = self._spread(Xi, Y)
        _, S = self._spread(Y, Y)
        return Innovation(y=measurement.y, y_hat=y_hat, S=S + measurement.R,
                          Pxy=to_euler(x[:3]) @ Pxy, R=measurement.R)

    def correct(self, measurement: Measurement, innovation: Innovation) -> None:
        """The update ``K_xi nu`` as a body rotation of the mean; ``P_xi - K_xi S K_xi'``."""
        x = self.state.x
        T = to_local(x[:3])
        K = T @ innovation.gain()
        xi = K @ innovation.nu
        P_xi = T @ self.state.P @ T.T - K @ innovation.S @ K.T
        alpha = euler_from_dcm(so3_exp(-xi[:3]) @ D(x[:3]))
        self.state.x = np.concatenate([alpha, x[3:] + xi[3:]])
        T_inv = to_euler(alpha)
        self.state.P = symmetrize(T_inv @ P_xi @ T_inv.T)
