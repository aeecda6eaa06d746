"""Accuracy and consistency on the plant missions: the figures of issue 10's plant targets.

``python -m benchmarks.plant_missions [--filters ekf,ukf,enkf] [--seeds 20] [--set NAME=VALUE]
[--mag-lost-after SECONDS]``
simulates scenarios 1-3 (``plant.simulate``, their full durations, seeds
0..N-1) and runs the library (``run_batch``, the FMU's own code) on each with
the defaults. Printed per filter and scenario, scored after the first 5 s:
the attitude RMSE (the angle of the rotation between estimate and truth,
deg, root of the mean over runs of each run's mean square), the
run-averaged NEES of the six states, and the fraction of Euler angle errors
inside their reported 3 sigma (and the lowest run's, per angle).
``--mag-lost-after`` marks the magnetometer invalid from that time on.
"""

from __future__ import annotations

import argparse
import ast

import numpy as np

from estimator import EstimatorParams, run_batch
from estimator.metrics import attitude_error_angle, nees, state_error
from plant import SCENARIOS, PlantConfig, simulate

SCORED_AFTER = 5.0  # s


def score(params: EstimatorParams, record, mag_lost_after: float | None = None
          ) -> tuple[float, float, float, np.ndarray]:
    """One run's mean square attitude error (deg^2), mean NEES(6), fraction inside 3 sigma,
    and that fraction per Euler angle."""
    mag_valid = None if mag_lost_after is None else record.time < mag_lost_after
    result = run_batch(params, record.time, record.gyro, record.acc, record.mag,
                       mag_valid=mag_valid, keep_covariance=True)
    m = record.time > SCORED_AFTER
    angle = np.degrees(attitude_error_angle(result.x[m], record.euler[m]))
    error = state_error(result.x[m], np.hstack([record.euler[m], record.bias[m]]))
    inside = np.abs(error[:, :3]) <= 3.0 * result.std[m, :3]
    return (float(np.mean(angle**2)), float(np.mean(nees(error, result.P[m]))),
            float(np.mean(inside)), np.mean(inside, axis=0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--filters", default="ekf,ukf,enkf")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override one parameter for every run (Python literal)")
    parser.add_argument("--mag-lost-after", type=float, metavar="SECONDS",
                        help="no magnetometer from this time on")
    args = parser.parse_args()
    changes = {name: ast.literal_eval(value)
               for name, _, value in (item.partition("=") for item in args.set)}
    records = {(s, k): simulate(PlantConfig(scenario=s, seed=k), SCENARIOS[s].duration)
               for s in (1, 2, 3) for k in range(args.seeds)}
    for name in args.filters.split(","):
        for s in (1, 2, 3):
            runs = [score(EstimatorParams(filter=name, seed=k, **changes), records[(s, k)],
                          args.mag_lost_after) for k in range(args.seeds)]
            square, nees, inside = np.mean([run[:3] for run in runs], axis=0)
            lowest = np.min([run[3] for run in runs], axis=0)
            print(f"{name:5s} scenario {s}: RMSE {np.sqrt(square):.3f} deg, NEES(6) {nees:.1f}, "
                  f"{100 * inside:.1f} % inside 3 sigma (lowest run's phi / theta / psi: "
                  f"{' / '.join(f'{100 * v:.1f}' for v in lowest)} %)", flush=True)


if __name__ == "__main__":
    main()
