"""The averages of the supervision modules against simulation."""

import math

import numpy as np
import pytest

from estimator.supervision.averaging import lowpass_step, lowpassed_correlation_time


@pytest.mark.parametrize(("tau", "tau_lowpass"), [(0.25, 1.0), (2.0, 1.0)])
def test_lowpassed_correlation_time_keeps_the_spectral_density(tau, tau_lowpass):
    """A Gauss-Markov process through ``lowpass_step``: variance x 2 tau_c = 2 tau sigma^2.

    400 independent runs of 40 s at 100 Hz (about 14 000 correlation times
    in all); the measured variance of the output is within 3 % of the one
    that ``tau_c`` implies. For the short process the low-pass keeps less
    than a quarter of the variance, so ``tau`` in place of ``tau_c`` would
    make the filtered signal's white-equivalent noise over 4 x too small.
    """
    dt, runs, steps = 0.01, 400, 4000
    rng = np.random.default_rng(3)
    a = math.exp(-dt / tau)
    x = rng.standard_normal(runs)
    stages = np.tile(x, (2, 1))
    out = []
    for _ in range(steps):
        x = a * x + math.sqrt(1.0 - a * a) * rng.standard_normal(runs)
        out.append(lowpass_step(stages, x, tau_lowpass, dt).copy())
    variance = float(np.var(np.array(out)[int(5 * tau_lowpass / dt):]))
    tau_c = lowpassed_correlation_time(tau, tau_lowpass)
    assert variance * tau_c == pytest.approx(tau, rel=0.03)
    if tau < tau_lowpass:
        assert variance < 0.25


def test_lowpassed_correlation_time_limits():
    assert lowpassed_correlation_time(0.3, 0.0) == pytest.approx(0.3)
    assert lowpassed_correlation_time(0.0, 1.0) == pytest.approx(1.0)
    assert lowpassed_correlation_time(0.0, 0.0) == 0.0
