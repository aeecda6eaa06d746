"""The online estimator: one filter driven by the timing rule of ``INTERFACE.md``.

``Estimator.step(gyro, acc, mag, dt)`` is exactly what the FMU's ``doStep(t, dt)``
does with the samples at ``t``:

1. the accelerometer and magnetometer samples at ``t`` update the estimate
   (or align it, the first time, when ``init_from_data`` is set);
2. the estimate is propagated to ``t + dt`` with the gyro sample at ``t`` held,
   after correcting the previous step's rotation from its held gyro sample to
   the gyro interpolated linearly between that sample and this one: the body
   rotation ``-(u_k - u_{k-1}) dt_{k-1} / 2``. This removes the half-step lag
   of a zero-order hold (about 0.3 deg at 60 deg/s and 100 Hz) at no extra
   propagation cost; the correction lands one update late, which changes the
   update by a fraction ``K H`` of a rotation of order ``dot(omega) dt^2``.

The returned ``Output`` is therefore the estimate at ``t + dt`` given the
samples up to ``t``. Unusable samples are skipped and flagged in ``status``;
nothing non-finite ever reaches the filter.

Lost-track recovery: when, for more than ``gate_timeout`` seconds without a
break, the accelerometer's raw NIS (its noise not inflated) exceeds
``acc_gate`` and the magnetometer is rejected (or past its gate timeout),
while both norms are plausible, the estimate itself is wrong and
overconfident: e.g. after gyro samples at full scale (35 rad/s for 10 ms is a
20 deg rotation). Neither the adaptive accelerometer noise, which reads the
tilt error as an acceleration, nor the gate timeout's inflated-noise updates,
whose gain shrinks as the innovation grows, can fix that, and the dip test
keeps the magnetometer out. So the attitude is re-aligned from the current
samples (TRIAD, one-sigma ``std_att0``), the bias estimate and its covariance
kept, and ``Status.REINITIALIZED`` is set. One sensor disagreeing alone
(acceleration, magnetic disturbance) never triggers it. Saturated (full-scale)
gyro samples are not detected as such: they are used as they are (no status
bit), and this recovery limits how long they leave the estimate wrong
(about ``gate_timeout`` plus a few seconds).

The sensor tests before each update (gates, norm and dip checks) are in
``gating.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .alignment import reference_from_data, triad
from .base import AttitudeFilter
from .ekf import CDEKF
from .enkf import CDEnKF
from .gating import SensorGates, inflate
from .innovation import ACC_ROWS, MAG_ROWS, in_rows
from .model import AttitudeModel, HeadingMeasurement
from .params import CHI2_999_3DOF, EstimatorParams
from .status import Status
from .ukf import CDUKF

STATE_NAMES = ("phi", "theta", "psi", "bias_x", "bias_y", "bias_z")
OUTPUT_NAMES = STATE_NAMES + tuple(f"std_{name}" for name in STATE_NAMES) + ("nis", "status")

#: Distance from theta = +-90 deg (rad) below which ``Status.NEAR_SINGULARITY`` is set.
SINGULARITY_MARGIN = math.radians(5.0)


@dataclass(frozen=True)
class Output:
    """One estimate, as the FMU reports it.

    Attributes
    ----------
    x : ``[phi, theta, psi]`` (rad, canonical ranges) and ``[bias_x, bias_y, bias_z]`` (rad/s).
    P : covariance of ``x`` (6 x 6).
    nis : normalised innovation squared of this step's update (0 when none).
    status : ``Status`` bits of this step.
    """

    x: np.ndarray
    P: np.ndarray
    nis: float
    status: int

    @property
    def std(self) -> np.ndarray:
        """One-sigma of each entry of ``x``."""
        return np.sqrt(np.diag(self.P))

    def as_dict(self) -> dict[str, float | int]:
        """The FMU output variables by name."""
        return dict(zip(OUTPUT_NAMES, self.values(), strict=True))

    def values(self) -> list[float | int]:
        """The FMU output values in ``OUTPUT_NAMES`` order (Python floats, status an int)."""
        return [*self.x.tolist(), *self.std.tolist(), float(self.nis), int(self.status)]


def make_filter(params: EstimatorParams, model: AttitudeModel) -> AttitudeFilter:
    """The filter named by ``params.filter``, configured from ``params``."""
    if params.filter == "ekf":
        return CDEKF(model, params.max_substep)
    if params.filter == "ukf":
        return CDUKF(
            model, params.max_substep,
            alpha=params.ukf_alpha, beta=params.ukf_beta, kappa=params.ukf_kappa,
        )
    return CDEnKF(model, params.max_substep, ensemble_size=params.ensemble_size, seed=params.seed)


def _usable(sample: np.ndarray, valid: bool, rejected: Status) -> tuple[bool, Status]:
    """Whether a vector sample can be used, and the status bit that explains why not."""
    if not valid:
        return False, Status(0)
    if not np.all(np.isfinite(sample)):
        return False, Status.INPUT_NOT_FINITE
    if not np.any(sample):
        return False, rejected
    return True, Status(0)


class Estimator:
    """Attitude and gyro-bias estimator following the FMU timing contract.

    Parameters
    ----------
    params : validated ``EstimatorParams``.
    """

    def __init__(self, params: EstimatorParams) -> None:
        self.params = params
        self.reset()

    def reset(self) -> None:
        """Return to the state right after construction."""
        p = self.params
        model = AttitudeModel(
            gyro_noise_density=p.gyro_noise_density,
            gyro_bias_drift=p.gyro_bias_drift,
            acc_noise_std=p.acc_noise_std,
            mag_noise_std=p.mag_noise_std,
            g=p.g,
            mag_ref=p.mag_ref,
        )
        self.filter = make_filter(p, model)
        self.filter.reset(self._initial_state(p.attitude0), self._initial_covariance())
        self._needs_alignment = p.init_from_data
        self._needs_reference = p.mag_ref_from_data
        self._u_prev: np.ndarray | None = None
        self._dt_prev = 0.0
        self.gates = SensorGates(p)
        self._lost_time = 0.0  # s, both sensors rejected by the estimate-based tests
        self._acc_raw_nis = 0.0  # NIS of this step's accelerometer rows, noise not inflated
        self.output = self._output(0.0, Status(0))

    def _initial_state(self, attitude: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(attitude, dtype=float), self.params.bias0])

    def _initial_covariance(self) -> np.ndarray:
        p = self.params
        return np.diag([p.std_att0**2] * 3 + [p.std_bias0**2] * 3)

    def initialize(
        self, acc: np.ndarray, mag: np.ndarray, acc_valid: bool = True, mag_valid: bool = True
    ) -> Output:
        """Use the samples at the start time (FMU ``exitInitializationMode``).

        Aligns from them when ``init_from_data`` (or takes the field reference
        when ``mag_ref_from_data``) and they are usable; otherwise that waits for
        the first usable pair in ``step``. Returns the estimate at the start time.
        """
        acc, mag = np.asarray(acc, dtype=float), np.asarray(mag, dtype=float)
        acc_ok, status = _usable(acc, acc_valid, Status(0))
        mag_ok, mag_status = _usable(mag, mag_valid, Status(0))
        if acc_ok and mag_ok:
            status = self._align(acc, mag)
        self.output = self._output(0.0, status | mag_status)
        return self.output

    def _align(self, acc: np.ndarray, mag: np.ndarray) -> Status:
        """Take the field reference and/or the attitude from one usable sample pair."""
        if self._needs_reference:
            self.filter.model = self.filter.model.with_reference(reference_from_data(acc, mag))
            self._needs_reference = False
        if not self._needs_alignment:
            return Status(0)
        self._needs_alignment = False
        attitude = triad(acc, mag, self.filter.model.n)
        self.filter.reset(self._initial_state(attitude), self._initial_covariance())
        return Status.REINITIALIZED

    def step(
        self,
        gyro: np.ndarray,
        acc: np.ndarray,
        mag: np.ndarray,
        dt: float,
        acc_valid: bool = True,
        mag_valid: bool = True,
    ) -> Output:
        """Process the samples at ``t`` and return the estimate at ``t + dt``.

        Parameters
        ----------
        gyro : rad/s, body axes.
        acc : m/s^2 (specific force), body axes.
        mag : magnetometer unit (uT), body axes.
        dt : s, time to the next communication point (> 0).
        acc_valid, mag_valid : false skips that sensor's update.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
        gyro, acc, mag = (np.asarray(v, dtype=float) for v in (gyro, acc, mag))
        status = Status(0)

        if np.all(np.isfinite(gyro)):
            u = gyro
        else:
            status |= Status.INPUT_NOT_FINITE
            u = self._u_prev if self._u_prev is not None else self.filter.mean[3:].copy()

        acc_ok, acc_status = _usable(acc, acc_valid, Status.ACC_REJECTED)
        mag_ok, mag_status = _usable(mag, mag_valid, Status.MAG_REJECTED)
        status |= acc_status | mag_status
        nis = 0.0
        if (self._needs_alignment or self._needs_reference) and acc_ok and mag_ok:
            status |= self._align(acc, mag)
        rotation = None
        if not status & Status.REINITIALIZED:
            if mag_ok and self._needs_reference:
                mag_ok, status = False, status | Status.MAG_REJECTED
            nis, gate_status = self._update(acc, mag, acc_ok, mag_ok, dt)
            status |= gate_status
            if self._u_prev is not None:
                rotation = -(u - self._u_prev) * (self._dt_prev / 2.0)
            if self._lost(acc, mag, acc_ok, mag_ok, gate_status, dt):
                status |= self._realign(acc, mag)
                rotation = None

        self.filter.predict(u, dt, rotation)
        self._u_prev, self._dt_prev = u, dt
        self.output = self._output(nis, status)
        return self.output

    def _lost(
        self, acc: np.ndarray, mag: np.ndarray, acc_ok: bool, mag_ok: bool, gate_status: Status,
        dt: float,
    ) -> bool:
        """Whether both sensors have disagreed with the estimate for ``gate_timeout`` s."""
        p = self.params
        plausible = (acc_ok and mag_ok and self.gates.acc_plausible(acc)
                     and self.gates.mag_norm_plausible(mag, self.filter.model.m_norm))

        # The accelerometer's own noise inflation (acc_adapt_time) may keep it within its gate,
        # so its disagreement is judged on the raw NIS; the magnetometer's on its rejection
        # (or its being past the gate timeout, used with inflated noise).
        acc_disagrees = self._acc_raw_nis > (p.acc_gate if p.acc_gate > 0 else CHI2_999_3DOF)
        mag_disagrees = bool(gate_status & Status.MAG_REJECTED) or (
            0 < p.gate_timeout <= self.gates.gated_time["mag"])
        if not (plausible and acc_disagrees and mag_disagrees):
            self._lost_time = 0.0
            return False
        self._lost_time += dt
        return self._lost_time > p.gate_timeout

    def _realign(self, acc: np.ndarray, mag: np.ndarray) -> Status:
        """Attitude from TRIAD with ``std_att0``; bias estimate and its covariance kept.

        (Resetting the bias covariance to ``std_bias0`` as well made the filter
        converge again from scratch: over 20 deg of error with 1 s steps.)
        """
        x, P = self.filter.mean, self.filter.covariance
        P0 = self._initial_covariance()
        P0[3:, 3:] = P[3:, 3:]
        attitude = triad(acc, mag, self.filter.model.n)
        self.filter.reset(np.concatenate([attitude, x[3:]]), P0)
        self.gates.gated_time = {"acc": 0.0, "mag": 0.0}
        self._lost_time = 0.0
        return Status.REINITIALIZED

    def _update(
        self, acc: np.ndarray, mag: np.ndarray, acc_ok: bool, mag_ok: bool, dt: float
    ) -> tuple[float, Status]:
        """Test the samples, update with those that pass; returns the NIS and the status bits."""
        p, model = self.params, self.filter.model
        status = Status(0)
        self._acc_raw_nis = 0.0
        if acc_ok and not self.gates.acc_plausible(acc):
            acc_ok, status = False, status | Status.ACC_REJECTED
        heading = None
        if mag_ok and not self.gates.mag_plausible(mag, self.filter):
            mag_ok, status = False, status | Status.MAG_REJECTED
        if mag_ok and p.mag_heading_only:
            heading = HeadingMeasurement.from_sample(model, self.filter.mean[:3], mag)
            mag_ok = False
            if heading is None:
                status |= Status.MAG_REJECTED
        rows = np.concatenate([ACC_ROWS if acc_ok else [], MAG_ROWS if mag_ok else []]).astype(int)
        nis = 0.0
        if len(rows):
            innovation = self.filter.innovation(model.measurement(acc, mag), rows)
            blocks = [("acc", ACC_ROWS, p.acc_gate, Status.ACC_REJECTED)] if acc_ok else []
            if mag_ok:
                blocks.append(("mag", MAG_ROWS, p.mag_gate, Status.MAG_REJECTED))
            keep = np.ones(len(rows), bool)
            factor = np.ones(len(rows))
            if acc_ok:
                self._acc_raw_nis = innovation.block_nis(ACC_ROWS)  # before any inflation
            if acc_ok and p.acc_adapt_time > 0:
                factor[in_rows(rows, ACC_ROWS)] = self.gates.acc_noise_factor(innovation, dt)
                innovation = inflate(innovation, factor)
            for sensor, sensor_rows, gate, bit in blocks:
                in_block = in_rows(rows, sensor_rows)
                used, inflation = self.gates.test(sensor, innovation.block_nis(sensor_rows), gate,
                                                  dt)
                keep &= ~in_block | used
                factor[in_block] = inflation
                status |= Status(0) if used else bit
            if keep.any():
                innovation = inflate(innovation.select(keep), factor[keep])
                self.filter.correct(innovation)
                nis += innovation.nis
        if heading is not None:
            innovation = self.filter.innovation_of(heading)
            used, inflation = self.gates.test("mag", innovation.nis, p.mag_gate, dt)
            if used:
                innovation = inflate(innovation, np.array([inflation]))
                self.filter.correct(innovation)
                nis += innovation.nis
            else:
                status |= Status.MAG_REJECTED
        return nis, status

    def _output(self, nis: float, status: Status) -> Output:
        x = self.filter.mean.copy()
        if math.pi / 2 - abs(x[1]) < SINGULARITY_MARGIN:
            status |= Status.NEAR_SINGULARITY
        return Output(x=x, P=self.filter.covariance.copy(), nis=nis, status=int(status))

    def get_state(self) -> dict[str, Any]:
        """Everything the estimator remembers (JSON-serialisable)."""
        return {
            "filter": self.filter.get_state(),
            "mag_ref": list(self.filter.model.mag_ref),
            "needs_alignment": self._needs_alignment,
            "needs_reference": self._needs_reference,
            "u_prev": None if self._u_prev is None else self._u_prev.tolist(),
            "dt_prev": self._dt_prev,
            "gates": self.gates.get_state(),
            "lost_time": self._lost_time,
            "output": {
                "x": self.output.x.tolist(), "P": self.output.P.tolist(),
                "nis": self.output.nis, "status": self.output.status,
            },
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what ``get_state`` returned."""
        self.filter.model = self.filter.model.with_reference(state["mag_ref"])
        self.filter.set_state(state["filter"])
        self._needs_alignment = state["needs_alignment"]
        self._needs_reference = state["needs_reference"]
        self._u_prev = None if state["u_prev"] is None else np.array(state["u_prev"])
        self._dt_prev = state["dt_prev"]
        self.gates.set_state(state["gates"])
        self._lost_time = float(state.get("lost_time", 0.0))
        out = state["output"]
        self.output = Output(
            x=np.array(out["x"]), P=np.array(out["P"]), nis=out["nis"], status=out["status"]
        )
