"""Supervision mechanisms on data built to trigger them, asserting the error and its sigma.

Data from the tests' truth generator with a non-gravitational acceleration or
a disturbed field added over a window, or a long rest; the plain filter
(``supervision_disabled()``) runs on the same data to show that each bound
fails without the mechanism.
"""

import json
from types import SimpleNamespace

import numpy as np
import pytest
from truth import MAG_REF, generate

from estimator import FILTERS, Estimator, EstimatorParams, ParameterError, Status, run_batch
from estimator.metrics import attitude_error_angle, euler_error
from estimator.model import D
from estimator.rotations import so3_exp
from estimator.supervision.accelerometer import AccelerometerSupervisor
from estimator.supervision.magnetometer import MagnetometerSupervisor

START, LENGTH, DURATION = 4.0, 3.0, 12.0


def window(truth):
    return (truth.time >= START) & (truth.time < START + LENGTH)


def accelerating(seed=1, accel=(3.0, -1.5, 2.0)):
    """Truth data with a horizontal acceleration (m/s^2, ground) during the window."""
    truth = generate(seed, duration=DURATION)
    acc = truth.acc.copy()
    inside = window(truth)
    acc[inside] += D(truth.euler[inside]) @ np.asarray(accel)  # acc = D (dv/dt - g_g)
    return truth, acc


def disturbed_field(seed=2, rotation_deg=30.0):
    """Truth data with the field rotated about east during the window."""
    truth = generate(seed, duration=DURATION)
    field = so3_exp(np.radians(rotation_deg) * np.array([1.0, 0.0, 0.0])) @ MAG_REF
    mag = truth.mag.copy()
    inside = window(truth)
    mag[inside] += D(truth.euler[inside]) @ (field - MAG_REF)
    return truth, mag


def max_error_deg(result, truth):
    return np.degrees(attitude_error_angle(result.x, truth.euler))[truth.time > 2.0].max()


def inside_3_sigma(result, truth):
    """Fraction of the Euler-angle errors after 2 s inside their reported 3 sigma."""
    late = truth.time > 2.0
    error = euler_error(result.x[late, :3], truth.euler[late])
    return np.mean(np.abs(error) <= 3.0 * result.std[late, :3])


@pytest.mark.parametrize("filter_name", FILTERS)
def test_sustained_acceleration_is_kept_out_of_the_tilt(filter_name):
    """3.9 m/s^2 for 3 s: within 1.5 deg and inside 3 sigma; the plain filter over 10 deg."""
    truth, acc = accelerating()
    params = EstimatorParams(filter=filter_name)
    result = run_batch(params, truth.time, truth.gyro, acc, truth.mag)
    plain = run_batch(params.supervision_disabled(), truth.time, truth.gyro, acc, truth.mag)
    assert max_error_deg(result, truth) < 1.5
    assert inside_3_sigma(result, truth) > 0.99
    assert max_error_deg(plain, truth) > 10.0


def test_lag_of_the_filtered_force_is_predicted():
    """A body turning at 0.5 rad/s about z, the frame turned with a bias error: ``h`` has the lag.

    Over 10 s at 100 Hz with a 3 s memory the filtered direction lags the true
    one by about 0.05 (unit vector); ``Gravity.h`` at the true state (true
    attitude, true bias) predicts the filtered sample to within a tenth of that.
    """
    params = EstimatorParams(acc_lowpass_time=3.0)
    supervisor = AccelerometerSupervisor(params)
    bias, estimated_bias = np.array([0.01, -0.02, 0.0]), np.zeros(3)
    rate, dt = np.array([0.0, 0.0, 0.5]), 0.01
    estimate = SimpleNamespace(mean=np.zeros(6), covariance=1e-10 * np.eye(6))
    attitude = np.zeros(3)
    for _ in range(1000):
        measurement, _ = supervisor.measurement(D(attitude)[:, 2] * params.g, dt, estimate)
        supervisor.advance(so3_exp(-(rate + bias - estimated_bias) * dt), estimated_bias, dt)
        attitude = attitude + rate * dt
    attitude = attitude - rate * dt  # the attitude of the last sample
    truth = D(attitude)[:, 2]
    lag = np.linalg.norm(measurement.y - truth)
    predicted = measurement.h(np.concatenate([attitude, bias])[None])[0]
    assert lag > 0.03
    assert np.linalg.norm(measurement.y - predicted) < 0.1 * lag


@pytest.mark.parametrize("filter_name", FILTERS)
def test_magnet_approach_is_flagged_and_kept_out(filter_name):
    """Field turned 30 deg for 3 s: flagged, within 1 deg, inside 3 sigma; plain over 3 deg."""
    truth, mag = disturbed_field()
    params = EstimatorParams(filter=filter_name)
    result = run_batch(params, truth.time, truth.gyro, truth.acc, mag)
    plain = run_batch(params.supervision_disabled(), truth.time, truth.gyro, truth.acc, mag)
    inside = window(truth)
    assert ((result.status & Status.MAG_DISTURBED) > 0)[inside].mean() > 0.5
    assert not np.any(result.status[truth.time < START] & Status.MAG_DISTURBED)
    assert max_error_deg(result, truth) < 1.0
    assert inside_3_sigma(result, truth) > 0.99
    assert max_error_deg(plain, truth) > 3.0


def bent_field(seed=2, bend_deg=8.0):
    """Noisy-accelerometer truth data (0.5 m/s^2) with the field's dip bent from 5 to 25 s.

    The field turns about east by ``bend_deg``: its norm stays and its dip
    moves by less than ``mag_dip_tolerance``, so the disturbance test passes it.
    """
    truth = generate(seed, duration=30.0, acc_noise_std=0.5, mag_noise_std=0.5)
    field = so3_exp(np.radians(bend_deg) * np.array([1.0, 0.0, 0.0])) @ MAG_REF
    mag = truth.mag.copy()
    inside = (truth.time >= 5.0) & (truth.time < 25.0)
    mag[inside] += D(truth.euler[inside]) @ (field - MAG_REF)
    return truth, mag


def max_tilt_error_deg(result, truth):
    """Largest angle after 2 s between the true and the estimated gravity direction."""
    late = truth.time > 2.0
    true_up, up = D(truth.euler[late])[:, :, 2], D(result.x[late, :3])[:, :, 2]
    return np.degrees(np.arccos(np.clip(np.sum(true_up * up, axis=1), -1.0, 1.0))).max()


@pytest.mark.parametrize("filter_name", FILTERS)
def test_bent_dip_is_kept_out_of_the_tilt(filter_name, monkeypatch):
    """Dip bent 8 deg for 20 s: tilt within 2 deg and inside 3 sigma; 10 deg without the witness.

    Measured: 1.64 / 1.67 / 1.73 deg largest tilt error (CDEKF / CDUKF /
    CDEnKF), 100 % inside 3 sigma; with the dip witness patched out (numpy
    reference), 10.5 deg and 40 %.
    """
    truth, mag = bent_field()
    params = EstimatorParams(filter=filter_name, acc_noise_std=0.5)
    result = run_batch(params, truth.time, truth.gyro, truth.acc, mag)
    assert max_tilt_error_deg(result, truth) < 2.0
    assert inside_3_sigma(result, truth) > 0.99
    if filter_name == "ekf":
        monkeypatch.setattr(MagnetometerSupervisor, "_dip_error_variance",
                            lambda self, direction, gravity, variance, dt: 0.0)
        without = run_batch(params, truth.time, truth.gyro, truth.acc, mag, reference=True)
        assert max_tilt_error_deg(without, truth) > 5.0


@pytest.mark.parametrize("filter_name", FILTERS)
def test_rest_gives_the_bias(filter_name):
    """30 s at rest with a 0.5 deg/s bias: detected, and the zero-rate update halves the error.

    Measured (seed 3): 0.009 deg/s at 10 s with rest detection, 0.022 without.
    """
    truth = generate(3, duration=30.0, rate=lambda t: np.zeros(np.shape(t) + (3,)),
                     bias0=tuple(np.radians([0.5, -0.3, 0.4])))
    params = EstimatorParams(filter=filter_name)
    results = {on: run_batch(params.replace(rest_detection=on), truth.time, truth.gyro,
                             truth.acc, truth.mag) for on in (True, False)}
    late = truth.time > 10.0
    at_10 = np.searchsorted(truth.time, 10.0)
    error = {on: np.degrees(np.abs(r.x[:, 3:] - truth.bias)) for on, r in results.items()}
    assert np.mean(results[True].status[late] & Status.REST > 0) > 0.99
    assert not np.any(results[False].status & Status.REST)
    assert error[True][at_10].max() < 0.015 < error[False][at_10].max()
    bias_error = results[True].x[late, 3:] - truth.bias[late]
    assert np.all(np.abs(bias_error) <= 3.0 * results[True].std[late, 3:])


def test_chi_square_lock_out_is_broken_by_the_timeout():
    """An overconfident estimate 5 deg off: the timeout brings the magnetometer back sooner.

    With the white magnetometer noise only (no field error term, which the
    defaults add and which keeps a 6 deg innovation inside the gate). Without
    the timeout the magnetometer stays gated 80 % of 3-5 s [measured; 95 % before
    the accelerometer's noise took the filtered force's correlation time, which
    lets its samples in sooner and so pulls the tilt part of the way back].

    The accelerometer's low-pass memory is held at 1 s, where these bounds were
    measured: the tilt's recovery speed is the accelerometer's, not the gate's.
    With the default 3 s (a filtered sample then carries less information) the
    error after 10 s is 2.0 deg with the timeout and 3.0 without it, gated 100 %
    of 3-5 s.
    """
    truth = generate(3, duration=DURATION)
    params = EstimatorParams(
        init_from_data=False, attitude0=tuple(truth.euler[0] + np.radians([5.0, -4.0, 3.0])),
        bias0=tuple(truth.bias[0]), std_att0=np.radians(0.1), std_bias0=1e-4,
        mag_field_error=0.0, mag_correlation_time=0.0, acc_lowpass_time=1.0,
    )
    recovering = run_batch(params, truth.time, truth.gyro, truth.acc, truth.mag)
    locked = run_batch(params.replace(gate_timeout=1e9), truth.time, truth.gyro, truth.acc,
                       truth.mag)
    late = truth.time > DURATION - 2.0
    error = np.degrees(attitude_error_angle(recovering.x, truth.euler))
    error_locked = np.degrees(attitude_error_angle(locked.x, truth.euler))
    assert error[late].max() < 1.3 < error_locked[late].max()
    span = (truth.time >= 3.0) & (truth.time < 5.0)
    assert np.mean(locked.status[span] & Status.MAG_GATED > 0) > 0.6
    assert np.mean(recovering.status[span] & Status.MAG_GATED > 0) < 0.1


@pytest.mark.parametrize("filter_name", ["ekf", "enkf"])
def test_state_round_trip_with_active_supervision(filter_name):
    truth, acc = accelerating()
    params = EstimatorParams(filter=filter_name, ensemble_size=30)
    one = Estimator(params)
    one.initialize(acc[0], truth.mag[0])
    half = int((START + 1.0) / 0.01)  # inside the window: the adaptive noise is under way
    for k in range(half):
        one.step(truth.gyro[k], acc[k], truth.mag[k], 0.01)
    state = json.loads(json.dumps(one.get_state()))
    assert state["supervision"]["accelerometer"]["across_variance"] > 0.0  # part of the state
    resumed = Estimator(params)
    resumed.set_state(state)
    for k in range(half, half + 150):
        a = one.step(truth.gyro[k], acc[k], truth.mag[k], 0.01)
        b = resumed.step(truth.gyro[k], acc[k], truth.mag[k], 0.01)
        assert a.status == b.status
    assert np.array_equal(a.x, b.x) and np.array_equal(a.P, b.P)


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"acc_gate": -1.0}, "acc_gate"),
        ({"acc_norm_tolerance": float("nan")}, "acc_norm_tolerance"),
        ({"acc_adapt_time": -0.1}, "acc_adapt_time"),
        ({"acc_correlation_time": -1.0}, "acc_correlation_time"),
        ({"mag_gate": float("inf")}, "mag_gate"),
        ({"mag_norm_tolerance": -0.1}, "mag_norm_tolerance"),
        ({"mag_dip_tolerance": 2.0}, "mag_dip_tolerance"),
        ({"mag_heading_only": 1}, "mag_heading_only"),
        ({"gate_timeout": -1.0}, "gate_timeout"),
        ({"rest_time": -1.0}, "rest_time"),
        ({"gyro_scale_error": float("nan")}, "gyro_scale_error"),
    ],
)
def test_bad_supervision_parameters_name_the_parameter(changes, name):
    with pytest.raises(ParameterError, match=name) as info:
        EstimatorParams(**changes)
    assert info.value.name == name and "must be" in str(info.value)
