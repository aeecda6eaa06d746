"""FMU parameters from the command line, checked before any FMU runs.

A ``--set`` or ``--plant-set`` value is checked against the FMU's model
description (the name is a parameter, the value fits its declared type), then
by the library class the FMU builds from its parameters (``EstimatorParams``,
``PlantConfig``), with the FMU's defaults for the others. A bad value thus
ends the command with that class's message, as an ``InputError``, before the
FMU itself would fail on it in ``exitInitializationMode``.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

from fmpy import read_model_description

from estimator import EstimatorParams, ParameterError
from plant import ConfigError, PlantConfig

from .errors import InputError

#: ``EstimatorParams`` vectors and the AttitudeEstimator FMU parameters they are made of
#: (``INTERFACE.md``); the other fields are FMU parameters of the same name.
ESTIMATOR_VECTORS = {
    "mag_ref": ("mag_ref_x", "mag_ref_y", "mag_ref_z"),
    "attitude0": ("phi0", "theta0", "psi0"),
    "bias0": ("bias0_x", "bias0_y", "bias0_z"),
}
#: Parameters that the commands set from their own options, never through ``--set``.
OWN_OPTIONS = {"filter": "--filter"}


def typed(fmu: Path, values: dict[str, Any], option: str) -> dict[str, Any]:
    """``values`` cast to the types ``fmu`` declares for these parameters.

    Raises ``InputError`` for a name that is not a parameter of ``fmu``, one
    that a command option sets, or a value that does not fit the type.
    """
    variables = {v.name: v for v in read_model_description(str(fmu)).modelVariables
                 if v.causality == "parameter"}
    result = {}
    for name, value in values.items():
        if name in OWN_OPTIONS:
            raise InputError(f"{option} {name}: set it with {OWN_OPTIONS[name]}")
        variable = variables.get(name)
        if variable is None:
            raise InputError(f"{option} {name}: {fmu.name} has no such parameter; known: "
                             + ", ".join(sorted(variables)))
        result[name] = _cast(name, value, variable.type, option)
    return result


def _cast(name: str, value: Any, kind: str, option: str) -> Any:
    """``value`` (a float or a bool, as ``NAME=VALUE`` gives it) as an FMI ``kind``."""
    if kind == "Boolean":
        if value in (0, 1):  # True and False included
            return bool(value)
        raise InputError(f"{option} {name}: expected true or false, got {value!r}")
    if isinstance(value, bool):
        raise InputError(f"{option} {name}: expected a number, got {value!r}")
    if kind == "Real":
        return float(value)
    if float(value).is_integer():
        return int(value)
    raise InputError(f"{option} {name}: expected an integer, got {value!r}")


def check_estimator(fmu: Path, values: dict[str, Any], option: str = "--set") -> dict[str, Any]:
    """The AttitudeEstimator parameters ``values``, typed and validated by ``EstimatorParams``."""
    values = typed(fmu, values, option)
    defaults = EstimatorParams()
    vector_of = {part: (vector, i) for vector, parts in ESTIMATOR_VECTORS.items()
                 for i, part in enumerate(parts)}
    scalars = {f.name for f in fields(EstimatorParams)} - set(ESTIMATOR_VECTORS)
    changes: dict[str, Any] = {}
    for name, value in values.items():
        if name in vector_of:
            vector, i = vector_of[name]
            parts = list(changes.get(vector, getattr(defaults, vector)))
            parts[i] = value
            changes[vector] = tuple(parts)
        elif name in scalars:
            changes[name] = value
    try:
        defaults.replace(**changes)
    except ParameterError as error:
        raise InputError(f"{option}: {error}") from None
    return values


def check_plant(fmu: Path, values: dict[str, Any], option: str = "--plant-set") -> dict[str, Any]:
    """The DronePlant parameters ``values``, typed and validated by ``PlantConfig``."""
    values = typed(fmu, values, option)
    names = {f.name for f in fields(PlantConfig)}
    try:
        PlantConfig(**{name: value for name, value in values.items() if name in names})
    except ConfigError as error:
        raise InputError(f"{option}: {error}") from None
    return values
