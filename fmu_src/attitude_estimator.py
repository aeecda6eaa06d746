"""AttitudeEstimator.fmu: the estimator library behind the FMI 2.0 interface of INTERFACE.md.

``doStep(t, h)`` is ``estimator.Estimator.step`` with the inputs set at
``t``: the accelerometer and magnetometer update at ``t``, then propagation
to ``t + h`` with the gyro sample held; the outputs after it describe
``t + h``. ``exitInitializationMode`` validates the parameters and aligns
from the inputs set during initialisation when ``init_from_data`` is on.
"""

from __future__ import annotations

from dataclasses import fields
from operator import attrgetter
from typing import Any

import numpy as np
from fmu_support import DocumentedSlave, logged
from pythonfmu import DefaultExperiment

from estimator import FILTERS, OUTPUT_NAMES, Estimator, EstimatorParams, ParameterError

_DEFAULTS = EstimatorParams()
_INPUTS = tuple(f"{sensor}_{axis}" for sensor in ("gyro", "acc", "mag") for axis in "xyz")
_read_inputs = attrgetter(*_INPUTS)
#: ``EstimatorParams`` vectors and the FMU scalar parameters they are made of.
_VECTORS = {
    "mag_ref": ("mag_ref_x", "mag_ref_y", "mag_ref_z"),
    "attitude0": ("phi0", "theta0", "psi0"),
    "bias0": ("bias0_x", "bias0_y", "bias0_z"),
}
#: ``EstimatorParams`` fields that are FMU parameters of the same name.
_SCALARS = tuple(f.name for f in fields(EstimatorParams) if f.name not in {*_VECTORS, "filter"})


class AttitudeEstimator(DocumentedSlave):
    """Attitude (Euler 1-2-3) and gyro-bias estimator: CDEKF, CDUKF or CDEnKF."""

    author = "drone-attitude-fmu contributors"
    description = (
        "Attitude (Euler angles 1-2-3) and gyro-bias estimation from gyro, accelerometer and "
        "magnetometer by a continuous-discrete EKF, UKF or EnKF"
    )
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=60.0, step_size=0.01)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._estimator: Estimator | None = None
        self._declare_inputs()
        self._declare_outputs()
        self._declare_parameters()

    def _declare_inputs(self) -> None:
        for axis in "xyz":
            setattr(self, f"gyro_{axis}", 0.0)
            self.add("input", f"gyro_{axis}", f"Rate gyro sample, body {axis} axis", "rad/s")
        for axis in "xyz":
            setattr(self, f"acc_{axis}", 0.0)
            self.add("input", f"acc_{axis}",
                     f"Accelerometer sample (specific force), body {axis} axis", "m/s2")
        for axis in "xyz":
            setattr(self, f"mag_{axis}", 0.0)
            self.add("input", f"mag_{axis}", f"Magnetometer sample, body {axis} axis", "uT")
        self.acc_valid = True
        self.add("input", "acc_valid", "False skips the accelerometer update at this step")
        self.mag_valid = True
        self.add("input", "mag_valid", "False skips the magnetometer update at this step")

    def _declare_outputs(self) -> None:
        angles = (("phi", "roll (1st rotation, about x), in (-pi, pi]"),
                  ("theta", "pitch (2nd rotation, about y), in [-pi/2, pi/2]"),
                  ("psi", "yaw (3rd rotation, about z), in (-pi, pi]"))
        for name, meaning in angles:
            setattr(self, name, 0.0)
            self.add("output", name, f"Euler angle 1-2-3 of body w.r.t. ground: {meaning}", "rad")
        for axis in "xyz":
            setattr(self, f"bias_{axis}", 0.0)
            self.add("output", f"bias_{axis}", f"Gyro bias estimate, body {axis} axis", "rad/s")
        for name, _ in angles:
            setattr(self, f"std_{name}", 0.0)
            self.add("output", f"std_{name}", f"One-sigma of the {name} estimate", "rad")
        for axis in "xyz":
            setattr(self, f"std_bias_{axis}", 0.0)
            self.add("output", f"std_bias_{axis}", f"One-sigma of the bias_{axis} estimate",
                     "rad/s")
        self.nis = 0.0
        self.add("output", "nis", "Normalised innovation squared of the last update (0 when none)",
                 "1")
        self.status = 0
        self.add("output", "status", "Bit set: 1 acc rejected, 2 mag rejected, 4 input not "
                 "finite (skipped), 8 near the Euler singularity, 16 filter re-initialized")

    def _declare_parameters(self) -> None:
        d = _DEFAULTS
        self.filter = FILTERS.index(d.filter) + 1
        self.add("parameter", "filter", "Filter: 1 CDEKF, 2 CDUKF, 3 CDEnKF")
        reals = (
            ("gyro_noise_density", d.gyro_noise_density, "rad/s/sqrt(Hz)",
             "Gyro noise: sqrt of the PSD of w_gy (> 0)"),
            ("gyro_bias_drift", d.gyro_bias_drift, "rad/s2/sqrt(Hz)",
             "Gyro bias random walk: sqrt of the PSD of w_d (> 0)"),
            ("acc_noise_std", d.acc_noise_std, "m/s2", "Accelerometer one-sample sigma (> 0)"),
            ("mag_noise_std", d.mag_noise_std, "uT", "Magnetometer one-sample sigma (> 0)"),
            ("g", d.g, "m/s2", "Gravity magnitude (> 0)"),
            *((f"mag_ref_{a}", v, "uT", f"Local magnetic field m_g, ground (ENU) {a} component")
              for a, v in zip("xyz", d.mag_ref, strict=True)),
        )
        self._add_reals(reals)
        self.mag_ref_from_data = d.mag_ref_from_data
        self.add("parameter", "mag_ref_from_data", "Take dip and magnitude of m_g from the first "
                 "samples; north = horizontal field direction")
        self.init_from_data = d.init_from_data
        self.add("parameter", "init_from_data",
                 "Align the initial attitude from the first accelerometer and magnetometer samples")
        self._add_reals((
            *((name, v, "rad", f"Initial {name[:-1]} when not aligned from data")
              for name, v in zip(("phi0", "theta0", "psi0"), d.attitude0, strict=True)),
            *((f"bias0_{a}", v, "rad/s", f"Initial gyro bias, body {a} axis")
              for a, v in zip("xyz", d.bias0, strict=True)),
            ("std_att0", d.std_att0, "rad", "Initial one-sigma of each Euler angle (> 0)"),
            ("std_bias0", d.std_bias0, "rad/s", "Initial one-sigma of each bias component (> 0)"),
            ("max_substep", d.max_substep, "s", "Longest integration substep (> 0)"),
        ))
        self.ensemble_size = d.ensemble_size
        self.add("parameter", "ensemble_size", "CDEnKF members (>= 2)")
        self.seed = d.seed
        self.add("parameter", "seed", "Seed of the CDEnKF random generator (>= 0)")
        self._add_reals((
            ("ukf_alpha", d.ukf_alpha, "1", "Unscented transform spread alpha, in (0, 1]"),
            ("ukf_beta", d.ukf_beta, "1", "Unscented transform prior-knowledge beta (>= 0)"),
            ("ukf_kappa", d.ukf_kappa, "1", "Unscented transform kappa (> -6)"),
            ("acc_gate", d.acc_gate, "1", "Chi-square threshold on the accelerometer NIS "
             "(3 dof); above it the sample is skipped (>= 0, 0 off)"),
            ("acc_norm_tolerance", d.acc_norm_tolerance, "m/s2", "Largest deviation of the "
             "specific-force norm from g for the accelerometer to be used (>= 0, 0 off)"),
            ("acc_adapt_time", d.acc_adapt_time, "s", "Time constant of the accelerometer's "
             "adaptive noise, estimated from the innovations (>= 0, 0 off)"),
            ("mag_gate", d.mag_gate, "1", "Chi-square threshold on the magnetometer NIS "
             "(3 dof, 1 with mag_heading_only); above it the sample is skipped (>= 0, 0 off)"),
            ("mag_norm_tolerance", d.mag_norm_tolerance, "1", "Largest relative deviation of "
             "the field norm from |m_g| for the magnetometer to be used (>= 0, 0 off)"),
            ("mag_dip_tolerance", d.mag_dip_tolerance, "rad", "Largest deviation of the dip "
             "angle from that of m_g for the magnetometer to be used, in [0, pi/2], 0 off"),
            ("gate_timeout", d.gate_timeout, "s", "After this long gated out, a sensor is used "
             "again with inflated noise (>= 0)"),
        ))
        self.mag_heading_only = d.mag_heading_only
        self.add("parameter", "mag_heading_only",
                 "The magnetometer corrects the heading only, never roll and pitch")

    def _add_reals(self, table) -> None:
        for name, value, unit, description in table:
            setattr(self, name, float(value))
            self.add("parameter", name, description, unit)

    def params(self) -> EstimatorParams:
        """The parameter values as ``EstimatorParams`` (raises ``ParameterError``)."""
        if self.filter not in range(1, len(FILTERS) + 1):
            raise ParameterError("filter", f"1, 2 or 3 ({', '.join(FILTERS)})", self.filter)
        values = {name: getattr(self, name) for name in _SCALARS}
        for name, parts in _VECTORS.items():
            values[name] = tuple(getattr(self, part) for part in parts)
        return EstimatorParams(filter=FILTERS[self.filter - 1], **values)

    def _samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """gyro, acc, mag inputs as arrays (one conversion, three views)."""
        u = np.array(_read_inputs(self), dtype=float)
        return u[:3], u[3:6], u[6:]

    def _publish(self, output) -> None:
        # Plain attributes (no properties): one dict update instead of 14 setattr calls.
        self.__dict__.update(zip(OUTPUT_NAMES, output.values(), strict=True))

    @logged
    def exit_initialization_mode(self) -> None:
        self._estimator = Estimator(self.params())
        _, acc, mag = self._samples()
        self._publish(self._estimator.initialize(acc, mag, self.acc_valid, self.mag_valid))

    @logged
    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._estimator is None:
            raise RuntimeError("doStep before exitInitializationMode")
        gyro, acc, mag = self._samples()
        self._publish(
            self._estimator.step(gyro, acc, mag, step_size, self.acc_valid, self.mag_valid)
        )
        return True

    def get_model_state(self) -> Any:
        return None if self._estimator is None else self._estimator.get_state()

    def set_model_state(self, state: Any) -> None:
        if state is None:
            self._estimator = None
            return
        self._estimator = Estimator(self.params())
        self._estimator.set_state(state)
