"""An independent, simple truth generator for the estimator tests (not the plant).

The attitude is integrated with scipy's ``Rotation`` (body-to-ground, so
``D = R.as_matrix().T``) on a fine grid from a smooth body-rate profile; the
sensors follow ``PROBLEM.md`` (2)-(5) with ``dv/dt = 0``: gyro = rate + bias +
white noise of the given density, bias a random walk, acc = g D e3 + noise,
mag = D m_g + noise. True Euler angles come from scipy's intrinsic "XYZ".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

G = 9.81
MAG_REF = np.array([0.0, 20.0, -45.0])


@dataclass(frozen=True)
class Truth:
    time: np.ndarray  # (N,)
    euler: np.ndarray  # (N, 3) rad
    bias: np.ndarray  # (N, 3) rad/s
    gyro: np.ndarray  # (N, 3) rad/s
    acc: np.ndarray  # (N, 3) m/s^2
    mag: np.ndarray  # (N, 3) uT

    @property
    def state(self) -> np.ndarray:
        return np.hstack([self.euler, self.bias])


def default_rate(t: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """A smooth body-rate profile (rad/s) exercising all three axes."""
    return scale * np.stack(
        [0.3 * np.sin(0.5 * t), 0.25 * np.sin(0.7 * t + 1.0), 0.4 * np.sin(0.3 * t + 2.0)], -1
    )


def generate(
    seed: int,
    duration: float = 30.0,
    dt: float = 0.01,
    *,
    rate=default_rate,
    euler0=(0.1, -0.05, 0.3),
    bias0=(0.02, -0.01, 0.03),
    gyro_noise_density: float = 1e-4,
    gyro_bias_drift: float = 1e-5,
    acc_noise_std: float = 0.05,
    mag_noise_std: float = 0.5,
    noise: bool = True,
    fine: int = 10,
) -> Truth:
    """Samples every ``dt`` s over ``duration``; the truth takes ``fine`` substeps per sample."""
    rng = np.random.default_rng(seed)
    n = int(round(duration / dt)) + 1
    time = np.arange(n) * dt
    rot = Rotation.from_euler("XYZ", euler0)
    bias = np.array(bias0, dtype=float)
    rotations, biases = [], []
    for k in range(n):
        rotations.append(rot)
        biases.append(bias.copy())
        for j in range(fine):
            t_mid = time[k] + (j + 0.5) * dt / fine
            rot = rot * Rotation.from_rotvec(rate(t_mid) * dt / fine)
        if noise:
            bias = bias + gyro_bias_drift * np.sqrt(dt) * rng.standard_normal(3)
    R = Rotation.concatenate(rotations)
    D = np.transpose(R.as_matrix(), (0, 2, 1))
    bias = np.array(biases)
    s = 1.0 if noise else 0.0
    gyro = rate(time) + bias + s * gyro_noise_density / np.sqrt(dt) * rng.standard_normal((n, 3))
    acc = G * D[:, :, 2] + s * acc_noise_std * rng.standard_normal((n, 3))
    mag = D @ MAG_REF + s * mag_noise_std * rng.standard_normal((n, 3))
    return Truth(time, R.as_euler("XYZ"), bias, gyro, acc, mag)
