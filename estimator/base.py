"""The protocol every filter follows, and the Gaussian (mean + covariance) base.

A filter holds its estimate at the time of the last operation and offers:

- ``predict(u, dt, rotation)``: apply the known body rotation
  ``D -> exp([rotation]x) D`` if given (the estimator uses it to replace the
  previous step's held gyro sample by the interpolated one), then propagate
  over ``dt`` (s) with the gyro sample ``u`` (rad/s) held, in substeps no
  longer than ``max_substep``;
- ``innovation(y, rows)`` and ``correct(innovation)``: the measurement update,
  split so that the caller can gate the innovation in between;
  ``innovation_of(measurement)`` does the same for a pseudo-measurement with
  its own ``h`` (the heading-only magnetometer update);
- ``mean``, ``covariance``: the estimate (Euler angles in the canonical ranges);
- ``get_state()`` / ``set_state()``: everything the filter remembers, as a
  JSON-serialisable dict (the FMU's ``getFMUstate`` uses this).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, Protocol

import numpy as np

from .innovation import Innovation
from .model import AttitudeModel
from .rotations import canonical_euler


class Measurement(Protocol):
    """A measurement other than the sensor rows of ``model.h`` (see ``model.HeadingMeasurement``).

    ``rows`` labels its rows (indices of ``y = [acc/g; mag/|m_g|]`` it stands for),
    ``y`` the measured values, ``R`` their noise covariance, ``h(x)`` the prediction
    for one state or a stack (shape ``(..., len(rows))``), ``h_and_H(x)`` the
    prediction and Jacobian at one state.
    """

    rows: np.ndarray

    @property
    def y(self) -> np.ndarray: ...

    @property
    def R(self) -> np.ndarray: ...

    def h(self, x: np.ndarray) -> np.ndarray: ...

    def h_and_H(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


#: Jacobian of the Euler branch switch (phi + pi, pi - theta, psi + pi) on the full state.
BRANCH_SWITCH = np.diag([1.0, -1.0, 1.0, 1.0, 1.0, 1.0])


def substeps(dt: float, max_substep: float) -> tuple[int, float]:
    """Number and length of equal substeps covering ``dt`` with none above ``max_substep``."""
    count = max(1, math.ceil(dt / max_substep - 1e-9))
    return count, dt / count


def symmetrize(P: np.ndarray) -> np.ndarray:
    """``(P + P')/2``: removes the asymmetry that round-off leaves."""
    return 0.5 * (P + P.T)


class AttitudeFilter(ABC):
    """Common interface of CDEKF, CDUKF and CDEnKF."""

    def __init__(self, model: AttitudeModel, max_substep: float) -> None:
        self.model = model
        self.max_substep = max_substep

    @property
    @abstractmethod
    def mean(self) -> np.ndarray:
        """State estimate ``[phi, theta, psi, beta_x, beta_y, beta_z]`` (rad, rad/s)."""

    @property
    @abstractmethod
    def covariance(self) -> np.ndarray:
        """Covariance of the estimate (6 x 6, rad^2, rad^2/s, rad^2/s^2)."""

    @abstractmethod
    def reset(self, x0: np.ndarray, P0: np.ndarray) -> None:
        """Restart from the Gaussian ``N(x0, P0)``."""

    @abstractmethod
    def predict(self, u: np.ndarray, dt: float, rotation: np.ndarray | None = None) -> None:
        """Rotate by ``exp([rotation]x)``, then propagate ``dt`` seconds with ``u`` held."""

    @abstractmethod
    def innovation(self, y: np.ndarray, rows: np.ndarray) -> Innovation:
        """Predict the rows ``rows`` of the measurement ``y``."""

    @abstractmethod
    def innovation_of(self, measurement: Measurement) -> Innovation:
        """Predict a scalar or vector pseudo-measurement (e.g. ``model.HeadingMeasurement``)."""

    @abstractmethod
    def correct(self, innovation: Innovation) -> None:
        """Measurement update with a (possibly gated) innovation."""

    @abstractmethod
    def get_state(self) -> dict[str, Any]:
        """Everything the filter remembers, JSON-serialisable."""

    @abstractmethod
    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what ``get_state`` returned."""


class GaussianFilter(AttitudeFilter):
    """Shared part of the CDEKF and CDUKF: the estimate is a mean ``x`` and covariance ``P``."""

    def __init__(self, model: AttitudeModel, max_substep: float) -> None:
        super().__init__(model, max_substep)
        self.x = np.zeros(6)
        self.P = np.eye(6)

    @property
    def mean(self) -> np.ndarray:
        return self.x

    @property
    def covariance(self) -> np.ndarray:
        return self.P

    def reset(self, x0: np.ndarray, P0: np.ndarray) -> None:
        self.x = np.array(x0, dtype=float)
        self.P = np.array(P0, dtype=float)
        self._canonicalize()

    def correct(self, innovation: Innovation) -> None:
        if len(innovation.rows) == 0:
            return
        K = innovation.gain()
        self.x = self.x + K @ innovation.nu
        self.P = symmetrize(self._posterior_covariance(K, innovation))
        self._canonicalize()

    def _posterior_covariance(self, K: np.ndarray, innovation: Innovation) -> np.ndarray:
        """``P - K S K'``; the CDEKF overrides this with the Joseph form."""
        return self.P - K @ innovation.S @ K.T

    def _canonicalize(self) -> None:
        """Bring the Euler angles to the canonical ranges (theta in [-pi/2, pi/2])."""
        phi, theta, psi = self.x[:3].tolist()
        if abs(theta) <= math.pi / 2 and -math.pi < phi <= math.pi and -math.pi < psi <= math.pi:
            return
        alpha, flipped = canonical_euler(self.x[:3])
        self.x = np.concatenate([alpha, self.x[3:]])
        if flipped:
            self.P = BRANCH_SWITCH @ self.P @ BRANCH_SWITCH

    def get_state(self) -> dict[str, Any]:
        return {"x": self.x.tolist(), "P": self.P.tolist()}

    def set_state(self, state: dict[str, Any]) -> None:
        self.x = np.array(state["x"], dtype=float)
        self.P = np.array(state["P"], dtype=float)
