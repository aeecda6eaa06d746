"""Sensor tests (gating) of the estimator: accelerating flight, magnetic disturbance, lock-out.

Data from the tests' truth generator with a non-gravitational acceleration or
a disturbed field added over a window; the plain CDEKF (``gating_disabled()``)
is run on the same data to show that each bound fails without the tests.
"""

import json

import numpy as np
import pytest
from truth import MAG_REF, generate

from estimator import Estimator, EstimatorParams, ParameterError, Status, run_batch
from estimator.innovation import ACC_ROWS, MAG_ROWS
from estimator.metrics import attitude_error_angle, euler_error
from estimator.model import D
from estimator.rotations import so3_exp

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
    return np.degrees(attitude_error_angle(result.x, truth.euler)).max()


@pytest.fixture(scope="module")
def acceleration_runs():
    truth, acc = accelerating()
    params = EstimatorParams()
    gated = run_batch(params, truth.time, truth.gyro, acc, truth.mag)
    plain = run_batch(params.gating_disabled(), truth.time, truth.gyro, acc, truth.mag)
    return truth, gated, plain


def test_strong_acceleration_is_flagged_and_rejected(acceleration_runs):
    truth, gated, plain = acceleration_runs
    inside = window(truth)
    rejected = (gated.status & Status.ACC_REJECTED) > 0
    assert rejected[inside].mean() > 0.8
    assert rejected[~inside].mean() < 0.05
    assert not np.any(plain.status & Status.ACC_REJECTED)


def test_no_divergence_on_an_accelerating_trajectory(acceleration_runs):
    """4 m/s^2 for 3 s: within 2.5 deg with the tests, over 5 deg without."""
    truth, gated, plain = acceleration_runs
    assert max_error_deg(gated, truth) < 2.5
    assert max_error_deg(plain, truth) > 5.0


def test_magnetic_disturbance_is_flagged_and_heading_stays_bounded():
    """Field rotated 30 deg for 3 s: heading within 1 deg with the tests, over 3 deg without."""
    truth, mag = disturbed_field()
    params = EstimatorParams()
    gated = run_batch(params, truth.time, truth.gyro, truth.acc, mag)
    plain = run_batch(params.gating_disabled(), truth.time, truth.gyro, truth.acc, mag)
    inside = window(truth)
    assert ((gated.status & Status.MAG_REJECTED) > 0)[inside].mean() > 0.9
    heading = np.degrees(np.abs(euler_error(gated.x, truth.euler)[:, 2]))
    heading_plain = np.degrees(np.abs(euler_error(plain.x, truth.euler)[:, 2]))
    assert heading[truth.time > 2.0].max() < 1.0
    assert heading_plain.max() > 3.0
    assert max_error_deg(gated, truth) < 1.0


def test_chi_square_lock_out_is_broken_by_the_timeout():
    """An overconfident estimate 5 deg off: the timeout brings the magnetometer back sooner.

    (The accelerometer's adaptive noise keeps it in use; without the timeout the
    magnetometer stays gated out until the accelerometer alone has fixed the tilt.)
    """
    truth = generate(3, duration=DURATION)
    params = EstimatorParams(
        init_from_data=False, attitude0=tuple(truth.euler[0] + np.radians([5.0, -4.0, 3.0])),
        bias0=tuple(truth.bias[0]), std_att0=np.radians(0.1), std_bias0=1e-4,
    )
    recovering = run_batch(params, truth.time, truth.gyro, truth.acc, truth.mag)
    locked = run_batch(params.replace(gate_timeout=1e9), truth.time, truth.gyro, truth.acc,
                       truth.mag)
    late = truth.time > DURATION - 2.0
    error = np.degrees(attitude_error_angle(recovering.x, truth.euler))
    error_locked = np.degrees(attitude_error_angle(locked.x, truth.euler))
    assert error[late].max() < 1.3 < error_locked[late].max()
    span = (truth.time >= 3.0) & (truth.time < 5.0)
    assert np.mean(locked.status[span] & Status.MAG_REJECTED > 0) > 0.95
    assert np.mean(recovering.status[span] & Status.MAG_REJECTED > 0) < 0.1


def test_gating_disabled_gives_the_plain_filter_bit_for_bit():
    """``gating_disabled()`` is the update of PROBLEM.md on all six rows, as before the tests."""
    truth, acc = accelerating()
    n = 400
    params = EstimatorParams().gating_disabled()
    result = run_batch(params, truth.time[:n], truth.gyro[:n], acc[:n], truth.mag[:n])
    est = Estimator(params)
    est.initialize(acc[0], truth.mag[0])
    f, rows = est.filter, np.concatenate([ACC_ROWS, MAG_ROWS])
    u_prev, dt_prev = None, 0.0
    for k in range(n - 1):
        f.correct(f.innovation(f.model.measurement(acc[k], truth.mag[k]), rows))
        rotation = None if u_prev is None else -(truth.gyro[k] - u_prev) * (dt_prev / 2.0)
        dt_prev = truth.time[k + 1] - truth.time[k]
        f.predict(truth.gyro[k], dt_prev, rotation)
        u_prev = truth.gyro[k]
        assert np.array_equal(f.mean, result.x[k + 1]), k


@pytest.mark.parametrize("filter_name", ["ekf", "enkf"])
def test_state_round_trip_with_active_gates(filter_name):
    truth, acc = accelerating()
    params = EstimatorParams(filter=filter_name, ensemble_size=30)
    one = Estimator(params)
    one.initialize(acc[0], truth.mag[0])
    half = int((START + 1.0) / 0.01)  # inside the window: rejections and inflation under way
    for k in range(half):
        one.step(truth.gyro[k], acc[k], truth.mag[k], 0.01)
    state = json.loads(json.dumps(one.get_state()))
    assert state["gates"]["acc_excess"] != 0.0  # the adaptive noise estimate is part of the state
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
        ({"mag_gate": float("inf")}, "mag_gate"),
        ({"mag_norm_tolerance": -0.1}, "mag_norm_tolerance"),
        ({"mag_dip_tolerance": 2.0}, "mag_dip_tolerance"),
        ({"mag_heading_only": 1}, "mag_heading_only"),
        ({"gate_timeout": -1.0}, "gate_timeout"),
    ],
)
def test_bad_gating_parameters_name_the_parameter(changes, name):
    with pytest.raises(ParameterError, match=name) as info:
        EstimatorParams(**changes)
    assert info.value.name == name and "must be" in str(info.value)
