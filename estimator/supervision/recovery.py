"""Lost-track recovery: re-alignment when both sensors have disagreed with the estimate.

When, for more than ``gate_timeout`` seconds without a break, both the
accelerometer and the magnetometer disagree with the estimate (their NIS above
their gates, or for the magnetometer its dip test failing) while both norms
are plausible (``PLAUSIBLE_ACC``, ``PLAUSIBLE_FIELD``), the estimate itself is
wrong and overconfident: e.g. after a gyro glitch that ``gyro_range`` does
not catch (a saturated sample re-aligns at once, ``online.py``). The gates'
timeout lets the sensors back in with inflated noise, whose correction shrinks
as the innovation grows, so that alone can take long. The attitude is then
re-aligned from the current samples (TRIAD, one-sigma ``std_att0``), the bias
estimate and its covariance kept, and ``Status.REINITIALIZED`` set. One
sensor disagreeing alone (acceleration, magnetic disturbance) never triggers it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import EstimatorParams

PLAUSIBLE_ACC = 0.1
"""Largest relative deviation of |acc| from g for the accelerometer to count."""
PLAUSIBLE_FIELD = 0.1
"""Largest relative deviation of |mag| from the reference norm for the magnetometer to count."""


@dataclass
class RecoveryState:
    """How long both sensors have disagreed with the estimate (s)."""

    lost_time: float = 0.0


class LostTrack:
    """Decides when the estimate has lost track.

    Parameters
    ----------
    params : estimator parameters (``gate_timeout``, ``g``).
    """

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self.state = RecoveryState()

    def lost(self, acc: np.ndarray | None, mag: np.ndarray | None, acc_disagrees: bool,
             mag_disagrees: bool, field_norm: float, dt: float) -> bool:
        """Whether to re-align now.

        ``acc`` / ``mag`` are this step's samples (None: unusable); ``acc_disagrees``
        and ``mag_disagrees`` say whether each one's NIS exceeded its gate (for the
        magnetometer also: whether its dip test failed), before any inflation.
        """
        p, s = self.params, self.state
        if p.gate_timeout <= 0 or acc is None or mag is None:
            s.lost_time = 0.0
            return False
        if not (self.plausible(acc, mag, field_norm) and acc_disagrees and mag_disagrees):
            s.lost_time = 0.0
            return False
        s.lost_time += dt
        if s.lost_time > p.gate_timeout:
            s.lost_time = 0.0
            return True
        return False

    def plausible(self, acc: np.ndarray, mag: np.ndarray, field_norm: float) -> bool:
        """Whether both norms are close enough to ``g`` and ``field_norm`` to align from."""
        return (abs(float(np.linalg.norm(acc)) / self.params.g - 1.0) < PLAUSIBLE_ACC
                and abs(float(np.linalg.norm(mag)) / field_norm - 1.0) < PLAUSIBLE_FIELD)
