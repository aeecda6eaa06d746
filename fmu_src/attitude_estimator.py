"""AttitudeEstimator.fmu: the estimator library behind the FMI 2.0 interface of INTERFACE.md.

The variables are ``estimator.variables.VARIABLES``, declared in one loop.
``doStep(t, h)`` is ``Estimator.step`` with the inputs set at
``t``: the accelerometer and magnetometer update at ``t``, then propagation
to ``t + h`` with the gyro sample held; the outputs after it describe
``t + h``. ``exitInitializationMode`` validates the parameters and aligns
from the inputs set during initialisation when ``init_from_data`` is on.
It steps in the estimator's C core (``estimator.engine.make_estimator``);
when that library does not load, it runs the numpy reference (slower, the
same results within 1e-9) and logs a warning saying so.
"""

from __future__ import annotations

from operator import attrgetter
from typing import Any

import numpy as np
from fmu_support import DocumentedSlave, logged
from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from estimator import OUTPUT_NAMES, EstimatorParams
from estimator.engine import fallback_reason, make_estimator
from estimator.params import from_fmu
from estimator.variables import INPUTS, PARAMETERS, VARIABLES

_read_inputs = attrgetter(*INPUTS)
_PARAMETER_NAMES = tuple(v.name for v in PARAMETERS)


class AttitudeEstimator(DocumentedSlave):
    """Attitude (Euler 1-2-3) and gyro-bias estimator: CDEKF, CDUKF or CDEnKF."""

    author = "drone-attitude-fmu contributors"
    description = (
        "Attitude (Euler angles 1-2-3) and gyro-bias estimation from gyro, accelerometer and "
        "magnetometer by a continuous-discrete EKF, UKF or EnKF"
    )
    license = "MIT"
    version = "0.2.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=60.0, step_size=0.01)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._estimator: Any = None  # Estimator or CompiledEstimator (engine.make_estimator)
        self.declare(VARIABLES)

    def params(self) -> EstimatorParams:
        """The parameter values as ``EstimatorParams`` (raises ``ParameterError``)."""
        return from_fmu({name: getattr(self, name) for name in _PARAMETER_NAMES})

    def _samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """gyro, acc, mag inputs as arrays (one conversion, three views)."""
        u = np.array(_read_inputs(self), dtype=float)
        return u[:3], u[3:6], u[6:]

    def _publish(self, values: list[float | int]) -> None:
        # Plain attributes (no properties): one dict update instead of 14 setattr calls.
        self.__dict__.update(zip(OUTPUT_NAMES, values, strict=True))

    @logged
    def exit_initialization_mode(self) -> None:
        self._estimator = make_estimator(self.params())
        reason = fallback_reason()
        if reason is not None:
            self.log(f"AttitudeEstimator runs on the numpy reference (slower, same results): "
                     f"{reason}", Fmi2Status.warning)
        _, acc, mag = self._samples()
        self._publish(self._estimator.initialize(acc, mag, self.acc_valid, self.mag_valid)
                      .values())

    @logged
    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._estimator is None:
            raise RuntimeError("doStep before exitInitializationMode")
        self._publish(self._estimator.step_values(_read_inputs(self), step_size,
                                                  self.acc_valid, self.mag_valid))
        return True

    def get_model_state(self) -> Any:
        return None if self._estimator is None else self._estimator.get_state()

    def set_model_state(self, state: Any) -> None:
        if state is None:
            self._estimator = None
            return
        self._estimator = make_estimator(self.params())
        self._estimator.set_state(state)
