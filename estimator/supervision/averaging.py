"""Averages used by the supervision modules: low-pass filters and the white-noise equivalent.

The critically damped second-order low-pass filter is
two first-order stages in cascade, each with the time constant ``tau / 2``:

.. math::  s_1 \\leftarrow s_1 + k (x - s_1), \\quad s_2 \\leftarrow s_2 + k (s_1 - s_2),
    \\quad k = 1 - e^{-2\\,dt/\\tau}

It attenuates like a second-order filter above ``1/tau`` (what the
accelerometer filter needs against the oscillating accelerations of a moving
body), is exact for any step ``dt`` and stays stable when ``tau`` changes from
one step to the next. The state starts at the first sample.
"""

from __future__ import annotations

import math

import numpy as np


def lowpass_step(stages: np.ndarray, x: np.ndarray, tau: float, dt: float) -> np.ndarray:
    """Advance ``stages`` (2 x n, in place) by one sample ``x``; returns ``stages[1]``."""
    k = 1.0 - math.exp(-2.0 * dt / tau) if tau > 0 else 1.0
    stages[0] += k * (x - stages[0])
    stages[1] += k * (stages[0] - stages[1])
    return stages[1]


def average_step(value: float, x: float, tau: float, dt: float) -> float:
    """One step of the exponential average of ``x`` with time constant ``tau`` (s)."""
    return value + (1.0 - math.exp(-dt / tau)) * (x - value) if tau > 0 else x


def white_equivalent(tau: float, dt: float) -> float:
    """Variance factor ``2 tau / dt`` that makes an error correlated over ``tau`` white.

    A process of variance ``sigma^2`` and correlation time ``tau`` has, at low
    frequency, the spectral density ``2 tau sigma^2`` of white noise; sampled
    every ``dt`` that is white noise of variance ``(2 tau / dt) sigma^2`` per
    sample. Never below 1 (an error is at least as large as itself).
    """
    return max(1.0, 2.0 * tau / dt)


def lowpassed_correlation_time(tau: float, tau_lowpass: float) -> float:
    r"""Correlation time (s) of a first-order Markov process after ``lowpass_step``.

    A process of correlation time ``tau`` (autocorrelation ``e^{-|t|/tau}``)
    passed through the low-pass of time constant ``tau_lowpass`` (two stages
    of ``T = tau_lowpass / 2``, unit gain at zero frequency) keeps its
    low-frequency spectral density ``2 tau sigma^2`` but loses variance: the
    output's is ``sigma^2 tau (T + 2 tau) / (2 (T + tau)^2)``. The correlation
    time that gives the same density from the output's variance is therefore

    .. math:: \tau_c = \frac{2 (T + \tau)^2}{T + 2\tau}

    (``tau`` itself without the low-pass, ``tau_lowpass`` for white noise).
    The white-equivalent variance of the filtered signal's error is
    ``white_equivalent(tau_c, dt)`` times its variance.
    """
    T = tau_lowpass / 2.0
    if T + tau <= 0:
        return 0.0
    return 2.0 * (T + tau) ** 2 / (T + 2.0 * tau)
