"""The innovation of a measurement update, shared by all three filters.

A filter's ``innovation(y, rows)`` predicts the measurement and returns this
record; the caller may gate it (drop the rows of a sensor) before passing it
to the filter's ``correct``. Keeping the two apart lets the gating and the
NIS bookkeeping live in one place for all filters.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

ACC_ROWS = np.arange(0, 3)
MAG_ROWS = np.arange(3, 6)


def in_rows(rows: np.ndarray, sensor_rows: np.ndarray) -> np.ndarray:
    """Mask of the entries of ``rows`` that belong to ``sensor_rows`` (a contiguous range).

    ``np.isin`` does the same in general, at ten times the cost per update.
    """
    return (rows >= sensor_rows[0]) & (rows <= sensor_rows[-1])


def _index(keep: np.ndarray) -> slice | np.ndarray:
    """The rows where ``keep`` is true, as a slice when they are contiguous (cheaper views)."""
    idx = np.flatnonzero(keep)
    if len(idx) and idx[-1] - idx[0] + 1 == len(idx):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


@dataclass(frozen=True)
class Innovation:
    """Predicted measurement statistics for the rows ``rows`` of ``y``.

    Attributes
    ----------
    rows : indices into ``y = [acc/g; mag/|m_g|]`` that take part (0-2 acc, 3-5 mag).
    y : the measured values of those rows.
    y_hat : the predicted measurement.
    S : innovation covariance ``H P H' + R`` (or its sigma-point / ensemble estimate).
    Pxy : state-measurement cross covariance ``P H'``.
    R : measurement noise covariance of the rows.
    H : measurement Jacobian of the rows (CDEKF only, for the Joseph form).
    Y : predicted measurement of each ensemble member (CDEnKF only).
    """

    rows: np.ndarray
    y: np.ndarray
    y_hat: np.ndarray
    S: np.ndarray
    Pxy: np.ndarray
    R: np.ndarray
    H: np.ndarray | None = None
    Y: np.ndarray | None = None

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
        """Normalised innovation squared ``nu' S^-1 nu`` (chi-square, ``len(rows)`` dof)."""
        if len(self.rows) == 0:
            return 0.0
        return float(self.nu @ self._solved[:, -1])

    def block(self, sensor_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``nu``, ``S`` and ``R`` of the rows that belong to ``sensor_rows`` (views)."""
        part = _index(in_rows(self.rows, sensor_rows))
        square = (part, part) if isinstance(part, slice) else np.ix_(part, part)
        return self.nu[part], self.S[square], self.R[square]

    def block_nis(self, sensor_rows: np.ndarray) -> float:
        """NIS of the part of the innovation that belongs to ``sensor_rows`` alone."""
        nu, S, _ = self.block(sensor_rows)
        return float(nu @ np.linalg.solve(S, nu)) if len(nu) else 0.0

    def select(self, keep: np.ndarray) -> Innovation:
        """The innovation restricted to the rows where ``keep`` is true.

        Exact for all three filters: the statistics of a subset of the rows are
        the corresponding blocks.
        """
        if keep.all():
            return self
        idx = _index(keep)
        square = (idx, idx) if isinstance(idx, slice) else np.ix_(idx, idx)
        return Innovation(
            rows=self.rows[idx],
            y=self.y[idx],
            y_hat=self.y_hat[idx],
            S=self.S[square],
            Pxy=self.Pxy[:, idx],
            R=self.R[square],
            H=None if self.H is None else self.H[idx],
            Y=None if self.Y is None else self.Y[:, idx],
        )

    def inflated(self, factor: np.ndarray) -> Innovation:
        """The same innovation with the noise of each row scaled by ``factor`` (>= 1, per row).

        ``R -> F R F`` with ``F = diag(sqrt(factor))`` and ``S`` changed by the same
        amount: what the filter would have predicted with a noisier sensor.
        """
        scale = np.sqrt(np.asarray(factor, dtype=float))
        R = self.R * np.outer(scale, scale)
        return Innovation(
            rows=self.rows, y=self.y, y_hat=self.y_hat, S=self.S + (R - self.R),
            Pxy=self.Pxy, R=R, H=self.H, Y=self.Y,
        )

    def gain(self) -> np.ndarray:
        """Kalman gain ``K = Pxy S^-1`` (solved, not inverted)."""
        return self._solved[:, :-1].T
