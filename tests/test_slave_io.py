"""The pythonfmu slaves' own get/set and doStep, in this process (no FMU binary).

``fmu_support.DocumentedSlave`` keeps the estimator's inputs and outputs in
the C step's buffer and answers ``get_*``/``set_*`` by slices of it; these
tests drive the slave classes directly: on the compiled core and on the numpy
reference (the FMU's fallback, which must log that it runs there), with runs
of value references, mixed and reordered ones, single ones and wrong lengths.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from pythonfmu.enums import Fmi2Status
from truth import generate

from estimator import EstimatorParams, run_batch
from estimator.variables import BY_NAME, INPUTS, OUTPUTS

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmu_src"))

import attitude_estimator  # noqa: E402
import drone_plant  # noqa: E402

from estimator import engine  # noqa: E402
from plant import OUTPUT_NAMES as PLANT_OUTPUTS  # noqa: E402
from plant import Plant, PlantConfig  # noqa: E402

INPUT_VRS = [BY_NAME[name].vr for name in INPUTS]
REAL_OUTPUT_VRS = [BY_NAME[name].vr for name in OUTPUTS if name != "status"]
STATUS_VR = BY_NAME["status"].vr
VALID_VRS = [BY_NAME["acc_valid"].vr, BY_NAME["mag_valid"].vr]


def _slave(monkeypatch, reference: bool) -> attitude_estimator.AttitudeEstimator:
    if reference:
        monkeypatch.setattr(attitude_estimator, "make_estimator",
                            lambda params: engine.make_estimator(params, reference=True))
        monkeypatch.setattr(attitude_estimator, "fallback_reason", lambda: "no core here")
    return attitude_estimator.AttitudeEstimator(instance_name="test")


def _drive(slave, samples: np.ndarray, mag_valid: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Set, doStep, get as a master does; the Real outputs and status after each step."""
    slave.set_real(INPUT_VRS, samples[0].tolist())
    slave.set_boolean(VALID_VRS, [True, bool(mag_valid[0])])
    slave.exit_initialization_mode()
    rows, status = [], []
    for k, row in enumerate(samples[:-1]):
        slave.set_real(INPUT_VRS, row.tolist())
        slave.set_boolean(VALID_VRS, [True, bool(mag_valid[k])])
        slave.do_step(k * 0.01, 0.01)
        rows.append(slave.get_real(REAL_OUTPUT_VRS))
        status.append(slave.get_integer([STATUS_VR])[0])
    return np.array(rows), status


@pytest.mark.parametrize("reference", [False, True], ids=["core", "reference"])
def test_estimator_slave_equals_run_batch(monkeypatch, reference):
    """The slave's outputs are ``run_batch``'s on both engines; the fallback is logged."""
    truth = generate(seed=4, duration=3.0, dt=0.01)
    samples = np.hstack([truth.gyro, truth.acc, truth.mag])
    samples[40:45, 0] = np.nan  # a gyro burst: skipped and flagged
    mag_valid = np.arange(len(samples)) % 9 != 0
    slave = _slave(monkeypatch, reference)
    rows, status = _drive(slave, samples, mag_valid)
    batch = run_batch(EstimatorParams(), truth.time, samples[:, :3], samples[:, 3:6],
                      samples[:, 6:9], mag_valid=mag_valid)
    np.testing.assert_allclose(rows[:, :6], batch.x[1:], atol=1e-9)
    np.testing.assert_allclose(rows[:, 6:12], batch.std[1:], atol=1e-9)
    np.testing.assert_allclose(rows[:, 12], batch.nis[1:], atol=1e-9)
    assert status == batch.status[1:].tolist()
    assert all(type(value) is int for value in status)
    warnings = [m for m in slave.log_queue if m.status == Fmi2Status.warning]
    assert [("no core here" in m.msg) for m in warnings] == ([True] if reference else [])


def test_get_and_set_any_list_of_references():
    """Runs, reordered and mixed lists, single ones, parameters: each value where it belongs."""
    slave = attitude_estimator.AttitudeEstimator(instance_name="test")
    values = [0.5 + k for k in range(9)]
    slave.set_real(INPUT_VRS, values)
    assert slave.get_real(INPUT_VRS) == values
    assert slave.get_real(INPUT_VRS[::-1]) == values[::-1]
    assert [slave.gyro_x, slave.mag_z] == [0.5, 8.5]
    slave.set_real([INPUT_VRS[4], BY_NAME["g"].vr, INPUT_VRS[0]], [-1.0, 9.7, -2.0])
    assert slave.get_real([INPUT_VRS[0], BY_NAME["g"].vr, INPUT_VRS[4]]) == [-2.0, 9.7, -1.0]
    assert slave.g == 9.7 and slave.gyro_x == -2.0
    assert slave.get_real([INPUT_VRS[1]]) == [1.5]
    slave.set_boolean(VALID_VRS[1:], [False])
    assert slave.get_boolean(VALID_VRS) == [True, False]
    assert all(type(value) is bool for value in slave.get_boolean(VALID_VRS))
    slave.set_integer([BY_NAME["filter"].vr], [2])
    assert slave.get_integer([BY_NAME["filter"].vr, STATUS_VR]) == [2, 0]
    with pytest.raises(ValueError):
        slave.set_real(INPUT_VRS, values[:8])
    with pytest.raises(TypeError, match="not of type Real"):
        slave.get_real([STATUS_VR])
    assert slave.get_real(INPUT_VRS) == [-2.0, 1.5, 2.5, 3.5, -1.0, 5.5, 6.5, 7.5, 8.5]


def test_plant_slave_outputs_are_the_plant_row():
    """The plant slave's buffered outputs after each step are ``Plant.outputs()``."""
    slave = drone_plant.DronePlant(instance_name="test")
    slave.exit_initialization_mode()
    plant = Plant(PlantConfig())
    by_name = {variable.name: vr for vr, variable in slave.vars.items()}
    vrs = [by_name[name] for name in PLANT_OUTPUTS]
    for k in range(50):
        slave.do_step(k * 0.01, 0.01)
        plant.advance(0.01)
        assert slave.get_real(vrs) == list(plant.outputs().values())
        assert slave.get_real(vrs[9:12]) == plant.row[9:12]
