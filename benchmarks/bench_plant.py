"""Wall time of the plant: 60 s of scenario 1 sampled at 100 Hz.

Run from the repository root with ``python -m benchmarks.bench_plant`` (or, with the
package installed, ``python benchmarks/bench_plant.py``); prints the best of a few runs.
"""

from __future__ import annotations

import argparse
import time

from plant import PlantConfig, simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time, s")
    parser.add_argument("--scenario", type=int, default=1, help="scenario number")
    parser.add_argument("--repeat", type=int, default=3, help="runs; the best is reported")
    args = parser.parse_args()
    config = PlantConfig(scenario=args.scenario)
    best = float("inf")
    for _ in range(args.repeat):
        start = time.perf_counter()
        record = simulate(config, args.duration)
        best = min(best, time.perf_counter() - start)
    samples = record.time.size
    print(
        f"scenario {args.scenario}, {args.duration:g} s at {1.0 / config.sample_period:g} Hz: "
        f"{best:.3f} s wall, {samples} samples, {1e6 * best / samples:.1f} us/sample"
    )


if __name__ == "__main__":
    main()
