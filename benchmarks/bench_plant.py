"""Wall time per plant sample (scenario 1, 60 s at 100 Hz): compiled core and numpy reference.

Run from the repository root with ``python -m benchmarks.bench_plant`` (or, with the
package installed, ``python benchmarks/bench_plant.py``). Prints the best of a few
runs of each path in the same process: ``simulate`` on the compiled core (noise
drawn and steps run in blocks), ``Plant.advance`` + ``outputs`` one step at a time
on the compiled core (the FMU's path), and ``simulate`` on the numpy reference,
the baseline.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

from plant import Plant, PlantConfig, compiled, simulate


def _best(run: Callable[[], object], repeat: int) -> float:
    """Shortest wall time of ``repeat`` calls, s."""
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def _step_by_step(config: PlantConfig, steps: int) -> None:
    plant = Plant(config)
    for _ in range(steps):
        plant.advance(config.sample_period)
        plant.outputs()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time, s")
    parser.add_argument("--scenario", type=int, default=1, help="scenario number")
    parser.add_argument("--repeat", type=int, default=3, help="runs; the best is reported")
    args = parser.parse_args()
    config = PlantConfig(scenario=args.scenario)
    samples = simulate(config, args.duration).time.size
    print(f"scenario {args.scenario}, {args.duration:g} s at {1.0 / config.sample_period:g} Hz "
          f"({samples} samples), best of {args.repeat}:")
    baseline = _best(lambda: simulate(config, args.duration, reference=True), args.repeat)
    loaded = compiled.load()
    if loaded.library is None:
        print(f"  compiled core not available: {loaded.reason}")
    else:
        for name, run in (
            ("compiled core, simulate", lambda: simulate(config, args.duration)),
            ("compiled core, advance + outputs per step (the FMU's path)",
             lambda: _step_by_step(config, samples - 1)),
        ):
            wall = _best(run, args.repeat)
            print(f"  {name}: {wall:.3f} s wall, {1e6 * wall / samples:.2f} us/sample, "
                  f"{baseline / wall:.0f}x faster than the baseline")
    print(f"  numpy reference, simulate (baseline): {baseline:.3f} s wall, "
          f"{1e6 * baseline / samples:.1f} us/sample")


if __name__ == "__main__":
    main()
