r"""The measurement kinds the filters update with, all through one path.

Each kind is a small record: the measured value ``y``, its noise covariance
``R``, and the prediction ``h(x)`` for one state or a stack of them (sigma
points, ensemble members) with its Jacobian ``h_and_H(x)`` at one state. A
filter needs nothing else (``AttitudeFilter.innovation`` / ``correct``); the
supervision modules build the measurements and choose their ``R``.

- ``Gravity``: the direction of the specific force, ``h(x) = D(alpha) e3``
  (``PROBLEM.md`` (4), (7), with ``dv/dt = 0``);
- ``FieldDirection``: the direction of the magnetic field, ``h(x) = D(alpha) n``
  (``PROBLEM.md`` (5), (7));
- ``Heading``: a scalar magnetometer pseudo-measurement that sees only the
  heading (``mag_heading_only``);
- ``ZeroRate``: at rest the gyro measures its bias, ``h(x) = beta``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import E3, B, D, direction_and_jacobian


@dataclass(frozen=True)
class Gravity:
    """Specific-force direction (body axes, unit length) with covariance ``R`` (3 x 3)."""

    y: np.ndarray
    R: np.ndarray
    name = "acc"

    def h(self, x: np.ndarray) -> np.ndarray:
        """``D(alpha) e3`` of one state or a stack, shape ``(..., 3)``."""
        return D(np.asarray(x, dtype=float)[..., :3])[..., :, 2]

    def h_and_H(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h`` and ``dh/dx = [[D e3]x B(alpha), 0]`` (``model.direction_and_jacobian``)."""
        return direction_and_jacobian(x, E3)


@dataclass(frozen=True)
class FieldDirection:
    """Magnetic field direction (body axes, unit length) for the reference ``n`` (ENU)."""

    y: np.ndarray
    R: np.ndarray
    n: np.ndarray
    name = "mag"

    def h(self, x: np.ndarray) -> np.ndarray:
        """``D(alpha) n`` of one state or a stack, shape ``(..., 3)``."""
        return D(np.asarray(x, dtype=float)[..., :3]) @ self.n

    def h_and_H(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``h`` and ``dh/dx = [[D n]x B(alpha), 0]`` (``model.direction_and_jacobian``)."""
        return direction_and_jacobian(x, self.n)


@dataclass(frozen=True)
class Heading:
    r"""Magnetometer pseudo-measurement that observes only the heading.

    The measured field direction with its component along the estimated
    vertical ``u = D(alpha_hat) e3`` removed is ``level`` (body axes, unit);
    in ground axes it points north, so its east component

    .. math::  z = h(x) = e^T D(\alpha)^T \mathrm{level},
        \qquad e = \frac{n \times e_3}{|n \times e_3|}

    is zero up to noise (``y = 0``). At the estimate ``D^T level`` is
    horizontal, so to first order ``z`` changes only with a rotation about the
    ground vertical: the update cannot move roll and pitch directly.
    ``dh/dalpha = (level x D e)^T B(alpha)``.
    """

    level: np.ndarray
    east: np.ndarray
    R: np.ndarray
    name = "mag"

    @classmethod
    def from_direction(cls, direction: np.ndarray, up: np.ndarray, n: np.ndarray,
                       variance: float) -> Heading | None:
        """The pseudo-measurement of a unit field direction (None if the field looks vertical).

        ``variance`` is that of one component of ``direction``; dividing by the
        squared length of its level part gives the variance of ``z``.
        """
        level = direction - (direction @ up) * up
        norm = float(np.linalg.norm(level))
        east = np.cross(n, E3)
        east_norm = float(np.linalg.norm(east))
        if norm < 1e-3 or east_norm < 1e-3:
            return None
        return cls(level=level / norm, east=east / east_norm,
                   R=np.array([[variance / norm**2]]))

    @property
    def y(self) -> np.ndarray:
        """The measured value (zero)."""
        return np.zeros(1)

    def h(self, x: np.ndarray) -> np.ndarray:
        """``z`` of one state or a stack, shape ``(..., 1)``."""
        ground = np.einsum("...ji,j->...i", D(np.asarray(x, dtype=float)[..., :3]), self.level)
        return (ground @ self.east)[..., None]

    def h_and_H(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``z`` and ``dz/dx`` (1 x 6) of one state."""
        alpha = np.asarray(x, dtype=float)[:3]
        east_body = D(alpha) @ self.east
        H = np.zeros((1, 6))
        H[0, :3] = np.cross(self.level, east_body) @ B(alpha)
        return np.array([float(self.level @ east_body)]), H


@dataclass(frozen=True)
class ZeroRate:
    """At rest the gyro sample ``y`` (rad/s, body axes) measures the bias: ``h(x) = beta``."""

    y: np.ndarray
    R: np.ndarray
    name = "rest"

    def h(self, x: np.ndarray) -> np.ndarray:
        """``beta`` of one state or a stack, shape ``(..., 3)``."""
        return np.asarray(x, dtype=float)[..., 3:6]

    def h_and_H(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``beta`` and ``[0, I]``."""
        H = np.zeros((3, 6))
        H[:, 3:] = np.eye(3)
        return np.asarray(x, dtype=float)[3:6].copy(), H


Measurement = Gravity | FieldDirection | Heading | ZeroRate
