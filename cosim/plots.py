"""PNG plots of a co-simulation or replay (matplotlib, no display needed).

- ``euler.png``: true and estimated Euler angles;
- ``errors.png``: estimation errors with the filter's +-3 sigma band, one
  column per filter (side by side when several run);
- ``bias.png``: true and estimated gyro bias;
- ``nis.png``: NIS of each update with the 95 % band of chi-square(6) (both
  sensors updating; fewer rows updating give smaller values).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.stats import chi2  # noqa: E402

from estimator.metrics import state_error  # noqa: E402

ANGLES = ("phi", "theta", "psi")


def plot_all(time: np.ndarray, estimates: dict, truth: np.ndarray | None, folder: Path,
             prefix: str = "") -> list[Path]:
    """Write the plots for ``estimates`` (filter name -> object with x, std, nis).

    ``truth`` is the (N, 6) true state (rad, rad/s), or (N, 3) angles only,
    or None (recorded data without truth: estimates and NIS only).
    """
    folder.mkdir(parents=True, exist_ok=True)
    paths = [_euler(time, estimates, truth, folder / f"{prefix}euler.png")]
    if truth is not None:
        paths.append(_errors(time, estimates, truth, folder / f"{prefix}errors.png"))
    paths.append(_bias(time, estimates, truth, folder / f"{prefix}bias.png"))
    paths.append(_nis(time, estimates, folder / f"{prefix}nis.png"))
    return paths


def _save(figure, path: Path) -> Path:
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _true_and_estimated(time, estimates, truth, first: int, labels, title, path) -> Path:
    """Three stacked panels: columns ``first .. first + 2`` of the truth and of each ``x``."""
    figure, axes = plt.subplots(3, 1, sharex=True, figsize=(10, 7))
    for i, (ax, label) in enumerate(zip(axes, labels, strict=True)):
        if truth is not None and truth.shape[1] > first + i:
            ax.plot(time, np.degrees(truth[:, first + i]), "k", lw=1.5, label="true")
        for name, estimate in estimates.items():
            ax.plot(time, np.degrees(estimate.x[:, first + i]), lw=0.9, label=name)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", ncol=4)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time [s]")
    return _save(figure, path)


def _euler(time, estimates, truth, path) -> Path:
    return _true_and_estimated(time, estimates, truth, 0, [f"{a} [deg]" for a in ANGLES],
                               "Euler angles 1-2-3: true and estimated", path)


def _bias(time, estimates, truth, path) -> Path:
    return _true_and_estimated(time, estimates, truth, 3,
                               [f"bias_{a} [deg/s]" for a in "xyz"],
                               "Gyro bias: true and estimated", path)


def _errors(time, estimates, truth, path) -> Path:
    columns = len(estimates)
    figure, axes = plt.subplots(3, columns, sharex=True, sharey="row",
                                figsize=(4 + 3.5 * columns, 7), squeeze=False)
    for j, (name, estimate) in enumerate(estimates.items()):
        error = np.degrees(state_error(estimate.x[:, :3], truth[:, :3]))
        bound = 3 * np.degrees(estimate.std[:, :3])
        for i, angle in enumerate(ANGLES):
            ax = axes[i, j]
            ax.fill_between(time, -bound[:, i], bound[:, i], color="C0", alpha=0.2,
                            label="+-3 sigma")
            ax.plot(time, error[:, i], "C3", lw=0.8, label="error")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"{angle} error [deg]")
        axes[0, j].set_title(name)
        axes[-1, j].set_xlabel("time [s]")
    axes[0, 0].legend(loc="upper right")
    # The first seconds (alignment, wrong initial bias) would dwarf the rest.
    settled = time >= min(5.0, time[-1] / 2)
    for i in range(3):
        errors = [np.abs(np.degrees(state_error(e.x[settled, :3], truth[settled, :3])))[:, i]
                  for e in estimates.values()]
        bounds = [3 * np.degrees(e.std[settled, i]) for e in estimates.values()]
        top = np.nanpercentile(np.concatenate(errors + bounds), 99.5) * 1.3
        if np.isfinite(top) and top > 0:
            axes[i, 0].set_ylim(-top, top)
    return _save(figure, path)


def _nis(time, estimates, path) -> Path:
    figure, ax = plt.subplots(figsize=(10, 4))
    lo, hi = chi2.ppf([0.025, 0.975], 6)
    ax.axhspan(lo, hi, color="0.85", label="95 % band, chi-square(6)")
    for name, estimate in estimates.items():
        ax.plot(time, estimate.nis, lw=0.6, label=name)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("NIS")
    ax.set_title("Normalised innovation squared of each update")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", ncol=4)
    return _save(figure, path)
