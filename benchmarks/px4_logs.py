"""Our three filters and VQF against the autopilot's own estimate on PX4 logs (issue 13).

Run from the repository root::

    python -m benchmarks.px4_logs                 # the logs of ../shared/data/px4/
    python -m benchmarks.px4_logs FLIGHT.ulg ...

The CDEKF, CDUKF and CDEnKF run through AttitudeEstimator.fmu with the
project defaults and ``cosim.noise.replay_parameters`` (the field and the
vehicle's acceleration from the data, a real gyro's drift), exactly as
``attitude-fmu replay`` runs them. VQF (``cosim.peers.run_vqf``, the
project's settings) gets the same samples: the magnetometer as [0, 0, 0]
where ``mag_valid`` is false (VQF skips such samples) and one sample period,
the median IMU step (VQF takes no per-sample step, so a hole in the log is
integrated as one period); its output is shifted to our timing
(``peers.align_to_ours``). Everything is scored against ``vehicle_attitude``
after the first ``WARMUP`` s with ``cosim.px4.autopilot_differences`` (each
method's own heading offset removed). Prints a Markdown table.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from cosim import peers
from cosim.fmu import exit_process
from cosim.master import ensure_fmus
from cosim.noise import replay_parameters
from cosim.px4 import autopilot_differences
from cosim.recorded import quaternion_to_euler, read, replay
from estimator import FILTERS

PX4 = Path(__file__).resolve().parents[2] / "shared" / "data" / "px4"
WARMUP = 5.0  # s, as attitude-fmu replay's default --warmup


def differences(path: Path, estimator_fmu: Path) -> dict[str, dict[str, float]]:
    """Method name -> ``autopilot_differences`` on the log at ``path``."""
    recording = read(path)
    scored = recording.scored & (recording.time - recording.time[0] >= WARMUP)
    found = {}
    for number, name in enumerate(FILTERS, start=1):
        estimate = replay(recording, estimator_fmu,
                          {"filter": number, **replay_parameters(recording)}, f"px4_{name}")
        found[name] = autopilot_differences(estimate.x[:, :3], recording.quaternion, scored)
    gyro, acc, mag = np.split(recording.sensors, 3, axis=1)
    mag = np.where(recording.mag_valid[:, None], mag, 0.0)
    vqf = peers.run_vqf(gyro, acc, mag, float(np.median(np.diff(recording.time))))
    euler = quaternion_to_euler(peers.align_to_ours(vqf.quaternion))
    found["vqf"] = autopilot_differences(euler, recording.quaternion, scored)
    return found


def main(argv: list[str]) -> None:
    logs = [Path(a) for a in argv] or sorted(PX4.glob("*.ulg"))
    if not logs:
        raise SystemExit(f"no PX4 logs given and none in {PX4}")
    estimator_fmu, _ = ensure_fmus()
    print(f"Differences to vehicle_attitude after the first {WARMUP:g} s (deg RMS; offset: "
          "ours minus the autopilot's heading, removed before the heading RMS)\n")
    print("| log | method | inclination | heading | heading offset |")
    print("|---|---|---|---|---|")
    for path in logs:
        for method, row in differences(path, estimator_fmu).items():
            print(f"| {path.name} | {method} | {row['inclination']:.3f} | {row['heading']:.3f} "
                  f"| {row['offset']:+.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
    exit_process(0)
