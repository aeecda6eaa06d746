"""Initial alignment from one accelerometer and one magnetometer sample.

At rest the accelerometer measures ``g D e3`` and the magnetometer ``D m_g``
(``PROBLEM.md`` (4), (5) with ``dv/dt = 0``), two body-frame observations of
two known ground directions: TRIAD (Black 1964; Shuster & Oh 1981) gives ``D``,
with gravity as the primary (exactly matched) direction.
"""

from __future__ import annotations

import numpy as np

from .model import E3
from .rotations import euler_from_dcm


def _triad(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    """Orthonormal frame (as columns) built from two non-parallel vectors."""
    t1 = primary / np.linalg.norm(primary)
    t2 = np.cross(t1, secondary)
    t2 /= np.linalg.norm(t2)
    return np.column_stack([t1, t2, np.cross(t1, t2)])


def triad(acc: np.ndarray, mag: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Euler angles 1-2-3 (rad) of the attitude that maps ``e3`` to ``acc`` and ``n`` near ``mag``.

    Parameters
    ----------
    acc : accelerometer sample (any unit), body axes.
    mag : magnetometer sample (any unit), body axes.
    n : unit reference field direction, ground (ENU) axes.
    """
    D = _triad(np.asarray(acc, float), np.asarray(mag, float)) @ _triad(E3, np.asarray(n, float)).T
    return euler_from_dcm(D)


def reference_from_data(acc: np.ndarray, mag: np.ndarray) -> np.ndarray:
    """The local field ``m_g`` (ENU, magnetometer unit) seen in one pair of samples.

    Its magnitude is ``|mag|``; its dip is the angle between the measured
    field and the horizontal plane (known from ``acc``); its horizontal part
    points north (+y), which defines north as magnetic north.
    """
    acc, mag = np.asarray(acc, float), np.asarray(mag, float)
    up = float(acc @ mag) / (np.linalg.norm(acc) * np.linalg.norm(mag))
    return np.linalg.norm(mag) * np.array([0.0, np.sqrt(max(0.0, 1.0 - up * up)), up])
