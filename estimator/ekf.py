"""Continuous-discrete extended Kalman filter (CDEKF).

Between samples the mean follows ``dx/dt = f(x, u)`` and the covariance the
Riccati equation ``dP/dt = F P + P F' + G Q G'``. With the gyro sample held
over a substep both have closed-form solutions (``model.held_rate_transition``
and ``AttitudeModel.discrete_noise``), so each substep is

.. math::  x^+ = \\phi_{dt}(x), \\qquad P^+ = \\Phi P \\Phi^T + Q_d

which is the exact solution of the two differential equations, not an
approximation of them. The update is the EKF update with ``H = dh/dx`` in
Joseph form (Bucy & Joseph; Bar-Shalom et al. 2001, eq. 5.2.3-18), which keeps
``P`` symmetric positive definite under round-off and a suboptimal gain.
"""

from __future__ import annotations

import numpy as np

from .base import GaussianFilter, substeps, symmetrize
from .innovation import Innovation
from .measurements import Measurement
from .model import held_rate_transition
from .rotations import so3_exp


class CDEKF(GaussianFilter):
    """CDEKF on the state ``[phi, theta, psi, beta]`` of ``PROBLEM.md``."""

    def predict(self, u: np.ndarray, dt: float, rotation: np.ndarray | None = None,
                rotation_variance: float = 0.0) -> None:
        count, step = substeps(dt, self.max_substep)
        E0 = None if rotation is None else so3_exp(rotation)
        x, P = self.state.x, self.state.P
        for _ in range(count):
            x, Phi, A_end = held_rate_transition(x, u, step, E0)
            P = Phi @ P @ Phi.T + self.model.discrete_noise(A_end, step,
                                                            rotation_variance / count)
            E0 = None
        self.state.x, self.state.P = x, symmetrize(P)

    def innovation(self, measurement: Measurement) -> Innovation:
        """The measurement linearised at ``x``: ``S = H P H' + R``, ``Pxy = P H'``."""
        y_hat, H = measurement.h_and_H(self.state.x)
        Pxy = self.state.P @ H.T
        return Innovation(y=measurement.y, y_hat=y_hat, S=H @ Pxy + measurement.R, Pxy=Pxy,
                          R=measurement.R)

    def correct(self, measurement: Measurement, innovation: Innovation) -> None:
        """``x + K nu``; Joseph form ``(I - K H) P (I - K H)' + K R K'``, H at the prior mean."""
        K = innovation.gain()
        _, H = measurement.h_and_H(self.state.x)
        I_KH = np.eye(6) - K @ H
        P = I_KH @ self.state.P @ I_KH.T + K @ innovation.R @ K.T
        self.state.x = self.state.x + K @ innovation.nu
        self.state.P = symmetrize(P)
        self._canonicalize()
