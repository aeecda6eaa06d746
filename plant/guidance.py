r"""Waypoint guidance: arrival tests and a smooth, rate-limited reference.

The guidance holds a reference position ``r_r``, velocity ``v_r`` and
acceleration ``a_r`` (and the same three for the heading ``psi_r``). Each
control step it moves them towards the current waypoint with a saturated
third-order law (``_track``): with ``e`` the error from the reference to the
target and ``k = a_max / v_max``,

.. math::
    v_{des} = \mathrm{sat}_{v_{max}}(k\, e), \quad
    a_{des} = \mathrm{sat}_{a_{max}}(3 k (v_{des} - v_r)), \quad
    \dot a_r = (a_{des} - a_r) / \tau_j, \quad \tau_j = 1 / (9 k)

(saturation by the Euclidean norm). Unsaturated, the characteristic
polynomial is ``tau_j s^3 + s^2 + 3 k s + 3 k^2 = tau_j (s + 3 k)^3``: a triple
real pole, so the reference does not overshoot. ``k = a_max / v_max`` makes
the linear braking zone start where the deceleration it asks for is
``a_max``; the first-order filter bounds the jerk by ``2 a_max / tau_j``, so
the commanded tilt changes smoothly. The same law tracks the heading (error
wrapped to (-pi, pi], so turns take the short way, across +-pi when that is
shorter). The controller gets ``(r_r, v_r, a_r)`` and
``(psi_r, dpsi_r/dt, d2psi_r/dt2)`` as reference and feedforward.

A waypoint is reached when the vehicle is within ``distance`` of it, slower
than ``speed`` and its heading within ``heading`` of the waypoint's; after its
``hold`` time the next waypoint becomes the target. After the last one the
reference stays on it (the vehicle hovers there).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from plant.rotations import wrap_angle


@dataclass(frozen=True)
class Waypoint:
    """A target pose.

    Attributes
    ----------
    position : tuple of 3 floats
        Ground ENU position, m.
    heading : float
        Euler yaw ``psi`` to hold there, rad.
    hold : float
        Time to stay after arrival before going on, s.
    """

    position: tuple[float, float, float]
    heading: float = 0.0
    hold: float = 0.0


@dataclass(frozen=True)
class GuidanceLimits:
    """Limits of the reference motion.

    Attributes
    ----------
    speed, accel : float
        Largest reference speed (m/s) and acceleration (m/s^2), Euclidean norm.
    yaw_rate, yaw_accel : float
        Largest reference heading rate (rad/s) and acceleration (rad/s^2).
    """

    speed: float
    accel: float
    yaw_rate: float
    yaw_accel: float


@dataclass(frozen=True)
class ArrivalTolerance:
    """Thresholds of the arrival test.

    Attributes
    ----------
    distance : float
        Largest distance to the waypoint, m.
    speed : float
        Largest speed, m/s.
    heading : float
        Largest heading error, rad.
    """

    distance: float
    speed: float
    heading: float


class Reference(NamedTuple):
    """What the controller tracks at one control step (ground ENU, SI units)."""

    position: Sequence[float]
    velocity: Sequence[float]
    accel: Sequence[float]
    heading: float
    heading_rate: float
    heading_accel: float


def _saturate(v: list[float], limit: float) -> list[float]:
    """Scale ``v`` down to Euclidean norm ``limit`` if it is longer."""
    norm = math.sqrt(sum(c * c for c in v))
    if norm <= limit:
        return v
    scale = limit / norm
    return [c * scale for c in v]


def _track(
    error: Sequence[float],
    vel: Sequence[float],
    acc: Sequence[float],
    limits: tuple[float, float],
    h: float,
) -> list[float]:
    """Reference acceleration after ``h`` seconds of the saturated law (module docstring).

    ``limits`` is ``(v_max, a_max)``; the filter is discretised exactly.
    """
    speed, accel = limits
    k = accel / speed
    v_des = _saturate([k * e for e in error], speed)
    a_des = _saturate([3.0 * k * (d - v) for d, v in zip(v_des, vel, strict=True)], accel)
    blend = -math.expm1(-9.0 * k * h)  # 1 - exp(-h / tau_j)
    return [a + (d - a) * blend for a, d in zip(acc, a_des, strict=True)]


class Guidance:
    """Sequences the waypoints and generates the reference.

    Parameters
    ----------
    waypoints : sequence of Waypoint
        The mission, at least one waypoint.
    limits : GuidanceLimits
        Limits of the reference motion.
    tolerance : ArrivalTolerance
        Arrival thresholds.
    position : sequence of 3 floats
        Initial position, m (the reference starts there, at rest).
    heading : float
        Initial heading, rad.
    """

    def __init__(
        self,
        waypoints: Sequence[Waypoint],
        limits: GuidanceLimits,
        tolerance: ArrivalTolerance,
        position: Sequence[float],
        heading: float,
    ) -> None:
        self._waypoints = tuple(waypoints)
        self._limits = limits
        self._tol = tolerance
        self.index = 0
        self.arrived = False
        self.hold_elapsed = 0.0
        self.ref_pos = [float(c) for c in position]
        self.ref_vel = [0.0, 0.0, 0.0]
        self.ref_acc = [0.0, 0.0, 0.0]
        self.ref_heading = wrap_angle(heading)
        self.ref_heading_rate = 0.0
        self.ref_heading_accel = 0.0

    @property
    def reached(self) -> int:
        """Number of waypoints reached so far."""
        return self.index + (1 if self.arrived else 0)

    @property
    def complete(self) -> bool:
        """True once the last waypoint has been reached."""
        return self.reached == len(self._waypoints)

    def coefficients(self) -> dict[str, Any]:
        """The mission and its limits, named as the fields of the C core's ``PlantGuidance``."""
        return {"waypoints": [dataclasses.asdict(w) for w in self._waypoints],
                "count": len(self._waypoints), "limits": dataclasses.asdict(self._limits),
                "tolerance": dataclasses.asdict(self._tol)}

    def _check_arrival(
        self, pos: Sequence[float], vel: Sequence[float], heading: float, h: float
    ) -> None:
        wp = self._waypoints[self.index]
        if self.arrived:
            self.hold_elapsed += h
        else:
            tol = self._tol
            self.arrived = (
                math.dist(pos, wp.position) < tol.distance
                and math.hypot(*vel) < tol.speed
                and abs(wrap_angle(wp.heading - heading)) < tol.heading
            )
        if self.arrived and self.hold_elapsed >= wp.hold and self.index + 1 < len(self._waypoints):
            self.index += 1
            self.arrived = False
            self.hold_elapsed = 0.0

    def update(
        self, pos: Sequence[float], vel: Sequence[float], heading: float, h: float
    ) -> Reference:
        """Arrival test on the true state, then the reference for this control step.

        The returned reference describes the current time; the internal
        reference is then advanced by ``h`` (exact filter, then
        semi-implicit Euler for velocity and position).

        Parameters
        ----------
        pos, vel : sequence of 3 floats
            True position (m) and velocity (m/s), ground ENU.
        heading : float
            True Euler yaw, rad.
        h : float
            Control step, s.

        Returns
        -------
        Reference
            Position, velocity, acceleration and heading references.
        """
        self._check_arrival(pos, vel, heading, h)
        wp = self._waypoints[self.index]
        lim = self._limits
        ref = Reference(
            self.ref_pos, self.ref_vel, self.ref_acc,
            self.ref_heading, self.ref_heading_rate, self.ref_heading_accel,
        )
        self.ref_acc = _track(
            [w - r for w, r in zip(wp.position, self.ref_pos, strict=True)],
            self.ref_vel, self.ref_acc, (lim.speed, lim.accel), h,
        )
        self.ref_vel = [v + a * h for v, a in zip(self.ref_vel, self.ref_acc, strict=True)]
        self.ref_pos = [p + v * h for p, v in zip(self.ref_pos, self.ref_vel, strict=True)]
        (self.ref_heading_accel,) = _track(
            [wrap_angle(wp.heading - self.ref_heading)], [self.ref_heading_rate],
            [self.ref_heading_accel], (lim.yaw_rate, lim.yaw_accel), h,
        )
        self.ref_heading_rate += self.ref_heading_accel * h
        self.ref_heading = wrap_angle(self.ref_heading + self.ref_heading_rate * h)
        return ref

    def get_state(self) -> dict[str, Any]:
        """The guidance state as plain JSON-serialisable types."""
        return {
            "index": self.index,
            "arrived": self.arrived,
            "hold_elapsed": self.hold_elapsed,
            "ref_pos": list(self.ref_pos),
            "ref_vel": list(self.ref_vel),
            "ref_acc": list(self.ref_acc),
            "ref_heading": self.ref_heading,
            "ref_heading_rate": self.ref_heading_rate,
            "ref_heading_accel": self.ref_heading_accel,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state returned by ``get_state`` (its index checked by ``Plant.set_state``)."""
        self.index = int(state["index"])
        self.arrived = bool(state["arrived"])
        self.hold_elapsed = float(state["hold_elapsed"])
        self.ref_pos = [float(c) for c in state["ref_pos"]]
        self.ref_vel = [float(c) for c in state["ref_vel"]]
        self.ref_acc = [float(c) for c in state["ref_acc"]]
        self.ref_heading = float(state["ref_heading"])
        self.ref_heading_rate = float(state["ref_heading_rate"])
        self.ref_heading_accel = float(state["ref_heading_accel"])
