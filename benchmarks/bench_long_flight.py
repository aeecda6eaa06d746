"""Long flight: one hour at 100 Hz through ``Estimator.step``, per filter.

Data: the plant (``plant.simulate``), scenario 3 by default (take-off, hover in
strong gusts, landing, then hovering at the landing point in the same gusts
for the rest of the run), simulated once before the filters run. Each filter
then steps through it exactly as the FMU does (``Estimator.step``), keeping
only the state estimate and the extreme eigenvalues of ``P`` of every step,
not the covariances.

Reported per filter:

- attitude RMSE (total error angle, ``metrics.attitude_error_angle``) and
  roll / pitch / yaw RMSE over the first window after the warm-up
  (``--warmup`` s, then ``--window`` s, default 10 min) and over the last
  window of the run: an estimator that degrades over a long flight shows it
  there;
- the smallest and largest eigenvalue of ``P`` over the run after the
  warm-up (positive and bounded);
- peak RSS (``resource.getrusage``) after the first window and at the end,
  and the current RSS (``/proc/self/statm``) at the same two points: the peak
  is set by the plant run before the filter starts, so a leak shows in the
  current figure;
- microseconds per step.

Run from the repository root, one filter per process so that the RSS figures
are the filter's own::

    python benchmarks/bench_long_flight.py --filter ekf            # an hour
    python benchmarks/bench_long_flight.py --filter enkf --duration 1200
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np

from estimator import Estimator, EstimatorParams
from estimator.metrics import attitude_error_angle, euler_error, rmse
from plant.config import PlantConfig
from plant.simulator import simulate


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far, MB (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def current_rss_mb() -> float:
    """Resident set size now, MB (``/proc/self/statm``; the peak is set by the plant run)."""
    with open("/proc/self/statm") as handle:
        pages = int(handle.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def run(filter_name: str, record, warmup: float, window: float) -> dict:
    """Step one filter through ``record``; figures of the two windows and of ``P``."""
    t = record.time
    dt = np.diff(t)
    n = len(t)
    # filled now, so that their pages count in the RSS before the run, not during it
    x = np.full((n, 6), np.nan)
    eig_min = np.full(n, np.nan)
    eig_max = np.full(n, np.nan)
    estimator = Estimator(EstimatorParams(filter=filter_name))
    out = estimator.initialize(record.acc[0], record.mag[0])
    x[0] = out.x
    eig_min[0], eig_max[0] = np.linalg.eigvalsh(out.P)[[0, -1]]
    first_end = warmup + window
    rss_first = None
    start = time.perf_counter()
    for k in range(n - 1):
        out = estimator.step(record.gyro[k], record.acc[k], record.mag[k], dt[k])
        x[k + 1] = out.x
        eig_min[k + 1], eig_max[k + 1] = np.linalg.eigvalsh(out.P)[[0, -1]]
        if rss_first is None and t[k + 1] >= first_end:
            rss_first = peak_rss_mb(), current_rss_mb()
    elapsed = time.perf_counter() - start
    rss_end = peak_rss_mb(), current_rss_mb()

    def figures(mask: np.ndarray) -> dict:
        total = np.degrees(attitude_error_angle(x[mask], record.euler[mask]))
        axes = np.degrees(rmse(euler_error(x[mask], record.euler[mask])))
        return {"rmse_deg": float(rmse(total)), "roll": float(axes[0]),
                "pitch": float(axes[1]), "yaw": float(axes[2]), "max_deg": float(total.max())}

    first = (t >= warmup) & (t < first_end)
    last = t >= t[-1] - window
    settled = t >= warmup
    return {
        "filter": filter_name,
        "duration_s": float(t[-1]),
        "steps": n - 1,
        "us_per_step": 1e6 * elapsed / (n - 1),
        "first": figures(first),
        "last": figures(last),
        "eig_min": float(eig_min[settled].min()),
        "eig_max": float(eig_max[settled].max()),
        "finite": bool(np.all(np.isfinite(x)) and np.all(np.isfinite(eig_max))),
        "rss_first_mb": (rss_first or rss_end)[0],
        "rss_end_mb": rss_end[0],
        "rss_now_first_mb": (rss_first or rss_end)[1],
        "rss_now_end_mb": rss_end[1],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--filter", action="append", choices=("ekf", "ukf", "enkf"),
                        help="filter to run (repeatable; default ekf)")
    parser.add_argument("--duration", type=float, default=3600.0, help="s (default 3600)")
    parser.add_argument("--scenario", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--warmup", type=float, default=60.0, help="s before the first window")
    parser.add_argument("--window", type=float, default=600.0, help="s per window (default 600)")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    window = min(args.window, (args.duration - args.warmup) / 2.0)
    if window <= 0:
        parser.error("--duration must exceed --warmup")

    start = time.perf_counter()
    record = simulate(PlantConfig(scenario=args.scenario, seed=args.seed), args.duration)
    print(f"plant: scenario {args.scenario}, {args.duration:.0f} s, {len(record.time)} samples "
          f"in {time.perf_counter() - start:.0f} s; windows of {window:.0f} s after "
          f"{args.warmup:.0f} s warm-up; RSS {peak_rss_mb():.0f} MB after the plant")
    results = []
    header = (f"{'filter':6} {'us/step':>8} {'RMSE first':>10} {'RMSE last':>10} "
              f"{'r/p/y first':>17} {'r/p/y last':>17} {'eig min':>9} {'eig max':>9} "
              f"{'RSS first':>9} {'RSS end':>8} {'now first':>9} {'now end':>8}")
    for name in args.filter or ["ekf"]:
        r = run(name, record, args.warmup, window)
        results.append(r)
        f, la = r["first"], r["last"]
        if len(results) == 1:
            print(header)
        print(f"{name:6} {r['us_per_step']:8.0f} {f['rmse_deg']:10.3f} {la['rmse_deg']:10.3f} "
              f"{f['roll']:5.2f}/{f['pitch']:5.2f}/{f['yaw']:5.2f} "
              f"{la['roll']:5.2f}/{la['pitch']:5.2f}/{la['yaw']:5.2f} "
              f"{r['eig_min']:9.2e} {r['eig_max']:9.2e} {r['rss_first_mb']:8.1f}M "
              f"{r['rss_end_mb']:7.1f}M {r['rss_now_first_mb']:8.1f}M {r['rss_now_end_mb']:7.1f}M"
              + ("" if r["finite"] else "  NON-FINITE"), flush=True)
    print("RMSE in deg (total attitude error angle; roll/pitch/yaw from the Euler errors); "
          "eig of P after the warm-up (rad^2, (rad/s)^2); RSS = peak resident set size "
          "(getrusage; set by the plant run), now = current RSS after the first window / at the "
          "end")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"args": vars(args), "results": results}, handle, indent=2)


if __name__ == "__main__":
    main()
