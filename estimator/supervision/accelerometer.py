r"""Accelerometer supervision: the gravity measurement and how far to trust it.

The model of ``PROBLEM.md`` takes the accelerometer for gravity alone. A moving
body adds its acceleration, which the filter would read as tilt. Three things
keep that out, each switched by its parameter:

1. **Low-pass in the gyro-propagated frame** (``acc_lowpass_time``; the idea of
   VQF, Laidig & Seel 2023). The samples are rotated into a frame that follows
   the body by the bias-corrected gyro alone (``frame``: no measurement
   corrections, so the filter's own updates never feed back into it), filtered
   there by a critically damped second-order low-pass, and rotated back into
   the current body axes. Gravity is constant in that frame; the acceleration
   of a body that moves about a place averages out (its integral is a velocity
   change). The filter's memory is shortened while the gyro bias is uncertain
   (``_memory``), so that the frame's drift over it stays below what the
   low-pass averages: the sensor's noise and a prior on the vehicle's
   acceleration (``acc_motion_std``). What drift remains is part of the
   measurement: the frame turns at the bias error, so the filtered direction
   lags by the bias's integral over the samples' ages (``Gravity.lag``,
   tracked through the same low-pass in ``_filtered`` and carried along in
   ``advance``). The filter sees the bias in that lag instead of reading it
   as tilt: on the truth generator at 100 Hz a memory sized with
   ``acc_motion_std`` but without the lag left a standing 0.5 deg error
   (0.04-0.09 deg with it, ``docs/accuracy.md``). The low-pass starts at its
   first sample, and both memories (the low-pass's and the slow mean's
   window) are bounded by the time it has run since its (re)start (``age``):
   the first samples are then averaged instead of the first one being carried
   for a whole memory, a start-up transient the witnesses below read as
   acceleration (3 s after a re-alignment: 0.73 deg error, 0.18 with the
   bound).
2. **Acceleration-aware noise** (``acc_adapt_time``, ``acc_correlation_time``).
   Two witnesses of the acceleration that neither the filter's own corrections
   nor its tilt error can move: the fluctuation of the filtered specific force
   in the gyro-propagated frame about its own slow mean (gravity is constant
   there; the mean's window ``W`` is ``MEAN_TIME``, shortened like the low-pass
   while the gyro bias is uncertain, so that the frame's drift does not read as
   acceleration), and the deviation of its norm from the norm's slow mean
   (vertical acceleration, seen at once). That mean starts at ``g``, follows
   over ``MEAN_TIME`` and is kept through a re-alignment: an accelerometer's
   scale error or the local gravity miss ``g`` by a constant (a PX4 log at
   rest reads 9.62 m/s^2; counted as acceleration for good, those 0.19 m/s^2
   left its inclination 0.56 deg off the autopilot's). (Taking the force to
   the estimated ground axes instead lets a filter converging from a large
   error read its own corrections as acceleration and slow itself down: a
   CDUKF from 20 deg needed minutes.)

   **Across and along the force.** Only an acceleration across the measured
   force turns its direction; one along it (a climb, a thrust change) changes
   the norm alone, which the attitude does not see. So the noise has two parts
   (``n`` the filtered force's direction): ``sigma_perp^2``, the frame
   fluctuation's part across ``n`` per axis, and ``sigma_n^2``, the larger of
   its part along ``n`` and the norm witness. (One isotropic figure, the
   larger of the two witnesses, let every take-off and thrust change distrust
   the tilt: plant scenario 1, 20 seeds, 0.78 deg against 0.26.)

   **Deviation from a short mean.** An acceleration correlated over ``tau_c``
   moves the mean it is measured against: about an exponential mean of window
   ``W`` its deviation keeps the fraction ``W / (W + tau_c)`` of its variance
   (exact for a first-order Markov process), so the fluctuation is divided by
   that. (Without it, plant scenario 3's NEES(6) was 15 in the first 20 s of
   hover in gusts, while the bias was uncertain and ``W`` short.)

   The witnesses see the *filtered* force, whose error is correlated far
   longer than the acceleration itself: an acceleration of correlation time
   ``tau_a`` = ``acc_correlation_time`` has, after the low-pass of memory
   ``T_lp``, the correlation time ``tau_c`` of
   ``averaging.lowpassed_correlation_time`` (``T_lp`` for short
   accelerations, ``tau_a`` for long ones). One filtered sample therefore
   carries far less information than white noise of its size: a process of
   variance ``sigma_a^2`` and correlation time ``tau_c`` has the
   low-frequency spectral density of white noise of variance
   ``(2 tau_c / dt) sigma_a^2`` per sample of period ``dt``
   (``averaging.white_equivalent``), and that is what is added, each witness
   averaged over ``acc_adapt_time``. (With ``tau_a`` in place of ``tau_c``
   the plant's run-averaged NEES(6) was 17 on scenario 1 over 3 seeds, where
   about 6 is honest.)

   .. math:: R = \frac{\sigma_w^2 I_3 + (2\tau_c/dt)\,(\sigma_\perp^2 (I_3 - n n^T)
             + \sigma_n^2\, n n^T)}{g^2}

3. **Tests** before use: the norm test (``acc_norm_tolerance``, off by default)
   and the chi-square gate (``acc_gate``, ``gate.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..base import AttitudeFilter
from ..measurements import Gravity
from ..params import EstimatorParams
from ..records import array_field
from ..status import Status
from .averaging import (
    average_step,
    lowpass_step,
    lowpassed_correlation_time,
    white_equivalent,
)
from .gate import Decision, GateState, chi_square_gate

MEAN_TIME = 10.0
"""s; the longest window of the slow mean about which the force's fluctuation is taken."""

ALONG_RATIO_MAX = 1e6
"""Largest ratio of the noise along the force to that across it. The along part
changes the NIS alone (not the attitude), and beyond this ratio (a sample of
1e12 m/s^2) ``R`` and ``S`` would lose their positive definiteness to rounding."""


@dataclass
class AccelerometerState:
    """What the accelerometer supervision remembers between samples."""

    started: bool = False
    age: float = 0.0
    """Time the low-pass has taken samples since its (re)start (s); it bounds the memories."""
    frame: np.ndarray = field(default_factory=lambda: np.eye(3))
    """Gyro-propagated frame: maps its own axes to current body axes."""
    stages: np.ndarray = array_field(2, 3)
    """Low-pass stages of the specific force in ``frame`` axes (m/s^2)."""
    lag: np.ndarray = array_field(2, 3, 3)
    """Per low-pass stage: the weighted integral, over the samples' ages, of the
    rotations from their time to now (s, body axes; ``Gravity.lag``)."""
    lag_offset: np.ndarray = array_field(2, 3)
    """The same integral of the bias estimates the frame turned with (rad, body axes)."""
    frame_mean: np.ndarray = array_field(3)
    """Slow mean of the filtered specific force, ``frame`` axes (m/s^2)."""
    norm_mean: float = 0.0
    """Slow mean of the filtered specific force's norm (m/s^2), started at ``g``."""
    across_variance: float = 0.0
    """Acceleration variance per axis across the filtered force, ``sigma_perp^2`` (m/s^2)^2."""
    along_variance: float = 0.0
    """Acceleration variance along the filtered force, ``sigma_n^2`` (m/s^2)^2."""
    norm_variance: float = 0.0
    """Average of the squared deviation of the force's norm from its slow mean (m/s^2)^2."""
    gate: GateState = field(default_factory=GateState)


class AccelerometerSupervisor:
    """Builds the gravity measurement of each sample and gates it.

    Parameters
    ----------
    params : estimator parameters (the ``acc_*`` ones and ``gate_timeout``).
    """

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self.state = AccelerometerState(norm_mean=params.g)

    def measurement(self, acc: np.ndarray, dt: float, estimate: AttitudeFilter
                    ) -> tuple[Gravity | None, Status]:
        """The gravity measurement of the sample ``acc`` (m/s^2, body axes), or None.

        ``dt`` is the step (s) the sample stands for; ``estimate`` the filter
        before this sample's update.
        """
        p = self.params
        if 0 < p.acc_norm_tolerance < abs(float(np.linalg.norm(acc)) - p.g):
            return None, Status.ACC_REJECTED | Status.ACC_NORM
        first = not self.state.started
        self.state.age += dt
        memory = self._memory(p.acc_lowpass_time, dt, estimate.covariance)
        force = self._filtered(acc, dt, memory)
        noise = p.acc_noise_std**2
        R = noise * np.eye(3)
        if p.acc_adapt_time > 0:
            correlation_time = lowpassed_correlation_time(p.acc_correlation_time, memory)
            across, along, n = self._acceleration_variance(force, dt, estimate, first,
                                                           correlation_time)
            factor = white_equivalent(correlation_time, dt)
            across_R = noise + factor * across
            along_R = noise + min(factor * along, ALONG_RATIO_MAX * across_R)
            R = across_R * np.eye(3) + (along_R - across_R) * np.outer(n, n)
        return Gravity(y=force / p.g, R=R / p.g**2,
                       lag=self.state.lag[1].copy(),
                       lag_offset=self.state.lag_offset[1].copy()), Status(0)

    def _filtered(self, acc: np.ndarray, dt: float, memory: float) -> np.ndarray:
        """The specific force low-passed over ``memory`` (s) in the gyro-propagated frame.

        Returned in body axes; ``memory`` 0 returns ``acc`` itself. The lag
        stages go through the same low-pass, the new sample with age zero (with
        ``memory`` 0 the low-pass keeps only that sample: no lag).
        """
        s = self.state
        in_frame = s.frame.T @ acc
        if not s.started:
            s.stages[:] = in_frame
            s.started = True
        lowpass_step(s.lag, np.zeros((3, 3)), memory, dt)
        lowpass_step(s.lag_offset, np.zeros(3), memory, dt)
        if memory <= 0:
            return acc
        return s.frame @ lowpass_step(s.stages, in_frame, memory, dt)

    def _memory(self, tau: float, dt: float, P: np.ndarray) -> float:
        r"""A memory in the gyro-propagated frame (s): ``tau``, shorter while the bias is uncertain.

        Never longer than the low-pass's ``age``. The frame drifts at the bias
        error, so over a memory ``T`` the filtered
        direction lags by about ``sigma_b T`` (``sigma_b``: the largest bias
        one-sigma, rad/s), while what the low-pass averages, one-sample noise of
        sigma ``sigma``, comes down to ``(sigma / g) sqrt(dt / T)``. The memory is
        the longest ``T`` for which the lag stays below that:
        ``T = ((sigma / g) sqrt(dt) / sigma_b)^(2/3)``.

        ``sigma^2`` is the sensor's ``acc_noise_std^2`` plus ``acc_motion_std^2``,
        a prior on the vehicle's acceleration, which the low-pass is there to
        average out: with the sensor's noise alone (a datasheet's 0.05 m/s^2) the
        memory stays a fraction of a second for as long as the bias is uncertain,
        whatever the vehicle does. The prior defaults to 0 because a longer
        memory pulls a tilt error back more slowly (after a re-alignment, from a
        large initial error); 0.5 m/s^2 suits BROAD's hand-held motions
        (``docs/accuracy.md``). It is a fixed figure, not the witnesses'
        acceleration: a memory that grows with the acceleration it sees lets the
        frame's lag into the bias (plant hover in wind, NEES(6) 387 to 581).
        """
        p = self.params
        tau = min(tau, self.state.age)
        bias_std = math.sqrt(max(P[3, 3], P[4, 4], P[5, 5]))
        if bias_std <= 0:
            return tau
        sigma = math.sqrt(p.acc_noise_std**2 + p.acc_motion_std**2)
        return min(tau, (sigma / p.g * math.sqrt(dt) / bias_std) ** (2.0 / 3.0))

    def _acceleration_variance(self, force: np.ndarray, dt: float, estimate: AttitudeFilter,
                               first: bool, correlation_time: float
                               ) -> tuple[float, float, np.ndarray]:
        """Update the witnesses' averages; return ``sigma_perp^2``, ``sigma_n^2`` and ``n``.

        ``force`` is the filtered specific force (m/s^2, body axes) and
        ``correlation_time`` its error's, ``tau_c`` (s); the variances are in
        (m/s^2)^2, ``n`` is the force's direction in body axes (zero for a zero
        force). See the module docstring for the witnesses.
        """
        s, p = self.state, self.params
        in_frame = s.frame.T @ force
        if first:
            s.frame_mean[:] = in_frame
        window = self._memory(MEAN_TIME, dt, estimate.covariance)
        s.frame_mean += (1.0 - math.exp(-dt / window)) * (in_frame - s.frame_mean)
        deviation = (in_frame - s.frame_mean) * math.sqrt(1.0 + correlation_time / window)
        norm = float(np.linalg.norm(force))
        direction = in_frame / norm if norm > 0 else np.zeros(3)
        # Products summed in order, as the C sums them; the cross product, not
        # |d|^2 - along, which rounds below zero.
        along = float(np.sum(deviation * direction)) ** 2
        across_part = np.cross(deviation, direction)
        across = float(np.sum(across_part * across_part)) / 2.0
        s.norm_mean = average_step(s.norm_mean, norm, MEAN_TIME, dt)  # no frame drift here
        norm_deviation = (norm - s.norm_mean) ** 2
        s.across_variance = average_step(s.across_variance, across, p.acc_adapt_time, dt)
        s.along_variance = average_step(s.along_variance, max(along, norm_deviation),
                                        p.acc_adapt_time, dt)
        s.norm_variance = average_step(s.norm_variance, norm_deviation, p.acc_adapt_time, dt)
        return s.across_variance, s.along_variance, force / norm if norm > 0 else np.zeros(3)

    def direction_variance(self) -> float:
        """What the vehicle's acceleration turns the filtered force by (rad^2 per axis).

        ``sigma_perp^2 / g^2``, the across witness (0 with ``acc_adapt_time`` 0).
        """
        return self.state.across_variance / self.params.g**2

    def disagrees(self, acc: np.ndarray, estimate: AttitudeFilter) -> bool:
        """Whether the raw sample's direction is off the estimate by more than ``acc_gate``.

        The lost-track test (``recovery.py``) needs the raw sample: the low-passed
        one follows a wrong attitude for a while after a gyro glitch, because the
        gyro-propagated frame took the same wrong rotation. For the same reason
        the fluctuation witness is no measure here (a glitch makes it large and
        the test blind): the NIS uses ``sigma_w^2`` plus the norm witness alone.
        """
        p = self.params
        if p.acc_gate <= 0:
            return False
        variance = p.acc_noise_std**2 + self.state.norm_variance
        measurement = Gravity(y=np.asarray(acc, dtype=float) / float(np.linalg.norm(acc)),
                              R=variance / p.g**2 * np.eye(3))
        y_hat, H = measurement.h_and_H(estimate.mean)
        S = H @ estimate.covariance @ H.T + measurement.R
        nu = measurement.y - y_hat
        return float(nu @ np.linalg.solve(S, nu)) > p.acc_gate

    def gate(self, nis: float, dt: float) -> Decision:
        """The chi-square gate on the accelerometer's NIS."""
        p = self.params
        return chi_square_gate(self.state.gate, nis, p.acc_gate, p.gate_timeout, dt,
                               Status.ACC_GATED)

    def restart(self) -> None:
        """Forget the filtered history (after a re-alignment: it described a wrong attitude)."""
        self.state = AccelerometerState(norm_mean=self.state.norm_mean, gate=self.state.gate)

    def advance(self, rotation: np.ndarray, bias: np.ndarray, dt: float) -> None:
        """Carry the frame and the lag along the step's body rotation ``E`` (``D -> E D``).

        ``bias`` (rad/s) is the estimate the frame turned with over the step of
        ``dt`` (s): every sample's age grows by ``dt``.
        """
        s = self.state
        s.frame = rotation @ s.frame
        s.lag = rotation @ s.lag + dt * np.eye(3)
        s.lag_offset = s.lag_offset @ rotation.T + dt * np.asarray(bias, dtype=float)

