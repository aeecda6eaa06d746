"""All three filters through the Euler singularity (theta = +-90 deg) and near it.

The truth generator integrates on SO(3), so its attitude passes through pitch
+-90 deg without trouble; the estimate is compared with it by the total
attitude error angle (single Euler angles are ill-defined there). Cases:

- ``up``/``down``: a body pitch rate takes the pitch from 0 to the equivalent
  of +-100 deg (through +-90 deg, where the canonical Euler triple switches
  branch) and back to 0;
- ``hold89``: pitch up to 89 deg, held for 1 s with zero body rate, back down;
- ``hold90_spin``: pitch up to exactly 90 deg, held for 5 s while the body
  spins at 0.5 rad/s about its z axis for 4 of them, back down.

Bounds (measured figures in brackets, all filters, truth seed 3, the CDEnKF
over ensemble seeds 0-3): attitude error below 1 deg inside the singular region
(|theta_hat| > 85 deg) [0.05-0.42 deg]; from 2 s after leaving it to the end,
below 0.5 deg [0.04-0.25 deg], with an RMS below 4x that of the 2 s before the
manoeuvre [ratio 0.3-3.5, the largest in ``hold90_spin``; 0.4-2.4 with a 1 s
accelerometer memory instead of the default 3 s, whose filtered samples carry
less information each and so pull a tilt error back more slowly]. (The RMS,
not the worst sample: those 2 s end the initial transient, whose worst sample
varies 0.07-0.38 deg with the seed.) The
body-rotation uncertainty ``B P_aa B'`` stays below 1 deg one-sigma. The Euler-angle
variances of phi and psi alone are meaningless there and grow (to 90 rad^2 for
the CDEKF in ``hold90_spin``, kept finite by ``model.COS_THETA_MIN``); the test
only requires them finite and below 1e5 rad^2.

The CDUKF draws its sigma points as body rotations about the mean
(``ukf.py``), so near the singularity it stays within 0.05 deg of the CDEKF
through ``up``, ``down`` and ``hold89`` [0.009-0.035 deg]. With the points
drawn in Euler angles (until this test was written) it differed by 0.07-0.13
deg on the same cases, and by up to 5.8 deg on BROAD trial 34.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from truth import generate

from estimator import EstimatorParams, Status, run_batch
from estimator.metrics import attitude_error_angle
from estimator.model import B
from estimator.online import SINGULARITY_MARGIN

FILTERS = ("ekf", "ukf", "enkf")
START, RAMP = 4.0, 6.0  # s: manoeuvre start; a ramp up plus a ramp down take RAMP
LIMIT = math.pi / 2 - SINGULARITY_MARGIN  # |theta| above it is "near the singularity" (85 deg)


def pitch_profile(peak_deg: float, hold: float = 0.0, spin: tuple[float, float] | None = None):
    """Body rates (rad/s): pitch rate taking theta 0 -> peak (RAMP/2 s), hold, -> 0 (RAMP/2 s).

    ``spin = (rate, duration)`` adds a body z rate during the middle of the hold.
    """
    peak, w = math.radians(peak_deg), 2 * math.pi / RAMP
    up_end, down_start = START + RAMP / 2, START + RAMP / 2 + hold

    def rate(t):
        t = np.asarray(t, dtype=float)
        out = np.zeros(t.shape + (3,))
        up = (t >= START) & (t < up_end)
        down = (t >= down_start) & (t < down_start + RAMP / 2)
        out[..., 1] = np.where(up, 0.5 * peak * w * np.sin(w * (t - START)), 0.0)
        out[..., 1] += np.where(down, -0.5 * peak * w * np.sin(w * (t - down_start)), 0.0)
        if spin is not None:
            z_rate, length = spin
            middle = up_end + (hold - length) / 2
            out[..., 2] = np.where((t >= middle) & (t < middle + length), z_rate, 0.0)
        return out

    return rate, START + RAMP + hold + 6.0


CASES = {
    "up": pitch_profile(100.0),
    "down": pitch_profile(-100.0),
    "hold89": pitch_profile(89.0, hold=1.0),
    "hold90_spin": pitch_profile(90.0, hold=5.0, spin=(0.5, 4.0)),
}


@pytest.fixture(scope="module")
def truths():
    with pytest.warns(UserWarning, match="Gimbal lock"):  # scipy, for the truth's Euler angles
        return {
            name: generate(3, duration=duration, rate=rate, euler0=(0.2, 0.0, 0.0))
            for name, (rate, duration) in CASES.items()
        }


_RUNS: dict = {}


@pytest.fixture
def run(truths, request):
    """(truth, result) of one case and filter, computed once per module."""
    case, filter_name = request.param
    if request.param not in _RUNS:
        truth = truths[case]
        result = run_batch(EstimatorParams(filter=filter_name), truth.time, truth.gyro, truth.acc,
                           truth.mag, keep_covariance=True)
        _RUNS[request.param] = (truth, result)
    return _RUNS[request.param]


PARAMS = [(case, f) for case in CASES for f in FILTERS]
parametrize = pytest.mark.parametrize("run", PARAMS, indirect=True, ids=[f"{c}-{f}" for c, f in
                                                                          PARAMS])


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


def regions(truth, result):
    """Masks: near the singularity (estimate), before the manoeuvre, 2 s after leaving it."""
    near = np.abs(result.x[:, 1]) > LIMIT
    assert near.any(), "the case never reached the singular region"
    before = (truth.time >= 2.0) & (truth.time < START)
    after = truth.time > truth.time[near].max() + 2.0
    return near, before, after


def test_truth_reaches_the_singularity(truths):
    for name, truth in truths.items():
        top = np.degrees(np.abs(truth.euler[:, 1]).max())
        assert top > (88.9 if name == "hold89" else 89.5), name
    # through +-90 deg: the canonical branch switches, phi jumps by about 180 deg
    for name in ("up", "down"):
        phi = np.degrees(truths[name].euler[:, 0])
        assert np.ptp(phi) > 170.0, name


@parametrize
def test_estimate_and_covariance_stay_finite_symmetric_positive_definite(run):
    _, result = run
    assert np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.P))
    P = result.P
    scale = np.abs(P).max(axis=(1, 2))
    assert np.all(np.abs(P - np.swapaxes(P, 1, 2)).max(axis=(1, 2)) <= 1e-12 * scale)
    eigenvalues = np.linalg.eigvalsh(P)
    assert eigenvalues.min() > 0.0
    assert eigenvalues.max() < 1e5  # phi/psi alone grow near theta = 90 deg (docstring)


@parametrize
def test_singularity_bit_follows_the_estimated_pitch(run):
    _, result = run
    flagged = (result.status & Status.NEAR_SINGULARITY) > 0
    near = np.abs(result.x[:, 1]) > LIMIT
    assert near.any()
    np.testing.assert_array_equal(flagged, near)


@parametrize
def test_attitude_error_bounded_inside_and_recovered_after(run):
    truth, result = run
    error = np.degrees(attitude_error_angle(result.x, truth.euler))
    near, before, after = regions(truth, result)
    assert error[near].max() < 1.0
    assert error[after].max() < 0.5
    assert rms(error[after]) < 4.0 * rms(error[before])
    assert error[truth.time >= 2.0].max() < 1.0


@parametrize
def test_rotation_uncertainty_stays_small_and_no_sensor_lock_out(run):
    """The covariance of the body-rotation error ``B P_aa B'`` is regular at the singularity."""
    truth, result = run
    near, _, _ = regions(truth, result)
    Bm = B(result.x[:, :3])
    rotation_cov = Bm @ result.P[:, :3, :3] @ np.swapaxes(Bm, 1, 2)
    # From 3 s: the heading's initial sigma (std_att0) takes 2-3 s to fall below 1 deg.
    sigma = np.degrees(np.sqrt(np.linalg.eigvalsh(rotation_cov[truth.time >= 3.0])[:, -1]))
    assert sigma.max() < 1.0
    late = truth.time >= 2.0
    assert np.mean((result.status[late] & (Status.ACC_REJECTED | Status.MAG_REJECTED)) > 0) < 0.05
    assert not np.any(result.status[1:] & Status.REINITIALIZED)


@pytest.mark.parametrize("case", ["up", "down", "hold89"])
def test_ukf_agrees_with_ekf_near_the_singularity(truths, case):
    """Both are first-order exact in rotations, so with small errors they agree there too.

    Within 0.1 deg: the gravity measurement's frame lag (``Gravity.lag``) is
    bilinear in attitude and bias, where the sigma points and the EKF's
    linearisation differ at second order (hold89: 0.057 deg at most; below the
    former bound of 0.05 deg before the lag was modelled).
    """
    truth = truths[case]
    results = {}
    for name in ("ekf", "ukf"):
        results[name] = run_batch(EstimatorParams(filter=name), truth.time, truth.gyro,
                                  truth.acc, truth.mag)
    late = truth.time >= 2.0
    apart = np.degrees(attitude_error_angle(results["ukf"].x, results["ekf"].x))[late]
    assert apart.max() < 0.1
