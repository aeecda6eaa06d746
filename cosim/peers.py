"""Established attitude filters ("peers") run on our samples, their outputs in our frame.

Every ``run_*`` function takes the samples of one recording, gyro (N, 3) rad/s,
acc (N, 3) m/s^2, mag (N, 3) uT (body axes), the sample period ``dt`` (s) and
the magnetic reference ``mag_ref`` (ENU, uT, or None when unknown), and
returns a :class:`PeerResult` whose ``quaternion`` row ``i`` is the library's
estimate after processing sample ``i``, converted to this project's frame:
a unit quaternion ``[w, x, y, z]`` rotating body coordinates into ENU
coordinates (x east, y magnetic north, z up), as BROAD's ``opt_quat``.
``D^{b/g}`` is the transpose of its rotation matrix, so the Euler angles 1-2-3
are ``euler_from_dcm(R.T)`` (``cosim.recorded.quaternion_to_euler``).

Frames of the libraries and how they are converted (checked empirically by
``tests/test_peers.py`` on noise-free data of known attitude):

=========  ===============================================  ================================
peer       library output                                   conversion to body-to-ENU
=========  ===============================================  ================================
vqf        ``VQF.getQuat9D()`` / ``updateBatch()["quat9D"]``  none: [w, x, y, z], sensor-to-
           sensor-to-earth, earth frame ENU with y along     earth, earth = ENU
           the horizontal magnetic field
madgwick   ``ahrs.filters.Madgwick`` [w, x, y, z]; the code   ``R_enu = M_NWU R``
           rotates sensor vectors into earth (``q m q*``),
           gravity reference +z (up), magnetic reference
           ``[bx, 0, bz]`` (x = north): earth frame NWU
mahony     ``ahrs.filters.Mahony`` [w, x, y, z]; ``R = q.to_   none
           DCM()`` maps sensor to earth, gravity reference
           +z (up), magnetic reference ``[0, |h_xy|, h_z]``
           (y = north): earth frame ENU
ahrs_ekf   ``ahrs.filters.EKF`` with ``frame='NED'``         ``R_enu = M_NED R``; the
           (default) [w, x, y, z], sensor-to-NED. Its        accelerometer is passed as
           measurement model predicts the accelerometer as   ``-acc``
           the *gravity* direction ``C a_ref`` with
           ``a_ref = [0, 0, 1]`` (down), not the specific
           force (up) that an accelerometer measures; fed
           ``+acc`` it settles upside down and drifts (the
           test found 7 deg RMS and growing in yaw on noise-free
           data), fed ``-acc`` it is exact.
fusion     ``imufusion.Ahrs`` with ``CONVENTION_NWU``        ``R_enu = M_NWU R``
           (the library default) [w, x, y, z],
           sensor-to-NWU
=========  ===============================================  ================================

``M_NWU`` and ``M_NED`` map earth-frame coordinates of the library into ENU
(:data:`EARTH_TO_ENU`). The library frames above were read from the sources
and then confirmed by the test, which runs each peer on ``tests/truth.py``
data and bounds the converted attitude error.

Initial attitude: every peer starts from the same TRIAD alignment of the
first accelerometer and magnetometer samples (:func:`triad`), expressed in
its own earth frame, as our filters do (``init_from_data``). Without it
``ahrs``' Madgwick would start from an NED e-compass while converging to NWU
(180 deg off), and Mahony from identity.

Settings (all at the recording's sample rate ``1 / dt``; magnetometer used
by every peer; field units do not matter, each library normalises the field
or, for VQF and Fusion, only uses its direction and norm consistency):

- ``vqf``: ``vqf.VQF(gyrTs=dt, biasSigmaInit=3.0, biasClip=5.0)`` (deg/s), otherwise
  the library's default tuning (tauAcc 3 s, tauMag 9 s, rest and motion bias
  estimation, magnetic disturbance rejection). The two changed values give
  VQF the same prior on the bias as our filters (``std_bias0`` 0.05 rad/s =
  2.9 deg/s); the default clip of 2 deg/s is below the plant's initial
  bias of 0.05 rad/s about z. The online filter's ``updateBatch`` (the same
  per-sample updates, looped in C++) gives the quaternion and ``bias`` at
  every sample. Observed (30 s runs, seed 1000): VQF estimates the bias from
  the accelerometer in motion and fully only at rest, so the plant's bias
  about the vertical (0.05 rad/s) is learnt in scenario 1 (initial rest,
  1.8 deg total RMSE) but not in scenarios 2 and 3 (no rest: 20-29 deg,
  mostly heading, with the default or the changed bias settings alike).
- ``madgwick``: ``gain`` 0.1; no bias estimate. The library default 0.041
  (MARG) assumes a bias-free gyro; Madgwick's rule ``beta = sqrt(3/4) w_err``
  with the plant's uncompensated bias of about 0.055 rad/s gives 0.048. On
  plant scenario 1, seed 1000 (outside the benchmark's seeds) the total
  RMSE was 74 / 10.6 / 3.8 / 3.4 deg for gains 0.02 / 0.041 / 0.08 / 0.15;
  0.1 lies between the two best without leaning on accelerations more.
- ``mahony``: ``k_P`` 1.0, ``k_I`` 0.3 (library defaults; 5.9 deg on scenario 1
  seed 1000, 4.2 with ``k_P`` 2); its integral term
  ``b`` is a gyro bias estimate (rad/s; subtracted from the gyro), reported.
- ``ahrs_ekf``: ``frame='NED'``; ``magnetic_ref`` the known field converted to
  NED (or, when unknown, the field's dip and magnitude from the mean of the
  first second of data, as our ``mag_ref_from_data``: :func:`field_from_data`);
  ``noises`` = ``[1.0, 0.1^2, 0.1^2]``: the gyro variance (rad/s)^2 and the
  variances of the normalised acc and mag directions. The library scales
  the gyro variance by ``dt^2 / 4`` into the quaternion process noise, so a
  large value is needed for the filter (no bias state) to follow the
  heading drift of an uncompensated bias; chosen on plant scenario 1, seed
  1000 (outside the benchmark's seeds), total RMSE 24.2 deg with the
  library defaults ``[0.3^2, 0.5^2, 0.8^2]``, 20.9 with ``[0.05^2, 0.1^2,
  0.1^2]``, 4.2 with ``[0.3^2, 0.1^2, 0.1^2]``, 3.5 with ``[1, 0.1^2, 0.1^2]``.
- ``fusion``: ``gain`` 0.5, ``gyroscope_range`` 2000 deg/s,
  ``acceleration_rejection`` 10 deg, ``magnetic_rejection`` 10 deg (x-io's
  example settings), ``rejection_timeout`` 5 s (imufusion 1.3 takes the
  sample rate in the settings and this timeout in seconds: with 500, i.e.
  "5 x sample rate" of the older API, the magnetometer stayed rejected for
  good once the heading error passed 10 deg, 108 deg RMSE on scenario 1
  seed 1000; with 5, 12.5 deg); gyro in deg/s and acc in g as the library
  expects; ``imufusion.Bias`` (the library's stationary gyro offset
  estimator, x-io's recommended use) corrects the gyro first and its offset
  is reported as the bias estimate (it only updates when the gyro stays
  below 3 deg/s for 3 s, which in flight it never does, so the offset
  stays 0).
"""

from __future__ import annotations

import time as clock
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from estimator import alignment
from estimator.model import D

#: Maps earth-frame coordinates of each library frame into ENU: ``v_enu = M v_frame``.
EARTH_TO_ENU = {
    "ENU": np.eye(3),
    # NWU: x north, y west, z up -> east = -y, north = x, up = z.
    "NWU": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    # NED: x north, y east, z down -> east = y, north = x, up = -z.
    "NED": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
}

PEERS = ("vqf", "madgwick", "mahony", "ahrs_ekf", "fusion")


@dataclass(frozen=True)
class PeerResult:
    """One peer over one recording.

    Attributes
    ----------
    quaternion : (N, 4) body-to-ENU unit quaternions [w, x, y, z], row ``i`` after sample ``i``.
    bias : (N, 3) gyro bias estimate (rad/s) after sample ``i``, or None when not estimated.
    seconds : wall time of the whole run (library calls and our Python loop), s.
    """

    quaternion: np.ndarray
    bias: np.ndarray | None
    seconds: float


def wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of quaternions [w, x, y, z]."""
    q = np.atleast_2d(np.asarray(q, float))
    return Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()


def matrix_to_wxyz(R: np.ndarray) -> np.ndarray:
    """Quaternions [w, x, y, z] (N, 4) of rotation matrices, w >= 0."""
    q = Rotation.from_matrix(R).as_quat()
    q = np.atleast_2d(q)[:, [3, 0, 1, 2]]
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)


def frame_to_enu(q: np.ndarray, frame: str) -> np.ndarray:
    """Body-to-``frame`` quaternions [w, x, y, z] -> body-to-ENU quaternions."""
    return matrix_to_wxyz(EARTH_TO_ENU[frame] @ wxyz_to_matrix(q))


def triad(acc: np.ndarray, mag: np.ndarray) -> np.ndarray:
    """Body-to-ENU rotation matrix (3, 3) from one accelerometer and one magnetometer sample.

    Our filters' alignment (``estimator.alignment.triad``) with north along the
    horizontal field: up is the accelerometer direction, east ``mag x up``.
    """
    return D(alignment.triad(acc, mag, np.array([0.0, 1.0, 0.0]))).T


def initial_quaternion(acc: np.ndarray, mag: np.ndarray, frame: str) -> np.ndarray:
    """TRIAD initial attitude as a body-to-``frame`` quaternion [w, x, y, z]."""
    body_to_enu = triad(acc, mag)
    return matrix_to_wxyz(EARTH_TO_ENU[frame].T @ body_to_enu)[0]


def field_from_data(acc: np.ndarray, mag: np.ndarray, samples: int) -> np.ndarray:
    """The local field (ENU, north = its horizontal part) from the mean of the first samples.

    Our filters' ``mag_ref_from_data`` (``estimator.alignment.reference_from_data``)
    applied to the mean of the first ``samples`` accelerometer and magnetometer samples.
    """
    return alignment.reference_from_data(np.mean(acc[:samples], axis=0),
                                         np.mean(mag[:samples], axis=0))


VQF_BIAS_SIGMA_INIT = 3.0  # deg/s
VQF_BIAS_CLIP = 5.0  # deg/s


def run_vqf(gyro, acc, mag, dt, mag_ref=None) -> PeerResult:
    """VQF 9D (``vqf.VQF``, default tuning); earth frame ENU, no conversion needed."""
    from vqf import VQF

    gyro, acc, mag = (np.ascontiguousarray(a, dtype=float) for a in (gyro, acc, mag))
    tic = clock.perf_counter()
    filt = VQF(dt, biasSigmaInit=VQF_BIAS_SIGMA_INIT, biasClip=VQF_BIAS_CLIP)
    out = filt.updateBatch(gyro, acc, mag)
    seconds = clock.perf_counter() - tic
    return PeerResult(frame_to_enu(out["quat9D"], "ENU"), np.asarray(out["bias"]), seconds)


def run_madgwick(gyro, acc, mag, dt, mag_ref=None, gain: float = 0.1) -> PeerResult:
    """``ahrs`` Madgwick (MARG); earth frame NWU."""
    from ahrs.filters import Madgwick

    n = len(gyro)
    q = np.empty((n, 4))
    tic = clock.perf_counter()
    filt = Madgwick(frequency=1.0 / dt, gain=gain)
    previous = initial_quaternion(acc[0], mag[0], "NWU")
    for i in range(n):
        previous = q[i] = filt.updateMARG(previous, gyr=gyro[i], acc=acc[i], mag=mag[i], dt=dt)
    seconds = clock.perf_counter() - tic
    return PeerResult(frame_to_enu(q, "NWU"), None, seconds)


def run_mahony(gyro, acc, mag, dt, mag_ref=None, k_P: float = 1.0,
               k_I: float = 0.3) -> PeerResult:
    """``ahrs`` Mahony (MARG); earth frame ENU; its integral term is a bias estimate."""
    from ahrs.filters import Mahony

    n = len(gyro)
    q = np.empty((n, 4))
    bias = np.empty((n, 3))
    tic = clock.perf_counter()
    filt = Mahony(frequency=1.0 / dt, k_P=k_P, k_I=k_I)
    previous = initial_quaternion(acc[0], mag[0], "ENU")
    for i in range(n):
        previous = q[i] = filt.updateMARG(previous, gyr=gyro[i], acc=acc[i], mag=mag[i], dt=dt)
        bias[i] = filt.b
    seconds = clock.perf_counter() - tic
    return PeerResult(frame_to_enu(q, "ENU"), bias, seconds)


AHRS_EKF_NOISES = (1.0, 0.1**2, 0.1**2)


def run_ahrs_ekf(gyro, acc, mag, dt, mag_ref=None, noises=AHRS_EKF_NOISES) -> PeerResult:
    """``ahrs`` EKF (MARG) in its default NED frame."""
    from ahrs.filters import EKF

    if mag_ref is None:
        mag_ref = field_from_data(acc, mag, max(1, int(round(1.0 / dt))))
    reference = EARTH_TO_ENU["NED"].T @ np.asarray(mag_ref, float)  # ENU -> NED
    n = len(gyro)
    q = np.empty((n, 4))
    tic = clock.perf_counter()
    filt = EKF(frequency=1.0 / dt, frame="NED", magnetic_ref=reference, noises=list(noises))
    filt.mag = np.asarray(mag)  # the class only uses its magnetometer model when mag is set
    previous = initial_quaternion(acc[0], mag[0], "NED")
    for i in range(n):
        previous = q[i] = filt.update(previous, gyr=np.array(gyro[i]), acc=-np.array(acc[i]),
                                      mag=np.array(mag[i]), dt=dt)
    seconds = clock.perf_counter() - tic
    return PeerResult(frame_to_enu(q, "NED"), None, seconds)


G_FUSION = 9.80665  # imufusion takes the accelerometer in g


def run_fusion(gyro, acc, mag, dt, mag_ref=None) -> PeerResult:
    """x-io Fusion (``imufusion.Ahrs``) in its default NWU convention, with ``imufusion.Bias``."""
    import imufusion

    rate = 1.0 / dt
    n = len(gyro)
    q = np.empty((n, 4))
    bias = np.empty((n, 3))
    gyro_deg = np.degrees(np.asarray(gyro, float))
    acc_g = np.asarray(acc, float) / G_FUSION
    mag = np.asarray(mag, float)
    tic = clock.perf_counter()
    offset = imufusion.Bias()
    offset.set_settings(imufusion.BiasSettings(sample_rate=rate))
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(imufusion.AhrsSettings(
        sample_rate=rate, convention=imufusion.CONVENTION_NWU, gain=0.5,
        gyroscope_range=2000.0, acceleration_rejection=10.0, magnetic_rejection=10.0,
        rejection_timeout=5.0))
    ahrs.set_sample_period(dt)
    ahrs.set_quaternion(initial_quaternion(acc[0], mag[0], "NWU"))
    ahrs.skip_startup()
    for i in range(n):
        corrected = offset.update(gyro_deg[i])
        ahrs.update(corrected, acc_g[i], mag[i])
        q[i] = ahrs.get_quaternion()
        bias[i] = offset.get_offset()
    seconds = clock.perf_counter() - tic
    return PeerResult(frame_to_enu(q, "NWU"), np.radians(bias), seconds)


RUNNERS: dict[str, Callable[..., PeerResult]] = {
    "vqf": run_vqf,
    "madgwick": run_madgwick,
    "mahony": run_mahony,
    "ahrs_ekf": run_ahrs_ekf,
    "fusion": run_fusion,
}


def run_peer(name: str, gyro, acc, mag, dt, mag_ref=None) -> PeerResult:
    """Run the peer ``name`` (one of :data:`PEERS`)."""
    return RUNNERS[name](gyro, acc, mag, dt, mag_ref)


def align_to_ours(values: np.ndarray) -> np.ndarray:
    """Shift a peer's per-sample output one sample later, to our FMU's timing.

    Our FMU's row ``i`` is the estimate at ``time[i]`` from the samples before
    ``i`` (the gyro sample ``i-1`` held over ``[t_{i-1}, t_i]``). A peer's output
    after sample ``i-1`` has integrated that same gyro sample over the same
    interval and used the same accelerometer and magnetometer samples, so it
    is its estimate at ``time[i]``: row ``i`` of the result is the peer's row
    ``i-1``; row 0 (no sample processed yet) repeats the peer's row 0.
    """
    values = np.asarray(values)
    return np.concatenate([values[:1], values[:-1]], axis=0)
