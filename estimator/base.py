"""The protocol every filter follows, and the Gaussian (mean + covariance) base.

A filter holds its estimate at the time of the last operation and offers:

- ``predict(u, dt, rotation, rotation_variance)``: apply the known body
  rotation ``D -> exp([rotation]x) D`` if given (the estimator uses it to
  replace the previous step's held gyro sample by the interpolated one), then
  propagate over ``dt`` (s) with the gyro sample ``u`` (rad/s) held, in
  substeps no longer than ``max_substep``, adding ``rotation_variance`` (rad^2,
  isotropic in body axes) spread over the substeps to the gyro noise;
- ``innovation(measurement)`` and ``correct(measurement, innovation)``: the
  measurement update (``measurements.py``), split so that supervision can test
  or inflate the innovation in between;
- ``mean``, ``covariance``: the estimate (Euler angles in the canonical ranges);
- ``get_state()`` / ``set_state()``: everything the filter remembers, as a
  JSON-serialisable dict (the FMU's ``getFMUstate`` uses this).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from .innovation import Innovation
from .measurements import Measurement
from .model import AttitudeModel
from .records import array_field, from_dict, to_dict
from .rotations import canonical_euler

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
    def predict(self, u: np.ndarray, dt: float, rotation: np.ndarray | None = None,
                rotation_variance: float = 0.0) -> None:
        """Rotate by ``exp([rotation]x)``, then propagate ``dt`` seconds with ``u`` held."""

    @abstractmethod
    def innovation(self, measurement: Measurement) -> Innovation:
        """Predict ``measurement`` from the current estimate."""

    @abstractmethod
    def correct(self, measurement: Measurement, innovation: Innovation) -> None:
        """Measurement update with ``innovation`` (from ``innovation``, possibly inflated)."""

    @abstractmethod
    def get_state(self) -> dict[str, Any]:
        """Everything the filter remembers, JSON-serialisable."""

    @abstractmethod
    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what ``get_state`` returned."""


@dataclass
class GaussianState:
    """What the CDEKF and CDUKF remember: mean ``x`` and covariance ``P``."""

    x: np.ndarray = array_field(6)
    P: np.ndarray = array_field(6, 6)


class GaussianFilter(AttitudeFilter):
    """Shared part of the CDEKF and CDUKF: the estimate is a mean ``x`` and covariance ``P``."""

    def __init__(self, model: AttitudeModel, max_substep: float) -> None:
        super().__init__(model, max_substep)
        self.state = GaussianState()

    @property
    def mean(self) -> np.ndarray:
        return self.state.x

    @property
    def covariance(self) -> np.ndarray:
        return self.state.P

    def reset(self, x0: np.ndarray, P0: np.ndarray) -> None:
        self.state = GaussianState(np.array(x0, dtype=float), np.array(P0, dtype=float))
        self._canonicalize()

    def _canonicalize(self) -> None:
        """Bring the Euler angles to the canonical ranges (theta in [-pi/2, pi/2])."""
        x = self.state.x
        phi, theta, psi = x[:3].tolist()
        if abs(theta) <= math.pi / 2 and -math.pi < phi <= math.pi and -math.pi < psi <= math.pi:
            return
        alpha, flipped = canonical_euler(x[:3])
        self.state.x = np.concatenate([alpha, x[3:]])
        if flipped:
            self.state.P = BRANCH_SWITCH @ self.state.P @ BRANCH_SWITCH

    def get_state(self) -> dict[str, Any]:
        return to_dict(self.state)

    def set_state(self, state: dict[str, Any]) -> None:
        self.state = from_dict(GaussianState, state)
