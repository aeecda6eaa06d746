"""Seconds for ``run_batch`` over a whole BROAD trial: compiled core against numpy reference.

The same samples and parameters as ``broad_trials.py`` (issue 10's set) go
through ``run_batch`` (one ``est_estimator_run`` call into the core) and, as
the named baseline in the same run, through ``run_batch(..., reference=True)``
(the numpy ``Estimator``) over the first ``--reference-seconds`` of the trial,
whose per-sample time is scaled to the whole trial. Run from the repository
root: ``python -m benchmarks.bench_batch [--trial 07]``.
"""

from __future__ import annotations

import argparse
import time
import warnings

from benchmarks.broad_trials import BROAD, SENSOR, run
from cosim.recorded import read
from estimator import FILTERS, EstimatorParams


def seconds(params: EstimatorParams, recording, reference: bool = False) -> float:
    """Wall time (s) of one ``run_batch`` over ``recording``."""
    start = time.perf_counter()
    run(params, recording, reference=reference)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trial", default="07", help="the trial's number (file name prefix)")
    parser.add_argument("--reference-seconds", type=float, default=20.0)
    args = parser.parse_args()
    files = sorted(BROAD.glob(f"{args.trial}*.hdf5"))
    if not files:
        print(f"no BROAD trial {args.trial} in {BROAD}")
        return 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # BROAD's own notes on its files
        recording = read(files[0])
    part = recording.slice(0.0, args.reference_seconds)
    n, m = len(recording.time), len(part.time)
    print(f"{files[0].name}: {n} samples; reference over the first {m}, scaled to {n}")
    print(f"{'filter':>6}  {'core s':>7}  {'reference s':>11}  {'speed-up':>8}")
    for name in FILTERS:
        params = EstimatorParams(**{**SENSOR, "filter": name})
        core = seconds(params, recording)
        reference = seconds(params, part, reference=True) * n / m
        print(f"{name:>6}  {core:7.2f}  {reference:11.1f}  {reference / core:8.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
