"""Noise parameters from a stationary stretch of a recording.

At rest the gyro measures its bias plus white noise, the accelerometer
gravity plus noise, the magnetometer the field plus noise. Over the first
``seconds`` of a recording (the device must not move):

- ``gyro_noise_density`` = per-sample sigma * sqrt(dt) (rad/s/sqrt(Hz)), the
  sigma averaged over the three axes (PROBLEM.md: per-sample sigma =
  density / sqrt(dt));
- ``bias0_x/y/z`` = mean gyro sample (rad/s);
- ``acc_noise_std``, ``mag_noise_std`` = per-sample sigma averaged over the axes.

``gyro_bias_drift`` is not observable in a few seconds and keeps its default.
"""

from __future__ import annotations

import numpy as np

from .recorded import Recording, RecordingError

#: Smallest sigma returned, so that quantised (constant) samples still give valid parameters.
FLOOR = {"gyro": 1e-6, "acc": 1e-4, "mag": 1e-3}
#: m/s^2; a larger accelerometer spread means the device was moving.
MOVING = 0.5


def noise_parameters(recording: Recording, seconds: float) -> dict[str, float]:
    """FMU parameter values estimated from the first ``seconds`` of ``recording``."""
    t = recording.time - recording.time[0]
    rest = (t < seconds) & np.all(np.isfinite(recording.sensors), axis=1)
    if rest.sum() < 10:
        raise RecordingError(f"{recording.name}: fewer than 10 finite samples in the first "
                             f"{seconds:g} s")
    gyro, acc, mag = np.split(recording.sensors[rest], 3, axis=1)
    acc_sigma = acc.std(axis=0, ddof=1).mean()
    if acc_sigma > MOVING:
        raise RecordingError(f"{recording.name}: the accelerometer spread {acc_sigma:.2f} m/s2 "
                             f"over the first {seconds:g} s says the device moved; pick a "
                             "shorter stationary stretch")
    dt = float(np.median(np.diff(recording.time)))
    bias = gyro.mean(axis=0)
    return {
        "gyro_noise_density": max(gyro.std(axis=0, ddof=1).mean(), FLOOR["gyro"]) * np.sqrt(dt),
        "acc_noise_std": max(acc_sigma, FLOOR["acc"]),
        "mag_noise_std": max(mag.std(axis=0, ddof=1).mean(), FLOOR["mag"]),
        **{f"bias0_{axis}": float(b) for axis, b in zip("xyz", bias, strict=True)},
    }
