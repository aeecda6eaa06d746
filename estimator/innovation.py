"""The innovation of a measurement update, the same record for all three filters.

A filter's ``innovation(measurement)`` predicts the measurement and returns
this record; supervision may test it (NIS gate) or inflate its noise before
handing it back to the filter's ``correct``. It holds only what every filter
has: the predicted measurement and the second moments.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Innovation:
    """Predicted measurement statistics of one update.

    Attributes
    ----------
    y : the measured value.
    y_hat : the predicted measurement.
    S : innovation covariance ``H P H' + R`` (or its sigma-point / ensemble estimate).
    Pxy : state-measurement cross covariance ``P H'``.
    R : measurement noise covariance.
    """

    y: np.ndarray
    y_hat: np.ndarray
    S: np.ndarray
    Pxy: np.ndarray
    R: np.ndarray

    @cached_property
    def nu(self) -> np.ndarray:
        """The innovation ``y - y_hat``."""
        return self.y - self.y_hat

    @cached_property
    def _solved(self) -> np.ndarray:
        """``S^-1 [Pxy', nu]`` in one solve (gain and NIS share it)."""
        return np.linalg.solve(self.S, np.column_stack([self.Pxy.T, self.nu]))

    @property
    def nis(self) -> float:
        """Normalised innovation squared ``nu' S^-1 nu`` (chi-square, ``len(y)`` dof)."""
        return float(self.nu @ self._solved[:, -1])

    def gain(self) -> np.ndarray:
        """Kalman gain ``K = Pxy S^-1`` (solved, not inverted)."""
        return self._solved[:, :-1].T

    def inflated(self, factor: float) -> Innovation:
        """The same innovation with the measurement noise scaled by ``factor`` (>= 1).

        ``R -> factor R`` and ``S`` changed by the same amount: what the filter
        would have predicted for a noisier sensor. Unchanged for ``factor == 1``.
        """
        if factor == 1.0:
            return self
        extra = (factor - 1.0) * self.R
        return Innovation(y=self.y, y_hat=self.y_hat, S=self.S + extra, Pxy=self.Pxy,
                          R=self.R + extra)
