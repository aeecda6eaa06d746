"""Bad input samples, every filter: non-finite components, zero vectors, saturated gyro, dropouts.

What the estimator does (``estimator/online.py``):

- a NaN or inf in any component of a sample skips that sample and sets
  ``Status.INPUT_NOT_FINITE`` (4); a gyro sample is then replaced by the last
  finite one. A non-finite accelerometer or magnetometer sample flagged
  invalid is ignored without the bit (it was not going to be used);
- an all-zero accelerometer or magnetometer vector (flagged valid) is not
  used and sets ``ACC_REJECTED`` (1) / ``MAG_REJECTED`` (2);
- a gyro at full scale (+-35 rad/s) is not detected: its samples are used as
  they are, which rotates the estimate by up to 35 rad/s x 10 ms = 20 deg per
  sample. The estimate is then recovered by the lost-track re-alignment
  (``Status.REINITIALIZED`` after ``gate_timeout`` = 1 s of both sensors
  disagreeing; attitude covariance reset, bias kept); before that change the
  estimate stayed about 20 deg (one sample) or 100 deg (five samples) off for
  the remaining 12 s of the run;
- ``acc_valid`` / ``mag_valid`` false skips the update; the estimate keeps
  propagating on the gyro, and its covariance grows.

Truth: ``generate(5, duration=20.0)``, 100 Hz; the measured figures are in
each test's docstring.
Row ``i + 1`` of a ``run_batch`` result carries the status of the step that
used sample ``i``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from truth import generate

from estimator import EstimatorParams, Status, run_batch
from estimator.metrics import attitude_error_angle
from estimator.model import B

FILTERS = ("ekf", "ukf", "enkf")
DT = 0.01


@pytest.fixture(scope="module")
def truth():
    return generate(5, duration=20.0)


_CLEAN: dict = {}


@pytest.fixture
def clean_error(truth):
    """Attitude error (deg) of the run on the unaltered samples, per filter."""

    def get(filter_name):
        if filter_name not in _CLEAN:
            result = run_batch(EstimatorParams(filter=filter_name), truth.time, truth.gyro,
                               truth.acc, truth.mag)
            _CLEAN[filter_name] = np.degrees(attitude_error_angle(result.x, truth.euler))
        return _CLEAN[filter_name]

    return get


def error_deg(result, truth):
    return np.degrees(attitude_error_angle(result.x, truth.euler))


def assert_sound(result):
    """x and P finite at every row, P symmetric positive definite."""
    assert np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.P))
    P = result.P
    asymmetry = np.abs(P - np.swapaxes(P, 1, 2)).max(axis=(1, 2))
    assert np.all(asymmetry <= 1e-12 * np.abs(P).max(axis=(1, 2)))
    assert np.linalg.eigvalsh(P).min() > 0.0


def step_status(result):
    """Status of the step that used sample ``i``, for ``i = 0 .. N-2``."""
    return result.status[1:]


@pytest.mark.parametrize("filter_name", FILTERS)
def test_non_finite_components_are_skipped_and_flagged(truth, clean_error, filter_name):
    """60 samples with one NaN/inf component (gyro, acc or mag), some flagged invalid.

    Bit 4 exactly at the samples where a valid-flagged input (or the gyro) was
    non-finite; error after 2 s within 0.05 deg of the clean run's
    [measured: at most 0.021 deg above it, all filters; max 0.55 deg, clean 0.55].
    """
    rng = np.random.default_rng(11)
    n = len(truth.time)
    gyro, acc, mag = truth.gyro.copy(), truth.acc.copy(), truth.mag.copy()
    acc_valid, mag_valid = np.ones(n, bool), np.ones(n, bool)
    bad = rng.choice(np.arange(50, n - 1), 60, replace=False)
    for j, k in enumerate(bad):
        sensor = (gyro, acc, mag)[j % 3]
        sensor[k, rng.integers(3)] = (np.nan, np.inf, -np.inf)[rng.integers(3)]
    invalid = bad[rng.random(len(bad)) < 0.3]  # some of them flagged invalid as well
    acc_valid[invalid], mag_valid[invalid] = False, False
    result = run_batch(EstimatorParams(filter=filter_name), truth.time, gyro, acc, mag,
                       acc_valid, mag_valid, keep_covariance=True)
    assert_sound(result)

    def non_finite(v):
        return ~np.all(np.isfinite(v), axis=1)

    expected = non_finite(gyro) | (non_finite(acc) & acc_valid) | (non_finite(mag) & mag_valid)
    flagged = (step_status(result) & Status.INPUT_NOT_FINITE) > 0
    np.testing.assert_array_equal(flagged, expected[:-1])
    assert expected.sum() > 30
    late = truth.time > 2.0
    assert np.all(error_deg(result, truth)[late] < clean_error(filter_name)[late] + 0.05)


@pytest.mark.parametrize("filter_name", FILTERS)
def test_zero_vectors_are_rejected_not_used(truth, clean_error, filter_name):
    """10 all-zero accelerometer and 10 all-zero magnetometer samples: bits 1 / 2 there, not 4.

    Error after 2 s within 0.05 deg of the clean run [measured: at most 0.011 deg above it].
    """
    rng = np.random.default_rng(12)
    n = len(truth.time)
    acc, mag = truth.acc.copy(), truth.mag.copy()
    steps = rng.choice(np.arange(50, n - 1), 20, replace=False)
    acc[steps[:10]] = 0.0
    mag[steps[10:]] = 0.0
    result = run_batch(EstimatorParams(filter=filter_name), truth.time, truth.gyro, acc, mag,
                       keep_covariance=True)
    assert_sound(result)
    status = step_status(result)
    assert np.all(status[steps[:10]] & Status.ACC_REJECTED)
    assert np.all(status[steps[10:]] & Status.MAG_REJECTED)
    assert not np.any(status & Status.INPUT_NOT_FINITE)
    late = truth.time > 2.0
    assert np.all(error_deg(result, truth)[late] < clean_error(filter_name)[late] + 0.05)


@pytest.mark.parametrize("filter_name", FILTERS)
@pytest.mark.parametrize(("count", "value"), [(1, 35.0), (5, -35.0)])
@pytest.mark.parametrize("detected", [True, False])
def test_saturated_gyro_is_recovered(truth, filter_name, count, value, detected):
    """The x gyro at full scale for ``count`` samples from t = 8 s (true rate about 0.3 rad/s).

    The estimate jumps by ~20 deg (1 sample) / ~100 deg (5). With the default
    ``gyro_range`` (2000 deg/s) the samples are flagged and the attitude is
    re-aligned at the first step after them; with ``gyro_range = 0`` (no test)
    the lost-track test re-aligns it 1-1.3 s later [measured before the
    saturation test existed, all filters: re-aligned once at 9.02 s, max
    0.16-0.75 deg from 11 s; without any re-alignment still 19 / 100 deg off at
    18-19 s]. Either way: below 1 deg from 11 s, below 0.4 deg from 13 s (the
    CDEnKF, re-drawn at 8.05 s from ``std_att0``, is at 0.35 deg at 13 s; the
    others below 0.3).
    """
    k = 800
    gyro = truth.gyro.copy()
    gyro[k:k + count, 0] = value
    params = EstimatorParams(filter=filter_name)
    if not detected:
        params = params.replace(gyro_range=0.0)
    result = run_batch(params, truth.time, gyro, truth.acc, truth.mag, keep_covariance=True)
    assert_sound(result)
    error = error_deg(result, truth)
    t = truth.time
    reinit = 1 + np.flatnonzero(result.status[1:] & Status.REINITIALIZED)  # row 0: alignment
    assert len(reinit) >= 1
    flagged = np.flatnonzero(result.status & Status.GYRO_SATURATED)
    if detected:
        np.testing.assert_array_equal(flagged, np.arange(k, k + count) + 1)  # row = step + 1
        assert reinit[0] == k + count + 1  # the row after the first unsaturated step
    else:
        assert len(flagged) == 0
        assert error[(t > 8.0) & (t < 9.0)].max() > 15.0  # the glitch does hit the estimate
        assert 9.0 < t[reinit[0]] < 9.3
    assert np.all(t[reinit] < 11.0)
    assert error[t >= 11.0].max() < 1.0
    assert error[t >= 13.0].max() < 0.4


@pytest.mark.parametrize("filter_name", FILTERS)
def test_dropouts_keep_propagating_and_recover(truth, clean_error, filter_name):
    """acc_valid false over 6-10 s, mag_valid false over 8-13 s (both off 8-10 s).

    No status bits for invalid samples; the estimate keeps propagating with a
    growing covariance, its error covered by 3 sigma of the body-rotation
    uncertainty and below 0.5 deg [measured: max 0.29-0.30 deg; std_psi grows
    0.11 -> 0.22 deg over the magnetometer dropout], and back within 0.1 deg of
    the clean run 2 s after the dropouts [measured: within 0.017 deg].
    """
    n = len(truth.time)
    t = truth.time
    acc_valid = ~((t >= 6.0) & (t < 10.0))
    mag_valid = ~((t >= 8.0) & (t < 13.0))
    acc, mag = truth.acc.copy(), truth.mag.copy()
    acc[~acc_valid] = np.nan  # whatever an invalid sensor holds is not looked at
    mag[~mag_valid] = 0.0
    result = run_batch(EstimatorParams(filter=filter_name), t, truth.gyro, acc, mag,
                       acc_valid, mag_valid, keep_covariance=True)
    assert_sound(result)
    assert n > 1300
    status = step_status(result)
    both_off = (~acc_valid & ~mag_valid)[:-1]
    assert not np.any(status[both_off] & (Status.ACC_REJECTED | Status.MAG_REJECTED
                                          | Status.INPUT_NOT_FINITE))
    error = error_deg(result, truth)
    dropout = (t >= 6.0) & (t < 13.0)
    Bm = B(result.x[:, :3])
    rotation_cov = Bm @ result.P[:, :3, :3] @ np.swapaxes(Bm, 1, 2)
    sigma = np.degrees(np.sqrt(np.trace(rotation_cov, axis1=1, axis2=2)))
    assert np.all(error[dropout] < 3.0 * sigma[dropout])
    assert error[dropout].max() < 0.5
    # the heading uncertainty grows while the magnetometer is out
    i8, i13 = np.searchsorted(t, [8.0, 13.0])
    assert result.std[i13, 2] > result.std[i8, 2]
    after = t >= 15.0
    assert np.all(error[after] < clean_error(filter_name)[after] + 0.1)


# --- property-based: random sequences of bad samples -----------------------------------------

KINDS = ("gyro_nan", "acc_nan", "mag_nan", "acc_zero", "mag_zero", "gyro_sat", "acc_invalid",
         "mag_invalid")
SHORT = generate(6, duration=9.0)
BAD_START, BAD_END = 200, 500  # bad samples only over 2-5 s, then 4 s of clean data


# A NaN right after a saturated sample: its stand-in is that saturated sample (found by CI).
@example(filter_name="ekf", events=[(200, "gyro_sat", 0, np.nan, 1),
                                    (201, "gyro_nan", 0, np.nan, 1)])
@settings(max_examples=25, deadline=None)
@given(
    filter_name=st.sampled_from(FILTERS),
    events=st.lists(
        st.tuples(st.integers(BAD_START, BAD_END - 1), st.sampled_from(KINDS), st.integers(0, 2),
                  st.sampled_from([np.nan, np.inf, -np.inf]), st.integers(1, 30)),
        max_size=15,
    ),
)
def test_random_bad_sample_sequences(filter_name, events):
    """Any mix of bad samples over 2-5 s: sound, bits exact, below 2 deg over the last 0.5 s.

    (A saturation is 35 rad/s, beyond 99 % of the default ``gyro_range`` of
    2000 deg/s: each one re-aligns at the next plausible sample pair. Before
    that, two saturations could leave a large error about the field's axis that
    no trusted sensor saw, corrected over tens of seconds.)
    """
    truth = SHORT
    n = len(truth.time)
    gyro, acc, mag = truth.gyro.copy(), truth.acc.copy(), truth.mag.copy()
    acc_valid, mag_valid = np.ones(n, bool), np.ones(n, bool)
    for k, kind, axis, value, length in events:
        span = slice(k, min(k + length, BAD_END))
        if kind == "gyro_nan":
            gyro[k, axis] = value
        elif kind == "acc_nan":
            acc[k, axis] = value
        elif kind == "mag_nan":
            mag[k, axis] = value
        elif kind == "acc_zero":
            acc[k] = 0.0
        elif kind == "mag_zero":
            mag[k] = 0.0
        elif kind == "gyro_sat":
            gyro[span.start:min(span.stop, k + 5), axis] = 35.0 if length % 2 else -35.0
        elif kind == "acc_invalid":
            acc_valid[span] = False
        else:
            mag_valid[span] = False
    result = run_batch(EstimatorParams(filter=filter_name, ensemble_size=50), truth.time, gyro,
                       acc, mag, acc_valid, mag_valid, keep_covariance=True)
    assert_sound(result)

    def non_finite(v):
        return ~np.all(np.isfinite(v), axis=1)

    expected = non_finite(gyro) | (non_finite(acc) & acc_valid) | (non_finite(mag) & mag_valid)
    status = step_status(result)
    np.testing.assert_array_equal((status & Status.INPUT_NOT_FINITE) > 0, expected[:-1])
    zero_acc = ~np.any(acc, axis=1) & acc_valid
    zero_mag = ~np.any(mag, axis=1) & mag_valid
    assert np.all(status[zero_acc[:-1]] & Status.ACC_REJECTED)
    assert np.all(status[zero_mag[:-1]] & Status.MAG_REJECTED)
    error = error_deg(result, truth)
    assert error[-50:].max() < 2.0
    used = gyro.copy()  # a non-finite sample is replaced by the previous one, as the estimator
    for k in range(1, n):  # does (sample 0 is finite here)
        if not np.all(np.isfinite(used[k])):
            used[k] = used[k - 1]
    saturated = np.any(np.abs(used) >= 0.99 * EstimatorParams().gyro_range, axis=1)
    np.testing.assert_array_equal((status & Status.GYRO_SATURATED) > 0, saturated[:-1])


@pytest.mark.parametrize("filter_name", FILTERS)
def test_glitch_about_the_field_axis_is_recovered(filter_name):
    """Saturations about y (0.05 s at +35 rad/s at 3.47 s) and x (at 3.59 s): back below 2 deg.

    The net error lies about the field's axis: the magnetometer cannot see it.
    """
    truth = SHORT
    gyro = truth.gyro.copy()
    gyro[347:352, 1] = 35.0
    gyro[359:364, 0] = 35.0
    result = run_batch(EstimatorParams(filter=filter_name, ensemble_size=50), truth.time, gyro,
                       truth.acc, truth.mag, keep_covariance=True)
    assert_sound(result)
    assert error_deg(result, truth)[-50:].max() < 2.0
