"""Quadcopter mission simulator: true motion and gyro, accelerometer and magnetometer samples.

Public API::

    from plant import PlantConfig, Plant, simulate, SCENARIOS
    plant = Plant(PlantConfig(scenario=1, seed=0))
    plant.advance(0.01)
    plant.outputs()          # DronePlant FMU output names -> values
    record = simulate(PlantConfig(), duration=60.0)

The per-sample path runs in C (``plant/csrc/``, bound in ``plant.compiled``)
when its library is built (``pip install -e .`` with a C compiler), else on the
numpy reference (``plant.simulator.ReferenceCore``) after one warning; both give
the same samples. ``Plant(config, reference=True)`` picks the reference.

The package imports nothing from ``estimator``: it is bundled into the
DronePlant FMU with ``ccore`` (the library loader) only.
"""

from plant.config import ConfigError, PlantConfig, VehicleParams
from plant.scenarios import SCENARIOS, Scenario
from plant.simulator import OUTPUT_NAMES, Plant, SimulationRecord, simulate

__all__ = [
    "OUTPUT_NAMES",
    "SCENARIOS",
    "ConfigError",
    "Plant",
    "PlantConfig",
    "Scenario",
    "SimulationRecord",
    "VehicleParams",
    "simulate",
]
