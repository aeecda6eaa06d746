"""Noise parameters from a recording: its stationary start, and what replay assumes of it.

At rest the gyro measures its bias plus white noise, the accelerometer
gravity plus noise, the magnetometer the field plus noise. Over the first
``seconds`` of a recording (the device must not move), ``noise_parameters``:

- ``gyro_noise_density`` = per-sample sigma * sqrt(dt) (rad/s/sqrt(Hz)), the
  sigma averaged over the three axes (PROBLEM.md: per-sample sigma =
  density / sqrt(dt));
- ``bias0_x/y/z`` = mean gyro sample (rad/s);
- ``acc_noise_std``, ``mag_noise_std`` = per-sample sigma averaged over the axes.

``gyro_bias_drift`` is not observable in a few seconds.

``replay_parameters`` is what ``attitude-fmu replay`` takes from any recording
(moving or not) instead of the FMU's defaults, which describe the simulated
sensor of ``PROBLEM.md``:

- the field from the data (``mag_ref_from_data``);
- ``acc_motion_std``, the vehicle's acceleration (``motion_std``): the FMU's
  default 0 assumes nothing of the vehicle, but the whole recording shows how
  much it accelerates. On BROAD's hand-held trials it lengthens the
  accelerometer low-pass while the bias is still uncertain (trial 30,
  inclination 2.7 -> 1.7 deg, ``docs/accuracy.md``);
- ``gyro_bias_drift``, ``mag_field_error`` and ``gyro_scale_error`` of a real sensor,
  ``REAL_SENSOR``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .recorded import Recording, RecordingError

#: Smallest sigma returned, so that quantised (constant) samples still give valid parameters.
FLOOR = {"gyro": 1e-6, "acc": 1e-4, "mag": 1e-3}
#: m/s^2; a larger accelerometer spread means the device was moving.
MOVING = 0.5
REAL_SENSOR = {"gyro_bias_drift": 1e-4, "mag_field_error": math.radians(1.5),
               "gyro_scale_error": 2e-3}
"""What replay assumes of a real IMU where the FMU's defaults describe the simulated one.

- ``gyro_bias_drift`` (rad/s^2/sqrt(Hz)): ten times the simulated sensor's
  figure (``PROBLEM.md``: 1e-6 rad/s per sample at 100 Hz), because a real
  gyro's bias also follows its temperature. It is the figure issue 10 gives
  BROAD's sensor; PX4's EKF2 assumes 1e-3 (``EKF2_GYR_B_NOISE``). With the
  simulated figure, BROAD trial 27 (a vibrating phone) had only 56 % of its
  roll and pitch errors inside 3 sigma.
- ``mag_field_error`` (rad): the simulated field is exact, a real one is not
  (the magnetometer's calibration residuals, a room's inhomogeneous field).
  Measured with BROAD's optical truth on the slow trials (10, 15, 18), with
  the field norm within 5 % of its rest value: the field's dip in ground
  axes varies by 1.5 deg (standard deviation) more while the sensor moves
  than at rest, and its mean moves by 1.2-1.9 deg.
  (Not the FMU default: on the simulated aggressive mission, where the
  exact field is the best tilt information left, 1.5 deg costs 0.52 -> 3.4
  deg.)
- ``gyro_scale_error`` (1): twice the FMU default's 1e-3. MEMS datasheets
  give sensitivity tolerances near 1 % and cross-axis sensitivities of 1-2 %
  for parts nobody calibrated. Against BROAD's optical truth
  (``benchmarks/gyro_scale.py``: 35 ms windows of rotation), the scale
  errors per axis are 0.04-1.5 %, the axes' non-orthogonality up to 1.7 %,
  with the truth's own timing errors in the comparison. Without the
  magnetometer the heading rests on the gyro alone, and 1e-3 was
  overconfident there: BROAD trial 30 with no field after its first 10 %
  had 45 % of its yaw errors inside 3 sigma (98 % with 2e-3). More costs
  accuracy where the gyro must outweigh a disturbed field (trial 30 with
  its field, 2.1 deg at 2e-3, 2.8 at 3e-3, 3.9 at 5e-3; ``docs/accuracy.md``).
"""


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


def motion_std(recording: Recording) -> float:
    """The vehicle's acceleration along the specific force, one-sample sigma (m/s^2).

    The root mean square, over the valid finite accelerometer samples, of the
    force's norm about its median: an acceleration ``a`` changes the norm by
    its component along the force, ``|g + a| - |g| ~ a . n``, whatever the
    attitude. The median stands for ``g`` (the sensor's scale error
    included). 0 with fewer than two such samples.
    """
    norm = np.linalg.norm(recording.sensors[:, 3:6], axis=1)
    norm = norm[recording.acc_valid & np.isfinite(norm)]
    if len(norm) < 2:
        return 0.0
    return float(np.sqrt(np.mean((norm - np.median(norm)) ** 2)))


def replay_parameters(recording: Recording) -> dict[str, Any]:
    """The FMU parameters ``attitude-fmu replay`` sets from ``recording`` (module docstring)."""
    return {"mag_ref_from_data": True, "acc_motion_std": motion_std(recording), **REAL_SENSOR}
