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
