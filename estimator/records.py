"""State records: plain dataclasses of fixed-size fields, and one generic round trip to a dict.

Every part of the estimator that remembers something between samples keeps it
in a record of its own (``AccelerometerState``, ``RestState``, ...): floats,
ints, bools, fixed-size numpy arrays and nested records, nothing else. That is
what a C struct can mirror field by field, and what ``to_dict``/``from_dict``
turn into JSON-serialisable data for the FMU's ``getFMUstate`` without one
hand-written ``get_state`` per class.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import numpy as np

R = TypeVar("R")


def to_dict(record: Any) -> dict[str, Any]:
    """The record as nested dicts, lists and numbers (JSON-serialisable)."""
    out: dict[str, Any] = {}
    for field in dataclasses.fields(record):
        value = getattr(record, field.name)
        if dataclasses.is_dataclass(value):
            out[field.name] = to_dict(value)
        elif isinstance(value, np.ndarray):
            out[field.name] = value.tolist()
        elif isinstance(value, np.generic):
            out[field.name] = value.item()
        else:
            out[field.name] = value
    return out


def from_dict(cls: type[R], data: dict[str, Any]) -> R:
    """The record of type ``cls`` that ``to_dict`` turned into ``data``.

    The types come from ``cls``'s default values: a field whose default is an
    array becomes an array of the same shape, a nested record a record.
    Unknown or missing keys raise ``KeyError`` (a state from another version).
    """
    template = cls()
    values = {}
    for field in dataclasses.fields(cls):
        default = getattr(template, field.name)
        raw = data[field.name]
        if dataclasses.is_dataclass(default):
            values[field.name] = from_dict(type(default), raw)
        elif isinstance(default, np.ndarray):
            array = np.array(raw, dtype=default.dtype)
            # A default with no rows (an ensemble) takes any number of them.
            expected = default.shape if default.shape[:1] != (0,) else (len(array),) + \
                default.shape[1:]
            if array.shape != expected:
                raise KeyError(f"{field.name}: shape {array.shape}, expected {expected}")
            values[field.name] = array
        else:
            values[field.name] = type(default)(raw)
    extra = set(data) - {field.name for field in dataclasses.fields(cls)}
    if extra:
        raise KeyError(f"unknown state field(s) {sorted(extra)} for {cls.__name__}")
    return cls(**values)


def array_field(*shape: int, fill: float = 0.0) -> Any:
    """A dataclass field holding a float array of ``shape``, filled with ``fill``."""
    return dataclasses.field(default_factory=lambda: np.full(shape, fill))
