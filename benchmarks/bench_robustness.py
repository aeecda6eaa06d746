"""Accuracy and consistency with and without the sensor supervision of ``EstimatorParams``.

Part 1: Euler RMSE (deg, after a 5 s warm-up), run-averaged NEES(6) and the
fraction of angle errors inside 3 sigma of each filter on plant scenarios 1
(square), 2 (aggressive) and 3 (hover in wind), over several seeds, with the
default parameters ("default"), with every test and adaptation off
(``supervision_disabled()``, "off") and with the heading-only magnetometer
update ("heading").
Part 2: a magnetic disturbance on data of the tests' truth generator: for 10 s
the field is 50% stronger, or rotated 30 deg about the vertical or about east;
heading error during and after it, and the largest total attitude error.

Run from the repository root: ``python -m benchmarks.bench_robustness`` (the
truth generator is imported from ``tests/``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from estimator import FILTERS, EstimatorParams, run_batch
from estimator.metrics import attitude_error_angle, euler_error
from estimator.model import D
from estimator.rotations import so3_exp
from estimator.variables import CHI2_999_1DOF
from plant import PlantConfig, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from truth import MAG_REF, generate  # noqa: E402

WARM_UP = 5.0


def settings(filter_name: str) -> dict[str, EstimatorParams]:
    default = EstimatorParams(filter=filter_name)
    return {"off": default.supervision_disabled(), "default": default,
            "heading": default.replace(mag_heading_only=True, mag_gate=CHI2_999_1DOF)}


def plant_table(filters: list[str], seeds: int, duration: float) -> None:
    print(f"Euler RMSE (deg) after {WARM_UP:g} s, {seeds} seeds x {duration:g} s, plant scenarios")
    print(f"{'filter':6} {'scen':>4} {'setting':>7} {'phi':>7} {'theta':>7} {'psi':>7} "
          f"{'total':>7} {'NEES':>7} {'in 3sd':>7} {'acc rej':>7} {'mag rej':>7}")
    records = {
        (s, k): simulate(PlantConfig(scenario=s, seed=k), duration)
        for s in (1, 2, 3) for k in range(seeds)
    }
    for name in filters:
        for scenario in (1, 2, 3):
            for label, params in settings(name).items():
                sq, nees, inside, acc_rej, mag_rej = [], [], [], [], []
                for k in range(seeds):
                    rec = records[scenario, k]
                    res = run_batch(params.replace(seed=k), rec.time, rec.gyro, rec.acc, rec.mag)
                    late = rec.time > WARM_UP
                    err = euler_error(res.x, rec.euler)[late]
                    full = np.hstack([err, res.x[late, 3:] - rec.bias[late]])
                    sq.append(np.mean(np.degrees(err) ** 2, axis=0))
                    nees.append(np.mean(np.sum((full / res.std[late]) ** 2, axis=1)))
                    inside.append(np.mean(np.abs(err) <= 3.0 * res.std[late, :3]))
                    acc_rej.append(np.mean(res.status & 1 > 0))
                    mag_rej.append(np.mean(res.status & 2 > 0))
                rms = np.sqrt(np.mean(sq, axis=0))
                print(f"{name:6} {scenario:>4} {label:>7} {rms[0]:7.3f} {rms[1]:7.3f} "
                      f"{rms[2]:7.3f} {np.sqrt(np.sum(rms**2)):7.3f} {np.mean(nees):7.1f} "
                      f"{np.mean(inside):7.3f} {np.mean(acc_rej):7.2f} {np.mean(mag_rej):7.2f}",
                      flush=True)
    print()


def disturbed(seed: int, kind: str, start: float = 10.0, length: float = 10.0):
    truth = generate(seed, duration=40.0)
    field = MAG_REF.copy()
    if kind == "norm x1.5":
        field = 1.5 * field
    elif kind == "rot 30 vert":
        field = so3_exp(np.radians(30.0) * np.array([0.0, 0.0, 1.0])) @ field
    elif kind == "rot 30 east":
        field = so3_exp(np.radians(30.0) * np.array([1.0, 0.0, 0.0])) @ field
    window = (truth.time >= start) & (truth.time < start + length)
    mag = truth.mag.copy()
    mag[window] += D(truth.euler[window]) @ (field - MAG_REF)
    return truth, mag, window, truth.time >= start + length


def magnetic_table(filters: list[str], seeds: int) -> None:
    print(f"Magnetic disturbance 10-20 s (truth generator, {seeds} seeds x 40 s): "
          "heading = psi error (deg)")
    print(f"{'filter':6} {'disturbance':>12} {'setting':>9} {'max|psi| in':>11} "
          f"{'max|psi| after':>14} {'rms psi after':>13} {'max att err':>11} {'mag rej in':>10}")
    for name in filters:
        variants = settings(name)
        for kind in ("norm x1.5", "rot 30 vert", "rot 30 east"):
            for label, params in variants.items():
                during, after, rms_after, att, rej = [], [], [], [], []
                for seed in range(seeds):
                    truth, mag, window, later = disturbed(seed, kind)
                    res = run_batch(params, truth.time, truth.gyro, truth.acc, mag)
                    psi = np.degrees(np.abs(euler_error(res.x, truth.euler)[:, 2]))
                    during.append(psi[window].max())
                    after.append(psi[later].max())
                    rms_after.append(np.sqrt(np.mean(psi[later] ** 2)))
                    angle = np.degrees(attitude_error_angle(res.x, truth.euler))
                    att.append(angle[truth.time >= 10.0].max())
                    rej.append(np.mean(res.status[window] & 2 > 0))
                print(f"{name:6} {kind:>12} {label:>9} {max(during):11.3f} {max(after):14.3f} "
                      f"{np.sqrt(np.mean(np.square(rms_after))):13.3f} {max(att):11.3f} "
                      f"{np.mean(rej):10.2f}")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--filters", default=",".join(FILTERS), help="comma-separated")
    parser.add_argument("--seeds", type=int, default=5, help="plant seeds per scenario")
    parser.add_argument("--duration", type=float, default=50.0, help="plant run length, s")
    parser.add_argument("--mag-seeds", type=int, default=3, help="seeds of the disturbance case")
    parser.add_argument("--skip-plant", action="store_true", help="only the disturbance case")
    args = parser.parse_args()
    filters = args.filters.split(",")
    if not args.skip_plant:
        plant_table(filters, args.seeds, args.duration)
    magnetic_table(filters, args.mag_seeds)


if __name__ == "__main__":
    main()
