r"""Rest detection and the zero-rate pseudo-measurement it gives the gyro bias.

At rest the gyro measures its bias: ``gyro = beta + w_gy`` (``PROBLEM.md`` (2)
with ``omega = 0``), a direct measurement of three states that the
accelerometer and magnetometer see only through slow attitude drift (and the
bias about the vertical not at all from the accelerometer).

Rest is detected as in VQF (Laidig & Seel 2023): both the gyro and the
accelerometer stay within ``rest_gyro_threshold`` and ``rest_acc_threshold``
of their own low-passed values (``LOWPASS_TIME``), and the low-passed rate
within ``rest_gyro_threshold`` of the bias estimate (VQF's ``biasClip``), for
``rest_time`` seconds without a break. A slow steady rotation passes the first
two tests; the third stops it. (Allowing three sigma of the bias there made a
5.7 deg/s yaw at the start, with ``std_bias0`` = 2.9 deg/s, count as rest and
turn into bias.)
Then the sample updates the bias with

.. math:: y = \mathrm{gyro},\quad h(x) = \beta,\quad
          R = \left(\frac{q_{gy}^2}{dt} + \frac{2\tau}{dt}\,\sigma_r^2\right) I_3

where ``sigma_r`` = ``rest_rate_std`` is the rate a detected rest may still
hide (a hand, a table, a vehicle on the ground), correlated over ``tau`` =
``LOWPASS_TIME``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base import AttitudeFilter
from ..measurements import ZeroRate
from ..params import EstimatorParams
from ..records import array_field
from ..status import Status
from .averaging import lowpass_step, white_equivalent

LOWPASS_TIME = 0.5
"""s; low-pass of the gyro and accelerometer before the rest test (VQF: restFilterTau)."""


@dataclass
class RestState:
    """What the rest detector remembers between samples."""

    started: bool = False
    gyro_stages: np.ndarray = array_field(2, 3)
    acc_stages: np.ndarray = array_field(2, 3)
    still_time: float = 0.0
    """s, how long the body has looked still without a break."""


class RestDetector:
    """Detects rest and builds the zero-rate measurement.

    Parameters
    ----------
    params : estimator parameters (the ``rest_*`` ones and ``gyro_noise_density``).
    """

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self.state = RestState()

    def measurement(self, gyro: np.ndarray, acc: np.ndarray | None, dt: float,
                    estimate: AttitudeFilter) -> tuple[ZeroRate | None, Status]:
        """The zero-rate measurement of the gyro sample at rest, or None.

        ``acc`` is None when the accelerometer sample is unusable: rest cannot
        be confirmed then.
        """
        p, s = self.params, self.state
        if not p.rest_detection:
            return None, Status(0)
        if acc is None:
            s.still_time = 0.0
            return None, Status(0)
        if not s.started:
            s.gyro_stages[:] = gyro
            s.acc_stages[:] = acc
            s.started = True
        gyro_lp = lowpass_step(s.gyro_stages, gyro, LOWPASS_TIME, dt)
        acc_lp = lowpass_step(s.acc_stages, acc, LOWPASS_TIME, dt)
        still = (float(np.sum((gyro - gyro_lp) ** 2)) < p.rest_gyro_threshold**2
                 and float(np.sum((acc - acc_lp) ** 2)) < p.rest_acc_threshold**2
                 and float(np.max(np.abs(gyro_lp - estimate.mean[3:]))) < p.rest_gyro_threshold)
        s.still_time = s.still_time + dt if still else 0.0
        if s.still_time < p.rest_time:
            return None, Status(0)
        variance = (p.gyro_noise_density**2 / dt
                    + white_equivalent(LOWPASS_TIME, dt) * p.rest_rate_std**2)
        return ZeroRate(y=np.asarray(gyro, dtype=float), R=variance * np.eye(3)), Status.REST
