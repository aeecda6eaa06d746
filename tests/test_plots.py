"""The plots: angle lines break where an angle wraps at +-180 deg."""

from __future__ import annotations

import numpy as np

from cosim.plots import break_at_wraps


def test_a_wrapping_angle_breaks_at_each_wrap_instead_of_crossing_the_panel():
    time = np.arange(7.0)
    psi = np.array([170.0, 178.0, -178.0, -170.0, -179.0, 179.0, 175.0])  # wraps twice
    t, y = break_at_wraps(time, psi)
    gaps = np.isnan(y)
    np.testing.assert_array_equal(np.nonzero(gaps)[0], [2, 6])  # after samples 1 and 4
    assert np.all(np.isnan(t[gaps]))
    np.testing.assert_array_equal(y[~gaps], psi)
    np.testing.assert_array_equal(t[~gaps], time)
    # Within each drawn segment no step is a wrap any more.
    for segment in np.split(y, np.nonzero(gaps)[0]):
        assert np.all(np.abs(np.diff(segment[np.isfinite(segment)])) < 180.0)


def test_an_angle_that_does_not_wrap_is_drawn_as_it_is():
    time = np.linspace(0.0, 1.0, 50)
    phi = 170.0 * np.sin(2 * np.pi * time)  # large but continuous
    t, y = break_at_wraps(time, phi)
    np.testing.assert_array_equal(t, time)
    np.testing.assert_array_equal(y, phi)
