"""Estimator parameters: what a user tunes, SI units, validated at construction.

The field names are the FMU parameter names of ``INTERFACE.md`` (vectors are
tuples here and split into ``_x/_y/_z`` scalars in the FMU).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, fields
from typing import Any

FILTERS = ("ekf", "ukf", "enkf")
"""Filter names; the FMU's integer ``filter`` parameter is 1 + the index here."""

# Defaults describe the same sensor as the plant's defaults (PROBLEM.md):
# gyro 0.001 rad/s per sample at 100 Hz = 1e-4 rad/s/sqrt(Hz); bias random walk
# 1e-6 rad/s per sample at 100 Hz = 1e-5 rad/s^2/sqrt(Hz).
DEFAULT_MAG_REF = (0.0, 20.0, -45.0)

# Chi-square quantiles (scipy.stats.chi2.ppf, written out: the package imports only numpy).
CHI2_999_1DOF = 10.827566170662733
"""``chi2.ppf(0.999, 1)``: 0.1% of consistent one-row innovations exceed it."""
CHI2_999_3DOF = 16.26623619623813
"""``chi2.ppf(0.999, 3)``: 0.1% of consistent three-row innovations exceed it."""


class ParameterError(ValueError):
    """An estimator parameter is outside its valid range.

    The message names the parameter, the valid range and the value found.
    """

    def __init__(self, name: str, valid: str, value: Any) -> None:
        super().__init__(f"{name} must be {valid}, got {value!r}")
        self.name = name


@dataclass(frozen=True, kw_only=True)
class EstimatorParams:
    """Parameters of the attitude estimator.

    Attributes
    ----------
    filter : "ekf" (CDEKF), "ukf" (CDUKF) or "enkf" (CDEnKF).
    gyro_noise_density : rad/s/sqrt(Hz), sqrt of the PSD of the gyro noise.
    gyro_bias_drift : rad/s^2/sqrt(Hz), sqrt of the PSD of the bias random walk.
    acc_noise_std : m/s^2, one-sample sigma of the accelerometer noise.
    mag_noise_std : uT (the magnetometer's unit), one-sample sigma.
    g : m/s^2, gravity magnitude.
    mag_ref : uT, local field ``m_g`` in ground (ENU) components.
    mag_ref_from_data : take dip and magnitude of ``m_g`` from the first usable
        accelerometer and magnetometer samples (north = horizontal field).
    init_from_data : align the initial attitude from the first usable
        accelerometer and magnetometer samples (TRIAD).
    attitude0 : rad, initial (phi, theta, psi) when not aligned from data.
    bias0 : rad/s, initial gyro bias (body axes).
    std_att0 : rad, initial one-sigma of each Euler angle.
    std_bias0 : rad/s, initial one-sigma of each bias component.
    max_substep : s, longest integration substep.
    ensemble_size : CDEnKF members.
    seed : seed of the CDEnKF's random generator.
    ukf_alpha, ukf_beta, ukf_kappa : unscented transform scaling (Wan & van der Merwe).
    acc_gate : chi-square threshold (3 dof) on the NIS of the accelerometer rows;
        a sample above it is not used (``Status.ACC_REJECTED``). 0 disables.
    acc_norm_tolerance : m/s^2; a sample whose norm differs from ``g`` by more
        is not used (the vehicle accelerates). 0 disables.
    acc_adapt_time : s, time constant of the estimate of the accelerometer's excess
        noise (the vehicle's acceleration), taken from the innovations and added to
        ``acc_noise_std^2`` (the gate applies to the inflated noise). 0 disables.
    mag_gate : chi-square threshold on the NIS of the magnetometer update
        (3 dof; with ``mag_heading_only`` the update has 1 dof, and
        ``CHI2_999_1DOF`` is the matching value). 0 disables.
    mag_norm_tolerance : fraction; a sample whose norm differs from ``|m_g|``
        by more than this fraction of ``|m_g|`` is not used. 0 disables.
    mag_dip_tolerance : rad; a sample whose angle to the estimated vertical
        differs from that of ``m_g`` by more is not used. 0 disables.
    mag_heading_only : the magnetometer corrects only the heading (the rotation
        about the vertical), never roll and pitch.
    gate_timeout : s; after a sensor has been gated out by its chi-square test
        for this long without a break, its samples are used again with their
        noise inflated until the NIS equals the gate (a bounded correction), so
        a filter that went wrong cannot lock its sensors out for ever. 0 makes
        every gate soft (always inflate, never reject).
    """

    filter: str = "ekf"
    gyro_noise_density: float = 1e-4
    gyro_bias_drift: float = 1e-5
    acc_noise_std: float = 0.05
    mag_noise_std: float = 0.5
    g: float = 9.81
    mag_ref: tuple[float, float, float] = DEFAULT_MAG_REF
    mag_ref_from_data: bool = False
    init_from_data: bool = True
    attitude0: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias0: tuple[float, float, float] = (0.0, 0.0, 0.0)
    std_att0: float = math.radians(10.0)
    std_bias0: float = 0.05
    max_substep: float = 0.01
    ensemble_size: int = 100
    seed: int = 0
    ukf_alpha: float = 1.0
    ukf_beta: float = 2.0
    ukf_kappa: float = 0.0
    acc_gate: float = CHI2_999_3DOF
    acc_norm_tolerance: float = 1.0
    acc_adapt_time: float = 0.3
    mag_gate: float = CHI2_999_3DOF
    mag_norm_tolerance: float = 0.1
    mag_dip_tolerance: float = math.radians(5.0)
    mag_heading_only: bool = False
    gate_timeout: float = 1.0

    def gating_disabled(self) -> EstimatorParams:
        """A copy with every sensor test off: the plain filter of ``PROBLEM.md``."""
        return self.replace(
            acc_gate=0.0, acc_norm_tolerance=0.0, acc_adapt_time=0.0, mag_gate=0.0,
            mag_norm_tolerance=0.0, mag_dip_tolerance=0.0, mag_heading_only=False,
        )

    def __post_init__(self) -> None:
        _validate(self)

    def replace(self, **changes: Any) -> EstimatorParams:
        """A copy with some fields changed (validated; unknown names rejected)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise TypeError(f"unknown estimator parameter(s): {', '.join(sorted(unknown))}")
        return EstimatorParams(**{**asdict(self), **changes})


def _finite(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _integer(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _check_positive(p: EstimatorParams, name: str) -> None:
    value = getattr(p, name)
    if not (_finite(value) and value > 0):
        raise ParameterError(name, "a finite number > 0", value)


def _check_vector(p: EstimatorParams, name: str) -> tuple[float, float, float]:
    value = getattr(p, name)
    if not (len(value) == 3 and all(_finite(v) for v in value)):
        raise ParameterError(name, "three finite numbers", value)
    return value


def _validate(p: EstimatorParams) -> None:
    if p.filter not in FILTERS:
        raise ParameterError("filter", f"one of {FILTERS}", p.filter)
    for name in (
        "gyro_noise_density",
        "gyro_bias_drift",
        "acc_noise_std",
        "mag_noise_std",
        "g",
        "std_att0",
        "std_bias0",
        "max_substep",
    ):
        _check_positive(p, name)
    mx, my, mz = _check_vector(p, "mag_ref")
    norm = math.sqrt(mx * mx + my * my + mz * mz)
    if not p.mag_ref_from_data and not math.hypot(mx, my) > 1e-3 * norm:
        raise ParameterError(
            "mag_ref", "a field with a horizontal component (heading is unobservable)", p.mag_ref
        )
    phi0, theta0, psi0 = _check_vector(p, "attitude0")
    if not abs(theta0) <= math.pi / 2:
        raise ParameterError("theta0", "in [-pi/2, pi/2] rad", theta0)
    for name, value in (("phi0", phi0), ("psi0", psi0)):
        if not abs(value) <= math.pi:
            raise ParameterError(name, "in [-pi, pi] rad", value)
    _check_vector(p, "bias0")
    if not (_integer(p.ensemble_size) and 2 <= p.ensemble_size <= 100_000):
        raise ParameterError("ensemble_size", "an integer in [2, 100000]", p.ensemble_size)
    if not (_integer(p.seed) and 0 <= p.seed < 2**63):
        raise ParameterError("seed", "an integer in [0, 2**63)", p.seed)
    if not (_finite(p.ukf_alpha) and 0 < p.ukf_alpha <= 1):
        raise ParameterError("ukf_alpha", "in (0, 1]", p.ukf_alpha)
    if not (_finite(p.ukf_beta) and p.ukf_beta >= 0):
        raise ParameterError("ukf_beta", "a finite number >= 0", p.ukf_beta)
    if not (_finite(p.ukf_kappa) and p.ukf_kappa > -6):
        raise ParameterError("ukf_kappa", "a finite number > -6 (n + kappa > 0)", p.ukf_kappa)
    for name in (
        "acc_gate", "acc_norm_tolerance", "acc_adapt_time", "mag_gate", "mag_norm_tolerance"
    ):
        value = getattr(p, name)
        if not (_finite(value) and value >= 0):
            raise ParameterError(name, "a finite number >= 0 (0 disables)", value)
    if not (_finite(p.gate_timeout) and p.gate_timeout >= 0):
        raise ParameterError("gate_timeout", "a finite number >= 0 s", p.gate_timeout)
    if not (_finite(p.mag_dip_tolerance) and 0 <= p.mag_dip_tolerance <= math.pi / 2):
        raise ParameterError("mag_dip_tolerance", "in [0, pi/2] rad (0 disables)",
                             p.mag_dip_tolerance)
    for name in ("mag_ref_from_data", "init_from_data", "mag_heading_only"):
        if not isinstance(getattr(p, name), bool):
            raise ParameterError(name, "True or False", getattr(p, name))
