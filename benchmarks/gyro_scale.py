"""The gyro's relative rate error against BROAD's optical truth, independent of any filter.

``python benchmarks/gyro_scale.py [--window 10]`` cuts each BROAD trial of
``../shared/data/broad/`` into windows of ``--window`` samples and compares
two rotations over each: the truth's (its quaternions at both ends) and the
gyro's (its samples integrated, less the mean of the first 5 s, a rest). Over
the windows that turn by 3 to 60 deg it fits ``gyro = M truth`` (least
squares, rotation vectors in body axes) and prints ``M - I`` in percent: the
diagonal is the scale error per axis, the symmetric off-diagonal part the
axes' non-orthogonality, the antisymmetric part a rotation between the IMU
and the truth's frame (deg). The truth's own timing and latency errors are
in the comparison too: the median residual says how much of it the fit
leaves unexplained, and the figures say the size of the gyro's error, not
its exact value. This is what ``cosim.noise.REAL_SENSOR``'s
``gyro_scale_error`` cites.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import h5py
import numpy as np
from scipy.spatial.transform import Rotation

BROAD = Path(__file__).resolve().parents[2] / "shared" / "data" / "broad"
REST = 5.0  # s at the start of every trial that the sensor lies still


def rotations(path: Path, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Rotation vectors (rad, body axes) of the truth and of the gyro over each window."""
    with h5py.File(path, "r") as trial:
        gyro, quat = trial["imu_gyr"][:], trial["opt_quat"][:]
        dt = 1.0 / float(trial.attrs["sampling_rate"])
    known = np.all(np.isfinite(quat), axis=1)
    start = np.arange(0, len(gyro) - window, window)
    start = start[known[start] & known[start + window]]
    truth = Rotation.from_quat(quat[:, [1, 2, 3, 0]][np.r_[start, start + window]])
    true = (truth[: len(start)].inv() * truth[len(start):]).as_rotvec()
    rates = gyro - gyro[: int(REST / dt)].mean(axis=0)
    steps = Rotation.from_rotvec(rates * dt)
    measured = np.empty_like(true)
    for k, s in enumerate(start):
        turned = Rotation.identity()
        for step in steps[s : s + window]:
            turned = turned * step
        measured[k] = turned.as_rotvec()
    return true, measured


def fit(true: np.ndarray, measured: np.ndarray) -> tuple[np.ndarray, float, int]:
    """``M - I`` of ``measured = M true`` over the windows turning 3-60 deg, the median
    relative residual, and how many windows there were."""
    angle = np.linalg.norm(true, axis=1)
    used = (angle > np.radians(3.0)) & (angle < np.radians(60.0))
    M = np.linalg.lstsq(true[used], measured[used], rcond=None)[0].T
    residual = measured[used] - true[used] @ M.T
    relative = np.linalg.norm(residual, axis=1) / angle[used]
    return M - np.eye(3), float(np.median(relative)), int(used.sum())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--window", type=int, default=10, help="samples per window")
    args = parser.parse_args()
    files = sorted(BROAD.glob("*.hdf5"))
    if not files:
        print(f"no BROAD trials in {BROAD}")
        return 2
    print("trial  windows  scale x/y/z (%)      non-orthogonality xy/xz/yz (%)  "
          "frame rotation (deg)   median residual (%)")
    for path in files:
        S, residual, count = fit(*rotations(path, args.window))
        symmetric, skew = 0.5 * (S + S.T), 0.5 * (S - S.T)
        scale = " ".join(f"{v:+5.2f}" for v in 100 * np.diag(S))
        axes = " ".join(f"{v:+5.2f}" for v in 100 * symmetric[[0, 0, 1], [1, 2, 2]])
        frame = " ".join(f"{v:+5.2f}" for v in np.degrees(skew[[2, 0, 1], [1, 2, 0]]))
        print(f"{path.name[:2]:>5}  {count:7d}  {scale}    {axes}              {frame}"
              f"    {100 * residual:5.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
