"""An FMI 2.0 co-simulation ``modelDescription.xml`` from the estimator's variable table.

For an FMU that is not built by pythonfmu (a native one): the same variables,
value references, causalities, variabilities, units, starts, ranges and
descriptions as ``AttitudeEstimator.fmu``, from ``estimator.variables`` alone
(``tests/test_variables.py`` compares the two variable by variable). Rules as
in ``fmu_support.DocumentedSlave``: parameters fixed, Real inputs and outputs
continuous, Integer and Boolean ones discrete; outputs change only in
``doStep`` (no dependencies on the inputs).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from estimator.variables import VARIABLES, Variable

from .fmu_support import UNITS, fmi_variability

CAPABILITIES = {
    "canHandleVariableCommunicationStepSize": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "canNotUseMemoryManagementFunctions": "true",
}


def _text(v: Variable, value: float | int | bool) -> str:
    if v.type == "Boolean":
        return "true" if value else "false"
    return repr(int(value)) if v.type == "Integer" else repr(float(value))


def model_description(model_identifier: str, guid: str, description: str, *,
                      source_files: Sequence[str] = (), log_categories: Sequence[str] = (),
                      default_experiment: Mapping[str, float] | None = None,
                      attributes: Mapping[str, str] | None = None) -> bytes:
    """The XML text (UTF-8) for an FMU of this identifier and GUID.

    Optional: ``source_files`` (the C files under ``sources/`` to compile, as FMI 2.0's
    ``<SourceFiles>``), ``log_categories`` (names of ``<LogCategories>``),
    ``default_experiment`` (``startTime``, ``stopTime``, ``stepSize``, ... in s) and further
    ``attributes`` of the root element (``author``, ``version``, ``license``).
    """
    root = Element("fmiModelDescription", fmiVersion="2.0", modelName=model_identifier,
                   guid=guid, description=description, generationTool="drone-attitude-fmu",
                   variableNamingConvention="flat", numberOfEventIndicators="0",
                   **dict(attributes or {}))
    cosimulation = SubElement(root, "CoSimulation", modelIdentifier=model_identifier,
                              **CAPABILITIES)
    if source_files:
        files = SubElement(cosimulation, "SourceFiles")
        for name in source_files:
            SubElement(files, "File", name=name)
    units = SubElement(root, "UnitDefinitions")
    for name in sorted({v.unit for v in VARIABLES if v.unit}):
        unit = SubElement(units, "Unit", name=name)
        if UNITS[name]:  # no SI base-unit form (rad/s/sqrt(Hz), "1"): name only
            SubElement(unit, "BaseUnit", UNITS[name])
    if log_categories:
        categories = SubElement(root, "LogCategories")
        for name in log_categories:
            SubElement(categories, "Category", name=name)
    if default_experiment:
        SubElement(root, "DefaultExperiment",
                   **{key: repr(float(value)) for key, value in default_experiment.items()})
    variables = SubElement(root, "ModelVariables")
    ordered = sorted(VARIABLES, key=lambda v: v.vr)
    for v in ordered:
        node = SubElement(variables, "ScalarVariable", name=v.name, valueReference=str(v.vr),
                          description=v.description, causality=v.causality,
                          variability=fmi_variability(v.causality, v.type))
        attributes = {"start": _text(v, v.start)} if v.causality != "output" else {}
        if v.unit:
            attributes["unit"] = v.unit
        for key, bound in (("min", v.low), ("max", v.high)):
            if bound is not None:
                attributes[key] = _text(v, bound)
        SubElement(node, v.type, attributes)
    structure = SubElement(root, "ModelStructure")
    outputs = SubElement(structure, "Outputs")
    initial = SubElement(structure, "InitialUnknowns")
    for index, v in enumerate(ordered, start=1):
        if v.causality == "output":
            SubElement(outputs, "Unknown", index=str(index), dependencies="")
            SubElement(initial, "Unknown", index=str(index))
    indent(root)
    return tostring(root, encoding="UTF-8", xml_declaration=True)
