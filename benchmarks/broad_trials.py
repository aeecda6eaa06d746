"""Our filters against VQF on the BROAD trials of ``../shared/data/broad/``, with issue 10's set.

``python benchmarks/broad_trials.py [--filters ekf,ukf,enkf] [--ablation]`` runs
the library (the FMU's own code, ``run_batch``) on every trial with the sensor's
figures as parameters and every other parameter at its default, and VQF
(``vqf.VQF`` with its defaults, its output unshifted as the issue measured it)
on the same samples. Prints BROAD's total / inclination / heading RMSE (deg)
per trial, the ratio to VQF, and the fraction of roll and pitch errors inside
their reported 3 sigma. ``--ablation`` repeats the CDEKF with each supervision
mechanism off in turn; ``--replay-defaults`` runs with what ``attitude-fmu
replay FILE`` uses instead (every default but ``cosim.noise.replay_parameters``:
the field and the vehicle's acceleration from the data, a real gyro's drift);
``--set NAME=VALUE`` (repeatable) changes one parameter of every run;
``--mag-lost-after FRACTION`` takes the magnetometer away (ours and VQF's) after
that fraction of each trial, ``--decimate K`` runs at a K-th of the rate and
``--gyro-offset X,Y,Z`` adds a turn-on bias (rad/s): other sensors than
BROAD's, from the same trials. The yaw's fraction inside 3 sigma is printed
too, in brackets.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import sys
from pathlib import Path

import numpy as np

from cosim.noise import replay_parameters
from cosim.recorded import broad_errors, quaternion_to_euler, read
from estimator import EstimatorParams, run_batch
from estimator.metrics import euler_error

BROAD = Path(__file__).resolve().parents[2] / "shared" / "data" / "broad"
#: Issue 10's parameter set: the sensor's figures; everything else at its default.
SENSOR = dict(gyro_noise_density=1.03e-4, gyro_bias_drift=1e-4, acc_noise_std=0.5,
              mag_noise_std=2.0, std_att0=0.05, std_bias0=0.01, bias0=(0.0, 0.0, 0.0),
              init_from_data=True, mag_ref_from_data=True, g=9.81)
ABLATION = {
    "acc low-pass off": {"acc_lowpass_time": 0.0},
    "acc adaptive noise off": {"acc_adapt_time": 0.0},
    "mag field error off": {"mag_field_error": 0.0, "mag_correlation_time": 0.0},
    "mag disturbance test off": {"mag_dip_tolerance": 0.0, "mag_norm_tolerance": 0.0},
    "gates off": {"acc_gate": 0.0, "mag_gate": 0.0},
    "gyro scale error off": {"gyro_scale_error": 0.0},
    "rest detection off": {"rest_detection": False},
    "sensor delay off": {"sensor_delay": 0.0},
}


def run(params: EstimatorParams, recording, reference: bool = False):
    """``run_batch`` (the FMU's own code) over one recording; ``reference``: the numpy one."""
    s = recording.sensors
    return run_batch(params, recording.time, s[:, :3], s[:, 3:6], s[:, 6:],
                     recording.acc_valid, recording.mag_valid, reference=reference)


def score(params: EstimatorParams, recording) -> tuple[dict[str, float], float, float]:
    """BROAD's errors of one run and the fractions of roll/pitch and of yaw errors inside
    3 sigma (the yaw's include the truth's own heading offset: trial 27's 7 deg)."""
    result = run(params, recording)
    errors = broad_errors(result.x[:, :3], recording.quaternion, recording.scored)
    good = recording.scored & np.all(np.isfinite(recording.quaternion), axis=1)
    error = euler_error(result.x[good, :3], quaternion_to_euler(recording.quaternion[good]))
    inside = np.abs(error) <= 3.0 * result.std[good][:, :3]
    return errors, float(np.mean(inside[:, :2])), float(np.mean(inside[:, 2]))


def decimated(recording, every: int):
    """``recording`` at ``1 / every`` of its rate: the gyro averaged over each ``every``
    samples (as a sensor's output filter would), the other samples taken as they are."""
    n = len(recording.time) // every * every
    gyro = recording.sensors[:n, :3].reshape(-1, every, 3).mean(axis=1)
    return dataclasses.replace(
        recording, time=recording.time[:n:every],
        sensors=np.hstack([gyro, recording.sensors[:n:every, 3:]]),
        acc_valid=recording.acc_valid[:n:every], mag_valid=recording.mag_valid[:n:every],
        quaternion=recording.quaternion[:n:every], scored=recording.scored[:n:every])


def with_gyro_offset(recording, offset: np.ndarray):
    """``recording`` with ``offset`` (rad/s) added to every gyro sample: a turn-on bias."""
    sensors = recording.sensors.copy()
    sensors[:, :3] += offset
    return dataclasses.replace(recording, sensors=sensors)


def without_magnetometer(recording, after: float):
    """``recording`` with no magnetometer from the fraction ``after`` of its samples on.

    Those samples are invalid for ours and zero for VQF (which skips a zero field).
    """
    cut = int(after * len(recording.time))
    sensors, valid = recording.sensors.copy(), recording.mag_valid.copy()
    sensors[cut:, 6:] = 0.0
    valid[cut:] = False
    return dataclasses.replace(recording, sensors=sensors, mag_valid=valid)


def vqf_euler(recording) -> np.ndarray:
    """VQF 9D's Euler angles (rad) with its defaults, its output unshifted."""
    from vqf import VQF

    s = np.ascontiguousarray(recording.sensors, dtype=float)
    dt = float(np.median(np.diff(recording.time)))
    quat = VQF(dt).updateBatch(s[:, :3].copy(), s[:, 3:6].copy(), s[:, 6:].copy())["quat9D"]
    return quaternion_to_euler(quat)


def vqf_total(recording) -> float:
    """VQF's BROAD total RMSE (deg) on one recording."""
    return broad_errors(vqf_euler(recording), recording.quaternion, recording.scored)["total"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--filters", default="ekf,ukf,enkf")
    parser.add_argument("--ablation", action="store_true")
    parser.add_argument("--replay-defaults", action="store_true")
    parser.add_argument("--mag-lost-after", type=float, metavar="FRACTION",
                        help="no magnetometer after this fraction of each trial")
    parser.add_argument("--decimate", type=int, default=1, metavar="K",
                        help="every K-th sample, the gyro averaged over the K")
    parser.add_argument("--gyro-offset", metavar="X,Y,Z",
                        help="rad/s added to every gyro sample")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override one parameter for every run (Python literal)")
    args = parser.parse_args()
    changed = {name: ast.literal_eval(value)
               for name, _, value in (item.partition("=") for item in args.set)}
    files = sorted(BROAD.glob("*.hdf5"))
    if not files:
        print(f"no BROAD trials in {BROAD}")
        return 2
    recordings = [read(f) for f in files]
    if args.decimate > 1:
        recordings = [decimated(r, args.decimate) for r in recordings]
    if args.gyro_offset is not None:
        offset = np.array([float(v) for v in args.gyro_offset.split(",")])
        recordings = [with_gyro_offset(r, offset) for r in recordings]
    if args.mag_lost_after is not None:
        recordings = [without_magnetometer(r, args.mag_lost_after) for r in recordings]
    bases = [{**(replay_parameters(r) if args.replay_defaults else SENSOR), **changed}
             for r in recordings]
    vqf = [vqf_total(r) for r in recordings]
    runs = {name: {"filter": name} for name in args.filters.split(",")}
    if args.ablation:
        runs.update({f"ekf, {label}": {"filter": "ekf", **changes}
                     for label, changes in ABLATION.items()})
    print(f"VQF: {' '.join(f'{v:.2f}' for v in vqf)}  mean {np.mean(vqf):.2f} deg")
    for label, changes in runs.items():
        totals, ratios = [], []
        for f, recording, v, base in zip(files, recordings, vqf, bases, strict=True):
            errors, inside, heading_inside = score(EstimatorParams(**{**base, **changes}),
                                                   recording)
            totals.append(errors["total"])
            ratios.append(errors["total"] / v)
            print(f"{label:32s} {f.name[:2]}  total {errors['total']:5.2f}  inclination "
                  f"{errors['inclination']:5.2f}  heading {errors['heading']:5.2f}  x VQF "
                  f"{ratios[-1]:4.2f}  in 3 sigma {inside:.3f} (yaw {heading_inside:.3f})",
                  flush=True)
        print(f"{label:32s} mean {np.mean(totals):.2f} deg (VQF {np.mean(vqf):.2f}), worst "
              f"{max(ratios):.2f} x VQF", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
