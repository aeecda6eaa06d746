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
"""s; low-pass of the relative norm deviation (removes the sensor's white noise)."""
FIELD_ERROR_TIME = 3.0
"""s; averaging time of the squared norm deviation (the field error estimate)."""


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
                    rate: np.ndarray) -> tuple[FieldDirection | Heading | None, Status]:
        """The field measurement of the sample ``mag`` (body axes), or None.

        ``rate`` is the bias-corrected angular rate (rad/s), which tells whether
        a new field is seen from many directions.
        """
        p, s = self.params, self.state
        norm = float(np.linalg.norm(mag))
        direction = np.asarray(mag, dtype=float) / norm
        up = D(estimate.mean[:3])[:, 2]
        dip = _dip_below(direction, up)
        status, inflation = self._disturbance(norm, dip, direction, estimate, rate, dt)
        if status & Status.MAG_REJECTED:
            return None, status
        variance = inflation * (
            (p.mag_noise_std / s.reference.norm) ** 2
            + self._field_error_variance(norm, dt) * white_equivalent(p.mag_correlation_time,
                                                                          dt))
        if p.mag_heading_only:
            heading = Heading.from_direction(direction, up, s.reference.n, variance)
            if heading is None:
                return None, status | Status.MAG_REJECTED | Status.MAG_NO_REFERENCE
            return heading, status
        return FieldDirection(y=direction, R=variance * np.eye(3), n=s.reference.n), status

    def _field_error_variance(self, norm: float, dt: float) -> float:
        """``sigma_f^2`` (rad^2): at least ``mag_field_error^2``, or what the norm says."""
        s = self.state
        s.norm_deviation = average_step(s.norm_deviation, norm / s.reference.norm - 1.0,
                                        NORM_LOWPASS_TIME, dt)
        s.field_variance = average_step(s.field_variance, s.norm_deviation**2,
                                        FIELD_ERROR_TIME, dt)
        return max(self.params.mag_field_error**2, 2.0 * s.field_variance)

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


def _dip(n: np.ndarray) -> float:
    """Dip (rad, positive downwards) of the unit direction ``n`` (ENU)."""
    return _dip_below(n, np.array([0.0, 0.0, 1.0]))
