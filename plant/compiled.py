"""The plant's C core (``plant/csrc/plant_core.c``) behind the interface of ``ReferenceCore``.

``CompiledCore`` takes its coefficients and its initial state from a freshly
built ``ReferenceCore`` (so both paths start from the same numbers) and then
steps in C. The structs below mirror ``plant_core.h`` field by field; their
names are the keys of the reference's ``coefficients()`` and ``get_state()``.
``load()`` finds the library (``ccore.load``); without it the plant runs the
reference and says so once.
"""

from __future__ import annotations

import ctypes
import functools
from ctypes import POINTER, c_bool, c_double, c_int
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import ccore
from plant.dynamics import STATE_SIZE
from plant.scenarios import MAX_WAYPOINTS

if TYPE_CHECKING:
    from plant.simulator import ReferenceCore

#: Length of one output row (``plant.OUTPUT_NAMES``).
OUTPUTS = 24


def _vector(n: int) -> type[ctypes.Array]:
    return c_double * n


class _Rotors(ctypes.Structure):
    _fields_ = [("kf", c_double), ("inv_tau", c_double), ("max_speed", c_double),
                ("max_force", c_double), ("mix", _vector(4) * 4),
                ("roll_pitch", _vector(2) * 4), ("yaw", _vector(4))]


class _Body(ctypes.Structure):
    _fields_ = [("inv_mass", c_double), ("g", c_double),
                ("jx", c_double), ("jy", c_double), ("jz", c_double)]


class _Controller(ctypes.Structure):
    _fields_ = [("mass", c_double), ("inertia", _vector(3)), ("g", c_double),
                ("tan_tilt", c_double), ("thrust_range", _vector(2)), ("kp", c_double),
                ("kv", c_double), ("ki", c_double), ("k_att", _vector(3)),
                ("k_rate", _vector(3)), ("integral_max", c_double)]


class _Waypoint(ctypes.Structure):
    _fields_ = [("position", _vector(3)), ("heading", c_double), ("hold", c_double)]


class _Limits(ctypes.Structure):
    _fields_ = [("speed", c_double), ("accel", c_double),
                ("yaw_rate", c_double), ("yaw_accel", c_double)]


class _Tolerance(ctypes.Structure):
    _fields_ = [("distance", c_double), ("speed", c_double), ("heading", c_double)]


class _Guidance(ctypes.Structure):
    _fields_ = [("waypoints", _Waypoint * MAX_WAYPOINTS), ("count", c_int),
                ("limits", _Limits), ("tolerance", _Tolerance)]


class _Gusts(ctypes.Structure):
    _fields_ = [("force_std", c_double), ("force_time", c_double),
                ("torque_std", c_double), ("torque_time", c_double)]


class _Sensors(ctypes.Structure):
    _fields_ = [("noise", c_bool), ("g", c_double), ("mag_ref", _vector(3)),
                ("density", c_double), ("drift", c_double), ("acc_std", c_double),
                ("mag_std", c_double)]


class Params(ctypes.Structure):
    """``PlantParams``: the coefficients, constant over a run."""

    _fields_ = [("rotors", _Rotors), ("body", _Body), ("controller", _Controller),
                ("guidance", _Guidance), ("disturbances", c_bool), ("gusts", _Gusts),
                ("sensors", _Sensors)]


class _GuidanceState(ctypes.Structure):
    _fields_ = [("index", c_int), ("arrived", c_bool), ("hold_elapsed", c_double),
                ("ref_pos", _vector(3)), ("ref_vel", _vector(3)), ("ref_acc", _vector(3)),
                ("ref_heading", c_double), ("ref_heading_rate", c_double),
                ("ref_heading_accel", c_double)]


class State(ctypes.Structure):
    """``PlantState``: everything that changes (the reference's ``get_state()`` keys)."""

    _fields_ = [("time", c_double), ("x", _vector(STATE_SIZE)), ("guidance", _GuidanceState),
                ("integral", _vector(3)), ("disturbance", _vector(6)), ("bias", _vector(3)),
                ("sample", _vector(OUTPUTS))]


def _declare(library: ctypes.CDLL) -> None:
    """Signatures of the core's functions; the struct sizes must match the mirrors above."""
    doubles = POINTER(c_double)
    ccore.declare(
        library, {"plant_params_size": Params, "plant_state_size": State},
        {"plant_advance": ([POINTER(Params), POINTER(State), c_double, c_int, doubles], None),
         "plant_run": ([POINTER(Params), POINTER(State), c_double, c_int, c_int, doubles,
                        doubles], None)})


def load() -> ccore.Loaded:
    """The plant's compiled core for this platform (loaded once), or None and the reason."""
    return ccore.load(Path(__file__).resolve().parent, _declare)


class CompiledCore:
    """``ReferenceCore``'s interface, stepped by the C core.

    Parameters
    ----------
    library : ctypes.CDLL
        The loaded core (``load().library``).
    reference : ReferenceCore
        A reference core of the same configuration: the source of the
        coefficients and of the initial state.
    """

    def __init__(self, library: ctypes.CDLL, reference: ReferenceCore) -> None:
        self._params = Params()
        ccore.fill(self._params, reference.coefficients())
        self._state = State()
        ccore.fill(self._state, reference.get_state())
        # The C functions with params and state bound: the per-step path is one call.
        records = (ctypes.byref(self._params), ctypes.byref(self._state))
        self._advance = functools.partial(library.plant_advance, *records)
        self._run = functools.partial(library.plant_run, *records)
        self._row = np.frombuffer(self._state.sample)

    @property
    def time(self) -> float:
        """Current time, s."""
        return self._state.time

    @property
    def reached(self) -> int:
        """Number of waypoints reached so far."""
        guidance = self._state.guidance
        return guidance.index + (1 if guidance.arrived else 0)

    @property
    def row(self) -> list[float]:
        """The current sample and true state, ``plant.OUTPUT_NAMES`` order."""
        return self._row.tolist()

    def advance(self, h: float, substeps: int, normals: ctypes.Array) -> None:
        """``ReferenceCore.advance`` in C; ``normals`` is a ctypes double array."""
        self._advance(h, substeps, normals)

    def run(self, h: float, substeps: int, normals: ctypes.Array, rows: np.ndarray) -> None:
        """``ReferenceCore.run`` in C; ``rows`` must be C-contiguous float64."""
        self._run(h, substeps, len(rows), normals, rows.ctypes.data_as(POINTER(c_double)))

    def get_state(self) -> dict[str, Any]:
        """As ``ReferenceCore.get_state``."""
        return ccore.to_plain(self._state)

    def set_state(self, state: dict[str, Any]) -> None:
        """As ``ReferenceCore.set_state`` (``state`` checked by the caller)."""
        ccore.fill(self._state, state)
