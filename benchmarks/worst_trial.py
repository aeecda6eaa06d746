"""One BROAD trial's attitude errors before and after issue 10's real-recordings work.

``python benchmarks/worst_trial.py [--trial 18] [--before 5696025] [--out docs/]``

"Before" is the estimator at git revision ``--before`` (default 5696025, main
before issue 10): that revision is checked out in a temporary ``git worktree``
(removed afterwards) and run in a subprocess that imports that tree's
``estimator`` and ``cosim.recorded``. "After" is this working tree, run in this
process. Both run ``run_batch`` (the FMU's own code, the default filter) with
issue 10's parameter set (``SENSOR`` of ``benchmarks/broad_trials.py``);
VQF 9D with its defaults runs on the same samples for reference.

Writes ``<out>/worst_trial_<NN>.png``: the roll, pitch and heading (psi) errors
(deg) against time, with each estimator's +-3 sigma band, and VQF's errors; the
title gives each one's BROAD total RMSE over the trial's ``movement`` samples,
which are also printed. The trials are in ``../shared/data/broad`` beside the
repository; ``--trial NN`` picks the file ``NN_*.hdf5`` (default 18).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from cosim.recorded import broad_errors, read
from estimator import EstimatorParams
from estimator.metrics import euler_error

sys.path.insert(0, str(Path(__file__).resolve().parent))
from broad_trials import SENSOR, run, vqf_euler  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BROAD = ROOT.parent / "shared" / "data" / "broad"

#: Run in the old revision's worktree: argv = tree, trial file, output .npz, parameters (JSON).
BEFORE = """
import json, os, sys
import numpy as np
tree, trial, out, params = sys.argv[1:5]
sys.path.insert(0, tree)
from estimator import EstimatorParams, run_batch
from cosim.recorded import read
mixed = [m.__file__ for name, m in list(sys.modules.items())  # the editable install's finder
         if name.split(".")[0] in ("estimator", "cosim")  # supplies what the old tree lacks
         and not os.path.realpath(m.__file__).startswith(os.path.realpath(tree))]
assert not mixed, f"modules from outside the old tree: {mixed}"
params = {k: tuple(v) if isinstance(v, list) else v for k, v in json.loads(params).items()}
r = read(trial)
s = r.sensors
result = run_batch(EstimatorParams(**params), r.time, s[:, :3], s[:, 3:6], s[:, 6:],
                   r.acc_valid, r.mag_valid)
np.savez(out, x=result.x, std=result.std)
"""


def before(revision: str, trial: Path) -> tuple[np.ndarray, np.ndarray]:
    """(x, std) of the estimator at ``revision`` on ``trial``, from a temporary worktree."""
    with tempfile.TemporaryDirectory(prefix="worst_trial_") as scratch:
        tree, out = Path(scratch) / "tree", Path(scratch) / "before.npz"
        git = ["git", "-C", str(ROOT), "worktree"]
        subprocess.run([*git, "add", "--detach", str(tree), revision], check=True,
                       capture_output=True, text=True)
        try:
            run = subprocess.run([sys.executable, "-c", BEFORE, str(tree), str(trial), str(out),
                                  json.dumps(SENSOR)], cwd=tree, capture_output=True, text=True,
                                 env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
            if run.returncode:
                raise RuntimeError(f"the run at {revision} failed:\n{run.stderr}")
            with np.load(out) as data:
                return data["x"], data["std"]
        finally:
            subprocess.run([*git, "remove", "--force", str(tree)], capture_output=True)
            subprocess.run([*git, "prune"], capture_output=True)


def after(recording) -> tuple[np.ndarray, np.ndarray]:
    """(x, std) of this working tree's estimator."""
    result = run(EstimatorParams(**SENSOR), recording)
    return result.x, result.std


def plot(recording, runs: dict[str, tuple], path: Path) -> None:
    """Roll, pitch, heading errors of every run; ``runs[label] = (euler, std or None, total)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, truth = recording.time, recording.true_euler
    colours = dict(zip(runs, ("tab:red", "tab:blue", "0.3"), strict=False))
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(11, 8))
    for k, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "heading (psi)"), strict=True)):
        for label, (euler, std, _) in runs.items():
            error = np.degrees(euler_error(euler, truth)[:, k])
            ax.plot(t, error, color=colours[label], lw=0.7, label=label)
            if std is not None:
                band = 3.0 * np.degrees(std[:, k])
                ax.fill_between(t, -band, band, color=colours[label], alpha=0.15, lw=0,
                                label=f"{label} +-3 sigma")
        ax.set_ylabel(f"{name} error (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=5, fontsize=8, loc="upper left")
    axes[-1].set_xlabel("time (s)")
    totals = ", ".join(f"{label} {total:.2f}" for label, (_, _, total) in runs.items())
    fig.suptitle(f"{recording.name}\nBROAD total RMSE (movement samples): {totals} deg",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trial", type=int, default=18, help="NN of the file NN_*.hdf5")
    parser.add_argument("--before", default="5696025", help="git revision of 'before'")
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    args = parser.parse_args()
    files = sorted(BROAD.glob(f"{args.trial:02d}_*.hdf5")) if BROAD.is_dir() else []
    if not files:
        print(f"no BROAD trial {args.trial} (*.hdf5) in {BROAD}", file=sys.stderr)
        return 2
    recording = read(files[0])
    runs = {}
    for label, (euler, std) in ((f"before ({args.before})", before(args.before, files[0])),
                                ("after (working tree)", after(recording)),
                                ("VQF", (vqf_euler(recording), None))):
        euler = euler[:, :3]
        total = broad_errors(euler, recording.quaternion, recording.scored)["total"]
        runs[label] = (euler, std, total)
        print(f"{label:24s} BROAD total RMSE {total:.2f} deg", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"worst_trial_{files[0].name[:2]}.png"
    plot(recording, runs, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
