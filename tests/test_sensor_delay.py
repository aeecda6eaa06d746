"""Late samples: ``sensor_delay`` carries the output over the sensor's latency.

The data: the tests' truth generator (``tests/truth.py``) on a 1 ms grid with
fast hand-held-like rotations (up to 490 deg/s), its sensors read at 200 Hz
but ``DELAY`` = 3 ms late, as a real IMU delivers them (averaging over the
sample interval and its digital low-pass). Without the compensation the
reported attitude lags the truth by about ``|omega| DELAY``. Measured after
5 s (ekf / ukf / enkf): ``sensor_delay`` 0 gives 1.07 / 1.07 / 1.07 deg RMS
with 72 / 72 / 70 % of the angle errors inside 3 sigma; 3 ms gives 0.12 /
0.12 / 0.14 deg and 100 %; the default 2 ms, 0.37 deg and 99 %.
"""

from __future__ import annotations

import numpy as np
import pytest
from truth import generate

from estimator import EstimatorParams, run_batch
from estimator.metrics import attitude_error_angle, euler_error

GRID = 1e-3  # s, the truth's grid
STEP = 5  # grid points per sample: 200 Hz
DELAY = 3  # grid points: 3 ms


def fast_rate(t: np.ndarray) -> np.ndarray:
    """Rotations about all axes at 1.1-1.7 Hz, up to about 8 rad/s."""
    return np.stack([6.0 * np.sin(2 * np.pi * 1.3 * t), 4.0 * np.sin(2 * np.pi * 1.7 * t + 1.0),
                     5.0 * np.sin(2 * np.pi * 1.1 * t + 2.0)], -1)


@pytest.fixture(scope="module")
def late():
    """Sample times, true state there, and the sensor samples taken DELAY earlier."""
    truth = generate(3, duration=30.0, dt=GRID, rate=fast_rate, fine=2, bias0=(0.0, 0.0, 0.0))
    idx = np.arange(DELAY, len(truth.time), STEP)
    return (truth.time[idx], truth.state[idx], truth.gyro[idx - DELAY], truth.acc[idx - DELAY],
            truth.mag[idx - DELAY])


@pytest.mark.parametrize("filter_name", ["ekf", "ukf", "enkf"])
def test_late_samples_are_compensated_and_covered(late, filter_name):
    time, state, gyro, acc, mag = late
    after = time - time[0] > 5.0
    results = {}
    for delay in (0.0, DELAY * GRID):
        params = EstimatorParams(filter=filter_name, sensor_delay=delay, std_bias0=0.005)
        results[delay] = run_batch(params, time, gyro, acc, mag)
    angle = {d: np.degrees(attitude_error_angle(r.x[after], state[after])) for d, r in
             results.items()}
    rms = {d: float(np.sqrt(np.mean(a**2))) for d, a in angle.items()}
    compensated = results[DELAY * GRID]
    error = euler_error(compensated.x[after, :3], state[after, :3])
    inside = np.mean(np.abs(error) <= 3.0 * compensated.std[after, :3])
    assert rms[0.0] > 0.5, rms  # the data does show the lag
    assert rms[DELAY * GRID] < 0.25 * rms[0.0], rms
    assert inside >= 0.99, inside
