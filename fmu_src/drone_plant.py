"""DronePlant.fmu: the multicopter mission simulator behind the FMI 2.0 interface of INTERFACE.md.

``doStep(t, h)`` advances the vehicle to ``t + h`` and draws the sensor
sample there; the outputs after it (and after ``exitInitializationMode``,
for the start time) are that sample and the true state at the same instant.

The plant steps in its compiled core (``resources/plant/_plant_core_<platform>``,
built into the FMU for linux64 and win64); where that library is missing or
does not load, it runs the numpy reference and the FMU logs a warning saying so.
"""

from __future__ import annotations

import ctypes
from typing import Any

from fmu_support import DocumentedSlave, logged
from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from plant import OUTPUT_NAMES, SCENARIOS, Plant, PlantConfig, compiled

_DEFAULTS = PlantConfig()

_OUTPUTS = {
    "gyro": ("rad/s", "Measured angular rate (rate + bias + noise), body {} axis"),
    "acc": ("m/s2", "Measured specific force, body {} axis"),
    "mag": ("uT", "Measured magnetic field, body {} axis"),
    "true_bias": ("rad/s", "True gyro bias, body {} axis"),
    "pos": ("m", "Position, ground (ENU) {} axis"),
    "vel": ("m/s", "Velocity, ground (ENU) {} axis"),
}
_TRUE = {
    "true_phi": ("rad", "True Euler angle 1-2-3 phi (roll)"),
    "true_theta": ("rad", "True Euler angle 1-2-3 theta (pitch)"),
    "true_psi": ("rad", "True Euler angle 1-2-3 psi (yaw)"),
    "true_p": ("rad/s", "True body angular velocity, x axis"),
    "true_q": ("rad/s", "True body angular velocity, y axis"),
    "true_r": ("rad/s", "True body angular velocity, z axis"),
}


def _output_unit_and_description(name: str) -> tuple[str, str]:
    if name in _TRUE:
        return _TRUE[name]
    group, axis = name.rsplit("_", 1)
    unit, description = _OUTPUTS[group]
    return unit, description.format(axis)


class DronePlant(DocumentedSlave, buffered=dict.fromkeys(OUTPUT_NAMES, "Real")):
    """Quadcopter flying a waypoint mission, with gyro, accelerometer and magnetometer.

    Its outputs live in ``self.io``, in ``OUTPUT_NAMES`` order: the plant's
    output row, copied in once per step.
    """

    author = "drone-attitude-fmu contributors"
    description = (
        "Quadcopter (rigid body, 4 rotors, cascaded control) flying a waypoint mission, with "
        "rate gyro, accelerometer and magnetometer models"
    )
    license = "MIT"
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=60.0, step_size=0.01)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._plant: Plant | None = None
        self.io = (ctypes.c_double * len(OUTPUT_NAMES))()
        self._start_time = 0.0
        d = _DEFAULTS
        self.scenario = d.scenario
        self.add("parameter", "scenario", "Scenario: " + "; ".join(
            f"{number} {scenario.name}" for number, scenario in SCENARIOS.items()))
        self.seed = d.seed
        self.add("parameter", "seed", "Seed of the sensor noise, bias walk and gusts (>= 0)")
        self.noise = d.noise
        self.add("parameter", "noise", "False gives ideal sensors (no noise, constant bias)")
        self.disturbances = d.disturbances
        self.add("parameter", "disturbances", "Random force and torque gusts on the vehicle")
        for name, unit, description in (
            ("gyro_noise_density", "rad/s/sqrt(Hz)", "Gyro noise density (> 0)"),
            ("gyro_bias_drift", "rad/s2/sqrt(Hz)", "Gyro bias random-walk density (> 0)"),
            ("acc_noise_std", "m/s2", "Accelerometer one-sample sigma (>= 0)"),
            ("mag_noise_std", "uT", "Magnetometer one-sample sigma (>= 0)"),
            ("g", "m/s2", "Gravity magnitude (> 0)"),
            *((f"mag_ref_{a}", "uT", f"Local magnetic field, ground (ENU) {a} component")
              for a in "xyz"),
            *((f"bias0_{a}", "rad/s", f"Initial true gyro bias, body {a} axis") for a in "xyz"),
        ):
            setattr(self, name, float(getattr(d, name)))
            self.add("parameter", name, description, unit)
        for name in OUTPUT_NAMES:
            setattr(self, name, 0.0)
            unit, description = _output_unit_and_description(name)
            self.add("output", name, description, unit)

    def config(self) -> PlantConfig:
        """The parameter values as a validated ``PlantConfig``."""
        names = ("scenario", "seed", "noise", "disturbances", "gyro_noise_density",
                 "gyro_bias_drift", "acc_noise_std", "mag_noise_std", "g",
                 "mag_ref_x", "mag_ref_y", "mag_ref_z", "bias0_x", "bias0_y", "bias0_z")
        return PlantConfig(**{name: getattr(self, name) for name in names})

    def _publish(self) -> None:
        self.io[:] = self._plant.row

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self._start_time = float(start_time)

    @logged
    def exit_initialization_mode(self) -> None:
        self._plant = Plant(self.config(), start_time=self._start_time)
        if not self._plant.compiled:
            self.log(f"DronePlant runs on the numpy reference (slower, same results): "
                     f"{compiled.load().reason}", Fmi2Status.warning)
        self._publish()

    @logged
    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._plant is None:
            raise RuntimeError("doStep before exitInitializationMode")
        self._plant.advance(step_size)
        self._publish()
        return True

    def get_model_state(self) -> Any:
        return None if self._plant is None else self._plant.get_state()

    def set_model_state(self, state: Any) -> None:
        if state is None:
            self._plant = None
            return
        self._plant = Plant(self.config(), start_time=self._start_time)
        self._plant.set_state(state)
