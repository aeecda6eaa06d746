r"""Magnetometer supervision: the field reference, disturbances, and how far to trust the field.

The model of ``PROBLEM.md`` takes the magnetometer for a constant field ``m_g``.
Indoors and near a vehicle the field is neither exact nor constant. This module
keeps the reference field (``reference``: its direction ``n`` in ground axes,
its norm and dip) and turns each sample into a ``FieldDirection`` measurement
(or a ``Heading`` one with ``mag_heading_only``) with a noise that says how
good the field is:

1. **Field-error-aware noise.** A field error of ``sigma_f`` (rad) in
   direction, correlated over ``mag_correlation_time`` = ``tau_f`` along the
   path, adds ``(2 tau_f / dt) sigma_f^2`` per component of the unit field
   direction (the same white-noise equivalence as the accelerometer's):

   .. math:: R = \left(\frac{\sigma_m^2}{|m_g|^2}
                 + \frac{2\tau_f}{dt}\,\sigma_f^2\right) I_3

   ``sigma_f`` is at least ``mag_field_error``, and larger when the field norm
   fluctuates: the norm does not depend on the attitude, so its low-passed
   relative deviation from the reference is a measure of the field's own
   error, free of the estimate; a random perturbation of relative size
   ``epsilon`` changes the norm by about ``epsilon / sqrt(3)`` and the
   direction by ``epsilon sqrt(2/3)``, so ``sigma_f^2 = 2 var(norm deviation)``.
   The norm does not see an error of the dip alone (a magnet carried along
   with the sensor bends the field), and the dip is the part of the field
   that tilts the estimate; it has a witness of its own, the sample's dip
   below the horizontal of the accelerometer's filtered force (not of the
   estimate, which the field itself moves) against the reference's dip. Its
   low-passed deviation gives ``sigma_d^2 = 2 var(dip deviation)`` the same
   way, less what the sensors' white noise leaves after the low-pass, and
   less what the vehicle's acceleration turns the filtered force by (the
   accelerometer's across witness over ``g^2``: without it a sustained
   acceleration read as a bent field, and the field stopped holding the tilt
   while the accelerometer could not: 1.83 deg in the sustained-acceleration
   test, 1.0 with it). The witness is held while no accelerometer
   measurement exists, and off with ``mag_dip_tolerance`` 0. Where it
   exceeds ``sigma_f^2``, the difference is added along the dip axis ``d``
   only (the unit vector normal to the field in its vertical plane):

   .. math:: R \mathrel{+}= \frac{2\tau_f}{dt}\,\max(0, \sigma_d^2 - \sigma_f^2)\, d d^T

   so a field bent down or up corrects the heading but leaves roll and pitch
   alone. BROAD trial 34 (a magnet 3 cm from the sensor, issue 10's
   parameter set): inclination 1.14 to 0.99 deg, roll/pitch inside 3 sigma
   89.8 to 94.5 %, trial 27 94.1 to 95.8 %; the others within 0.02 deg. A field
   bent 8 deg (``tests/test_supervision.py``): at most 1.7 deg of tilt error
   instead of 10.5.
2. **Disturbance detection** (VQF, Laidig & Seel 2023): the sample's norm and
   its dip (angle below the estimated horizontal), low-passed over
   ``CURRENT_TIME``, are compared with the reference; off by more than
   ``mag_norm_tolerance`` (relative) or ``mag_dip_tolerance`` the field is
   disturbed and the sample is not used, for at most ``mag_reject_time_max``
   seconds at a time, then used with ``REJECTION_INFLATION`` times its noise
   variance. Undisturbed for ``UNDISTURBED_TIME``, the field is accepted again
   and the norm and dip the test compares with follow it slowly
   (``REFERENCE_TIME``); the measurement's reference stays as it was set.
3. **A lasting new field.** A disturbed field whose norm and dip stay
   consistent for ``mag_new_field_time`` seconds of rotation faster than
   ``mag_new_field_rate`` is a new homogeneous field (a magnet carried along
   with the sensor would change its dip as the body turns), and becomes the
   reference; its direction is the one it had in the estimated ground frame,
   so the heading does not jump.
4. **The chi-square gate** (``mag_gate``, ``gate.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..base import AttitudeFilter
from ..measurements import FieldDirection, Heading
from ..model import D
from ..params import EstimatorParams
from ..records import array_field
from ..status import Status
from .averaging import average_step, white_equivalent
from .gate import Decision, GateState, chi_square_gate

CURRENT_TIME = 0.05
"""s; low-pass of the sample's norm and dip before the disturbance test (VQF: magCurrentTau)."""
UNDISTURBED_TIME = 0.5
"""s; how long the field must pass the test before it is used again (VQF: magMinUndisturbedTime)."""
REFERENCE_TIME = 20.0
"""s; time constant of the reference norm and dip following an undisturbed field (magRefTau)."""
REJECTION_INFLATION = 4.0
"""Noise-variance factor of a disturbed field used after ``mag_reject_time_max``."""
NORM_LOWPASS_TIME = 0.5
"""s; low-pass of the norm and dip deviations (removes the sensor's white noise)."""
FIELD_ERROR_TIME = 3.0
"""s; averaging time of the squared norm and dip deviations (the field error estimates)."""
DIP_AXIS_MIN = 1e-6
"""Length below which the field counts as vertical: no dip axis."""


@dataclass
class FieldReference:
    """The reference field: unit direction ``n`` (ENU), norm (magnetometer unit), dip (rad).

    ``n`` and ``norm`` stay as set (the measurements use them); the disturbance
    test compares with ``test_norm`` and ``test_dip``, which follow an
    undisturbed field slowly.
    """

    n: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    norm: float = 1.0
    test_norm: float = 1.0
    test_dip: float = 0.0

    @classmethod
    def of(cls, m_g: np.ndarray) -> FieldReference:
        """The reference of the field ``m_g`` (ENU components)."""
        m_g = np.asarray(m_g, dtype=float)
        norm = float(np.linalg.norm(m_g))
        n = m_g / norm
        return cls(n=n, norm=norm, test_norm=norm, test_dip=_dip(n))


@dataclass
class MagnetometerState:
    """What the magnetometer supervision remembers between samples."""

    reference: FieldReference = field(default_factory=FieldReference)
    started: bool = False
    norm_dip: np.ndarray = array_field(2)
    """The sample's norm and dip, low-passed over ``CURRENT_TIME``."""
    disturbed: bool = False
    undisturbed_time: float = 0.0
    reject_time: float = 0.0
    candidate_norm: float = -1.0
    """Norm of the candidate new field (-1: none)."""
    candidate_dip: float = 0.0
    candidate_direction: np.ndarray = array_field(3)
    """Mean direction of the candidate field in estimated ground axes."""
    candidate_time: float = 0.0
    norm_deviation: float = 0.0
    """Relative deviation of the norm from the reference, low-passed."""
    field_variance: float = 0.0
    """Average of ``norm_deviation^2``."""
    dip_deviation: float = 0.0
    """Deviation (rad) of the dip from the reference's, low-passed."""
    dip_variance: float = 0.0
    """Average of ``dip_deviation^2`` (rad^2)."""
    gate: GateState = field(default_factory=GateState)


class MagnetometerSupervisor:
    """Builds the field measurement of each sample, detects disturbances, gates.

    Parameters
    ----------
    params : estimator parameters (the ``mag_*`` ones and ``gate_timeout``).
    """

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self.state = MagnetometerState(reference=FieldReference.of(params.mag_ref))

    def restart(self) -> None:
        """Forget the disturbance history, keep the reference (after a re-alignment)."""
        self.state = MagnetometerState(reference=self.state.reference)

    def set_reference(self, m_g: np.ndarray) -> None:
        """Take ``m_g`` (ENU) as the reference field (``mag_ref_from_data``)."""
        self.state.reference = FieldReference.of(m_g)

    def measurement(self, mag: np.ndarray, dt: float, estimate: AttitudeFilter,
                    rate: np.ndarray, gravity: np.ndarray | None = None,
                    gravity_variance: float = 0.0
                    ) -> tuple[FieldDirection | Heading | None, Status]:
        """The field measurement of the sample ``mag`` (body axes), or None.

        ``rate`` is the bias-corrected angular rate (rad/s), which tells whether
        a new field is seen from many directions; ``gravity`` the unit direction
        of this step's filtered specific force (body axes), None without one,
        and ``gravity_variance`` (rad^2) what the vehicle's acceleration leaves
        in that direction, per axis.
        """
        p, s = self.params, self.state
        norm = float(np.linalg.norm(mag))
        direction = np.asarray(mag, dtype=float) / norm
        up = D(estimate.mean[:3])[:, 2]
        dip = _dip_below(direction, up)
        status, inflation = self._disturbance(norm, dip, direction, estimate, rate, dt)
        if status & Status.MAG_REJECTED:
            return None, status
        white = white_equivalent(p.mag_correlation_time, dt)
        field = self._field_error_variance(norm, dt)
        dip_excess = inflation * max(0.0, self._dip_error_variance(
            direction, gravity, gravity_variance, dt) - field) * white
        variance = inflation * ((p.mag_noise_std / s.reference.norm) ** 2 + field * white)
        if p.mag_heading_only:
            heading = Heading.from_direction(direction, up, s.reference.n, variance)
            if heading is None:
                return None, status | Status.MAG_REJECTED | Status.MAG_NO_REFERENCE
            return heading, status
        d = _dip_axis(direction, up)
        R = variance * np.eye(3) + dip_excess * np.outer(d, d)
        return FieldDirection(y=direction, R=R, n=s.reference.n), status

    def _field_error_variance(self, norm: float, dt: float) -> float:
        """``sigma_f^2`` (rad^2): at least ``mag_field_error^2``, or what the norm says."""
        s = self.state
        s.norm_deviation = average_step(s.norm_deviation, norm / s.reference.norm - 1.0,
                                        NORM_LOWPASS_TIME, dt)
        s.field_variance = average_step(s.field_variance, s.norm_deviation**2,
                                        FIELD_ERROR_TIME, dt)
        return max(self.params.mag_field_error**2, 2.0 * s.field_variance)

    def _dip_error_variance(self, direction: np.ndarray, gravity: np.ndarray | None,
                            gravity_variance: float, dt: float) -> float:
        """``sigma_d^2`` (rad^2): what the dip below ``gravity``'s horizontal says (0: off).

        Less what the sensors' white noise leaves in the low-passed deviation,
        ``(1 - a) / (1 + a)`` of its one-sample variance, ``a = exp(-dt / T)``
        (``T`` = ``NORM_LOWPASS_TIME``; about all of it at 1 s steps), and less
        ``gravity_variance``, what the vehicle's acceleration turns the
        filtered force by.
        """
        p, s = self.params, self.state
        if p.mag_dip_tolerance <= 0:
            return 0.0
        if gravity is not None:
            deviation = _dip_below(direction, gravity) - s.reference.test_dip
            s.dip_deviation = average_step(s.dip_deviation, deviation, NORM_LOWPASS_TIME, dt)
            s.dip_variance = average_step(s.dip_variance, s.dip_deviation**2,
                                          FIELD_ERROR_TIME, dt)
        noise = (p.mag_noise_std / s.reference.norm) ** 2 + (p.acc_noise_std / p.g) ** 2
        keep = math.exp(-dt / NORM_LOWPASS_TIME)
        return 2.0 * max(0.0, s.dip_variance - noise * (1.0 - keep) / (1.0 + keep)
                         - gravity_variance)

    def _disturbance(self, norm: float, dip: float, direction: np.ndarray,
                     estimate: AttitudeFilter, rate: np.ndarray, dt: float
                     ) -> tuple[Status, float]:
        """Disturbance test and new-field acceptance: status bits and noise inflation."""
        p, s = self.params, self.state
        if p.mag_norm_tolerance <= 0 and p.mag_dip_tolerance <= 0:
            return Status(0), 1.0
        if not s.started:
            s.norm_dip[:] = (norm, dip)
            s.started = True
        s.norm_dip[0] = average_step(s.norm_dip[0], norm, CURRENT_TIME, dt)
        s.norm_dip[1] = average_step(s.norm_dip[1], dip, CURRENT_TIME, dt)
        current_norm, current_dip = s.norm_dip
        reference = s.reference
        if self._consistent(current_norm, current_dip, reference.test_norm, reference.test_dip):
            s.undisturbed_time += dt
            if s.undisturbed_time >= UNDISTURBED_TIME:
                s.disturbed = False
                reference.test_norm = average_step(reference.test_norm, current_norm,
                                                   REFERENCE_TIME, dt)
                reference.test_dip = average_step(reference.test_dip, current_dip,
                                                  REFERENCE_TIME, dt)
        else:
            s.undisturbed_time = 0.0
            s.disturbed = True
        status = self._new_field(current_norm, current_dip, direction, estimate, rate, dt)
        if not s.disturbed:
            s.reject_time = max(s.reject_time - 2.0 * dt, 0.0)
            return status, 1.0
        status |= Status.MAG_DISTURBED
        if s.reject_time < p.mag_reject_time_max:
            s.reject_time += dt
            return status | Status.MAG_REJECTED, 1.0
        return status, REJECTION_INFLATION

    def _new_field(self, norm: float, dip: float, direction: np.ndarray,
                   estimate: AttitudeFilter, rate: np.ndarray, dt: float) -> Status:
        """Follow the candidate new field; accept it when it has lasted. Returns its status bit."""
        p, s = self.params, self.state
        ground = D(estimate.mean[:3]).T @ direction
        if s.candidate_norm > 0 and self._consistent(norm, dip, s.candidate_norm,
                                                     s.candidate_dip):
            if float(np.linalg.norm(rate)) >= p.mag_new_field_rate:
                s.candidate_time += dt
            s.candidate_norm = average_step(s.candidate_norm, norm, REFERENCE_TIME, dt)
            s.candidate_dip = average_step(s.candidate_dip, dip, REFERENCE_TIME, dt)
            s.candidate_direction += (1.0 - math.exp(-dt / REFERENCE_TIME)) * \
                (ground - s.candidate_direction)
            if s.disturbed and s.candidate_time >= p.mag_new_field_time:
                n = s.candidate_direction / np.linalg.norm(s.candidate_direction)
                s.reference = FieldReference(n=n, norm=s.candidate_norm,
                                             test_norm=s.candidate_norm,
                                             test_dip=s.candidate_dip)
                s.disturbed = False
                s.undisturbed_time = UNDISTURBED_TIME
                s.reject_time = 0.0
                return Status.MAG_NEW_FIELD
            return Status(0)
        s.candidate_time = 0.0
        s.candidate_norm, s.candidate_dip = norm, dip
        s.candidate_direction[:] = ground
        return Status(0)

    def _consistent(self, norm: float, dip: float, ref_norm: float, ref_dip: float) -> bool:
        """Whether (norm, dip) agree with (ref_norm, ref_dip) within the tolerances."""
        p = self.params
        norm_ok = p.mag_norm_tolerance <= 0 or abs(norm - ref_norm) < p.mag_norm_tolerance * \
            ref_norm
        dip_ok = p.mag_dip_tolerance <= 0 or abs(dip - ref_dip) < p.mag_dip_tolerance
        return norm_ok and dip_ok

    def gate(self, nis: float, dt: float) -> Decision:
        """The chi-square gate on the magnetometer's NIS."""
        p = self.params
        return chi_square_gate(self.state.gate, nis, p.mag_gate, p.gate_timeout, dt,
                               Status.MAG_GATED)


def _dip_below(direction: np.ndarray, up: np.ndarray) -> float:
    """Angle (rad) of the unit ``direction`` below the plane normal to the unit ``up``."""
    return math.asin(max(-1.0, min(1.0, -float(direction @ up))))


def _dip_axis(direction: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Unit vector normal to the unit ``direction`` in its vertical plane (zero if vertical)."""
    along = float(np.sum(up * direction))  # summed in order, as the C sums them
    axis = up - along * direction
    length = math.sqrt(float(np.sum(axis * axis)))
    return axis / length if length > DIP_AXIS_MIN else np.zeros(3)


def _dip(n: np.ndarray) -> float:
    """Dip (rad, positive downwards) of the unit direction ``n`` (ENU)."""
    return _dip_below(n, np.array([0.0, 0.0, 1.0]))
