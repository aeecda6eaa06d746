"""``DroneAttitude.ssp`` simulated by ``fmpy.ssp.simulate_ssp`` agrees with the master.

fmpy's SSP loop differs from the master in two documented ways: it feeds the
estimator zeros in its first step (connector start values; the estimator
skips the unusable accelerometer and magnetometer and aligns one sample
later), and it stores the outputs after the step from ``t`` in the row of
``t``. So its row ``k`` is compared with the master's row ``k + 1``: the
plant identically, the estimator to within what the one-sample difference
leaves: the z gyro bias keeps about 2.5e-4 rad/s of it for tens of seconds
(inside its own sigma), and the headings drift apart by that [measured: at
most 2.2e-3 rad from 10 s to 12 s; a wrong connection is degrees off].
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import fmpy
import fmu_checks
import numpy as np
import pytest
from lxml import etree

from fmu_src.fmu_support import UNITS
from fmu_src.ssp import SSC, base_unit

DURATION = 12.0
#: fmpy's copy of the normative SSP 1.0 schemas.
SCHEMA = Path(fmpy.__file__).parent / "ssp" / "schema" / "SystemStructureDescription.xsd"


def test_ssd_is_valid_ssp_1_0_and_its_units_are_si(fmus):
    ssp = fmus["AttitudeEstimator"].parent / "DroneAttitude.ssp"
    root = etree.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    schema = etree.XMLSchema(etree.parse(str(SCHEMA)))
    assert schema.validate(root), schema.error_log
    units = {unit.get("name"): dict(unit.find(f"{{{SSC}}}BaseUnit").attrib)
             for unit in root.iter(f"{{{SSC}}}Unit")}
    assert units["1"] == {}  # all exponents 0, factor 1: dimensionless
    assert units["uT"] == {"kg": "1", "s": "-2", "A": "-1", "factor": "1e-06"}
    assert all(units[name] == UNITS[name] for name in units)


def test_a_unit_without_si_form_is_not_declared_dimensionless():
    assert base_unit("1") == {} and base_unit("rad/s") == {"rad": "1", "s": "-1"}
    with pytest.raises(ValueError, match="no SI base-unit form"):
        base_unit("rad/s/sqrt(Hz)")


def test_ssp_result_matches_the_master(fmus, isolated):
    ssp = fmus["AttitudeEstimator"].parent / "DroneAttitude.ssp"
    names = ["time", "plant.true_psi", "plant.gyro_z", "estimator.phi", "estimator.theta",
             "estimator.psi", "estimator.bias_z"]
    result = isolated(fmu_checks.ssp_run, ssp, DURATION, names)
    master = isolated(fmu_checks.master_run, fmus["AttitudeEstimator"], fmus["DronePlant"],
                      DURATION)
    n = min(len(result["time"]), len(master["time"]) - 1)  # fmpy may add one step (round-off)
    np.testing.assert_allclose(result["time"][:n], master["time"][:n], atol=1e-9)
    np.testing.assert_array_equal(result["plant.true_psi"][:n], master["true_psi"][1:n + 1])
    estimate = np.column_stack([result[f"estimator.{k}"][:n] for k in ("phi", "theta", "psi")])
    difference = np.abs(estimate - master["x"][1:n + 1, :3])
    time = result["time"][:n]
    assert difference[time >= 10.0].max() < 5e-3, difference[time >= 10.0].max()
    assert difference[time < 0.5].max() > 1e-4  # the first steps do differ
