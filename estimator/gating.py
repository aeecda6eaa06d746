"""Sensor tests before each measurement update: gates, norm and dip checks, adaptive noise.

The model takes the accelerometer for gravity alone, with a noise of
``acc_noise_std``, so any real acceleration would be read as tilt with full
confidence, and a disturbed magnetometer as heading (and tilt). Each test
below has a parameter of ``EstimatorParams`` and can be switched off with 0:

- accelerometer: a sample whose norm is further than ``acc_norm_tolerance``
  from ``g`` is skipped; every other sample has its noise raised by the
  innovations' recent excess power (``acc_adapt_time``); then its NIS
  (3 rows) is compared with ``acc_gate`` and the sample skipped above it. The
  gate also catches a multicopter's accelerations at ``|acc| = g`` (thrust
  along the body axis);
- magnetometer: skipped if its norm is off ``|m_g|`` by more than the fraction
  ``mag_norm_tolerance``, if its angle to the estimated vertical is off that of
  ``m_g`` by more than ``mag_dip_tolerance`` (plus three sigma of the estimated
  tilt), or if its NIS exceeds ``mag_gate``;
- a skipped sample sets ``Status.ACC_REJECTED`` / ``MAG_REJECTED``. A chi-square
  gate alone can lock a sensor out for ever once the estimate is wrong by more
  than the gate; so after ``gate_timeout`` seconds of uninterrupted chi-square
  rejections a sensor's samples are used again with their noise inflated by
  ``NIS / gate`` (a correction of bounded size, which shrinks as the
  innovation grows), until one passes the gate by itself.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import AttitudeFilter
from .innovation import ACC_ROWS, Innovation
from .model import D
from .params import EstimatorParams


def inflate(innovation: Innovation, factor: np.ndarray) -> Innovation:
    """``innovation`` with the noise of each row scaled by ``factor`` (unchanged when all 1)."""
    return innovation if np.all(factor == 1.0) else innovation.inflated(factor)


class SensorGates:
    """The tests of ``gating.py`` with what they remember between samples.

    Parameters
    ----------
    params : the estimator parameters (the gate settings are read from them).
    """

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self.gated_time = {"acc": 0.0, "mag": 0.0}
        """s, how long each sensor has been gated out without a break."""
        self.acc_excess = 0.0
        """Averaged innovation power beyond the prediction, accelerometer rows, ``R``'s units."""

    def acc_plausible(self, acc: np.ndarray) -> bool:
        """Norm test of an accelerometer sample (m/s^2) against ``g``."""
        p = self.params
        return p.acc_norm_tolerance <= 0 or abs(float(np.linalg.norm(acc)) - p.g) <= \
            p.acc_norm_tolerance

    def acc_noise_factor(self, innovation: Innovation, dt: float) -> float:
        """Accelerometer noise inflation ``1 + v / r`` from the innovations' excess power.

        ``v`` (in ``R``'s units) is an exponential average, time constant
        ``acc_adapt_time``, of ``|nu|^2 / 3 - trace(S) / 3`` over the accelerometer
        rows: the variance the innovations show beyond what the filter predicts,
        i.e. of the non-gravitational acceleration (covariance matching, Mehra 1972).
        """
        nu, S, R = innovation.block(ACC_ROWS)
        excess = float(nu @ nu - np.trace(S)) / len(nu)
        weight = min(1.0, dt / self.params.acc_adapt_time)
        self.acc_excess += weight * (excess - self.acc_excess)
        return 1.0 + max(0.0, self.acc_excess) / float(R[0, 0])

    def mag_norm_plausible(self, mag: np.ndarray, m_norm: float) -> bool:
        """Norm test of a magnetometer sample against ``|m_g|`` = ``m_norm``."""
        tolerance = self.params.mag_norm_tolerance
        return tolerance <= 0 or abs(float(np.linalg.norm(mag)) / m_norm - 1.0) <= tolerance

    def mag_plausible(self, mag: np.ndarray, estimate: AttitudeFilter) -> bool:
        """Norm and dip tests of a magnetometer sample against ``m_g`` and the estimated tilt."""
        p, model = self.params, estimate.model
        norm = float(np.linalg.norm(mag))
        if not self.mag_norm_plausible(mag, model.m_norm):
            return False
        if p.mag_dip_tolerance > 0:
            up = D(estimate.mean[:3])[:, 2]  # estimated vertical, body axes
            angle = math.acos(max(-1.0, min(1.0, float(mag @ up) / norm)))
            reference = math.acos(max(-1.0, min(1.0, float(model.n[2]))))
            # The estimated vertical is itself uncertain: widen by 3 sigma of the tilt,
            # or an estimate that starts (or goes) wrong would reject the field for ever.
            P = estimate.covariance
            tolerance = p.mag_dip_tolerance + 3.0 * math.sqrt(P[0, 0] + P[1, 1])
            if abs(angle - reference) > tolerance:
                return False
        return True

    def test(self, sensor: str, nis: float, gate: float, dt: float) -> tuple[bool, float]:
        """Chi-square test of one sensor's NIS: (use it?, noise inflation factor >= 1)."""
        if gate <= 0 or nis <= gate:
            self.gated_time[sensor] = 0.0
            return True, 1.0
        if self.gated_time[sensor] >= self.params.gate_timeout:
            return True, nis / gate
        self.gated_time[sensor] += dt
        return False, 1.0

    def get_state(self) -> dict[str, Any]:
        """What the gates remember (JSON-serialisable)."""
        return {"gated_time": dict(self.gated_time), "acc_excess": self.acc_excess}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what ``get_state`` returned."""
        self.gated_time = {key: float(value) for key, value in state["gated_time"].items()}
        self.acc_excess = float(state["acc_excess"])
