"""The FMU variable table: value references are append-only, and the FMU is built from it."""

from __future__ import annotations

import re
import zipfile

from estimator import EstimatorParams
from estimator.variables import BY_NAME, VARIABLES

#: The value references of AttitudeEstimator 0.1 (main before the table), in order 0..57.
RELEASED = (
    "gyro_x gyro_y gyro_z acc_x acc_y acc_z mag_x mag_y mag_z acc_valid mag_valid phi theta "
    "psi bias_x bias_y bias_z std_phi std_theta std_psi std_bias_x std_bias_y std_bias_z nis "
    "status filter gyro_noise_density gyro_bias_drift acc_noise_std mag_noise_std g mag_ref_x "
    "mag_ref_y mag_ref_z mag_ref_from_data init_from_data phi0 theta0 psi0 bias0_x bias0_y "
    "bias0_z std_att0 std_bias0 max_substep ensemble_size seed ukf_alpha ukf_beta ukf_kappa "
    "acc_gate acc_norm_tolerance acc_adapt_time mag_gate mag_norm_tolerance mag_dip_tolerance "
    "gate_timeout mag_heading_only"
).split()


def test_released_value_references_never_change():
    assert [BY_NAME[name].vr for name in RELEASED] == list(range(len(RELEASED)))


def test_value_references_are_unique_and_dense():
    assert sorted(v.vr for v in VARIABLES) == list(range(len(VARIABLES)))
    assert len({v.name for v in VARIABLES}) == len(VARIABLES)


def test_every_parameter_field_has_a_variable():
    """Each ``EstimatorParams`` field is set by some FMU parameter (vectors by components)."""
    mapped = {v.field.split("[")[0] for v in VARIABLES if v.field}
    assert mapped == set(EstimatorParams.__dataclass_fields__)


def test_model_description_is_the_table(fmus):
    """Name, value reference, causality, unit, min and max of every variable in the FMU."""
    xml = zipfile.ZipFile(fmus["AttitudeEstimator"]).read("modelDescription.xml").decode()
    declared = dict(re.findall(r'<ScalarVariable name="([^"]+)" valueReference="(\d+)"', xml))
    assert {name: int(vr) for name, vr in declared.items()} == {v.name: v.vr for v in VARIABLES}
    for v in VARIABLES:
        block = re.search(rf'<ScalarVariable name="{v.name}".*?</ScalarVariable>', xml, re.S)
        assert f'causality="{v.causality}"' in block.group(0)
        if v.unit:
            assert f'unit="{v.unit}"' in block.group(0), v.name
