"""Mission scenarios, selected by number (``PlantConfig.scenario``).

=====  =================  ==========  ==================================================
no.    name               duration    what it exercises
=====  =================  ==========  ==================================================
1      square             80 s        default IMAV-M-like mission (done at about 66 s):
                                      take-off to 5 m, a 10 m square flown nose-first
                                      with 90 deg turns on the spot at the corners (one
                                      across psi = +-180 deg), landing; gentle: 1.5 m/s,
                                      1 m/s^2, tilt < 8 deg, yaw rate 30 deg/s
2      aggressive         50 s        ten dashes between 2 and 6 m altitude (done at
                                      about 44 s) at up to 6 m/s and 7 m/s^2, tilt up to
                                      the 35 deg limit, heading turns of 90-170 deg at a
                                      commanded 143 deg/s (body yaw rate up to about
                                      190 deg/s), most across psi = +-180 deg
3      hover in wind      60 s        take-off to 3 m, 45 s hover in strong Gauss-Markov
                                      gusts (1 N force sigma, 3 s; 0.01 N m torque
                                      sigma, 0.5 s), landing
4      hover in place     60 s        no mission: the vehicle hovers at the start point
                                      (equilibrium and static sensor tests)
=====  =================  ==========  ==================================================

Every scenario starts at rest at its start position (default the origin,
the ground level z = 0), level, with the rotors spinning at hover speed
(there is no ground-contact model: on the pad, thrust balances weight as
the ground reaction would). Once the last waypoint is reached the vehicle
hovers there, so a run may be longer than the scenario's duration. Add a
scenario by adding a ``Scenario`` to ``SCENARIOS``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from plant.disturbances import DisturbanceParams
from plant.guidance import ArrivalTolerance, GuidanceLimits, Waypoint

_DEG = math.pi / 180.0

#: Most waypoints a scenario may have: the size of the compiled core's waypoint table.
MAX_WAYPOINTS = 64


@dataclass(frozen=True)
class Scenario:
    """One mission.

    Attributes
    ----------
    name : str
        Short name.
    duration : float
        Nominal length, s: all waypoints are reached within it.
    waypoints : tuple of Waypoint
        The mission, in order; 1 to ``MAX_WAYPOINTS`` of them.
    limits : GuidanceLimits
        Limits of the reference motion.
    tolerance : ArrivalTolerance
        Arrival thresholds.
    tilt_max : float
        Tilt limit of the controller, rad.
    disturbance : DisturbanceParams
        Levels of the random force and torque disturbances.
    start_position : tuple of 3 floats
        Initial position, ground ENU, m.
    start_heading : float
        Initial heading (Euler yaw), rad.
    """

    name: str
    duration: float
    waypoints: tuple[Waypoint, ...]
    limits: GuidanceLimits
    tolerance: ArrivalTolerance
    tilt_max: float = 20.0 * _DEG
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    start_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_heading: float = 0.0

    def __post_init__(self) -> None:
        if not 1 <= len(self.waypoints) <= MAX_WAYPOINTS:
            raise ValueError(f"Scenario.waypoints: expected 1 to {MAX_WAYPOINTS} waypoints "
                             f"but found {len(self.waypoints)}")


def _square() -> Scenario:
    """Scenario 1: take-off, 10 m square at 5 m flown nose-first, landing (about 66 s)."""
    east, north, west, south = 0.0, 90.0 * _DEG, 180.0 * _DEG, -90.0 * _DEG
    corners = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0), (0.0, 0.0))
    headings = (east, north, west, south, east)
    waypoints = [Waypoint((0.0, 0.0, 5.0), east, hold=1.0)]
    for (x, y), before, after in zip(corners[1:], headings[:-1], headings[1:], strict=True):
        waypoints.append(Waypoint((x, y, 5.0), before))  # arrive nose-first
        waypoints.append(Waypoint((x, y, 5.0), after, hold=1.0))  # turn on the spot
    waypoints.append(Waypoint((0.0, 0.0, 0.0), east))
    return Scenario(
        name="square",
        duration=80.0,
        waypoints=tuple(waypoints),
        limits=GuidanceLimits(speed=1.5, accel=1.0, yaw_rate=30.0 * _DEG, yaw_accel=30.0 * _DEG),
        tolerance=ArrivalTolerance(distance=0.2, speed=0.2, heading=3.0 * _DEG),
    )


def _aggressive() -> Scenario:
    """Scenario 2: fast dashes with 35 deg tilt and yaw turns across +-180 deg (about 45 s)."""
    legs = (  # (position, heading in deg); comments give the turn
        ((0.0, 0.0, 3.0), 0.0),
        ((20.0, 0.0, 3.0), 100.0),  # +100
        ((20.0, 15.0, 3.0), -100.0),  # +160 through 180
        ((0.0, 15.0, 3.0), 100.0),  # -160 through -180
        ((0.0, 0.0, 3.0), -100.0),  # +160 through 180
        ((20.0, 15.0, 3.0), 170.0),  # -90 through -180, diagonal dash
        ((0.0, 0.0, 3.0), -30.0),  # +160 through 180, diagonal back
        ((20.0, 0.0, 6.0), 120.0),  # +150, climbing
        ((0.0, 15.0, 2.0), -70.0),  # +170 through 180, descending
        ((20.0, 15.0, 5.0), 90.0),  # +160 through 0
        ((10.0, 7.0, 3.0), -170.0),  # +100 through 180
        ((10.0, 7.0, 0.0), 170.0),  # -20 through -180, landing
    )
    return Scenario(
        name="aggressive",
        duration=50.0,
        waypoints=tuple(Waypoint(p, h * _DEG) for p, h in legs),
        limits=GuidanceLimits(speed=6.0, accel=7.0, yaw_rate=2.5, yaw_accel=5.0),
        tolerance=ArrivalTolerance(distance=1.0, speed=1.5, heading=15.0 * _DEG),
        tilt_max=35.0 * _DEG,
    )


def _hover_in_wind() -> Scenario:
    """Scenario 3: take-off to 3 m, 45 s hover in strong gusts, landing (60 s)."""
    return Scenario(
        name="hover in wind",
        duration=60.0,
        waypoints=(
            Waypoint((0.0, 0.0, 3.0), 0.0, hold=45.0),
            Waypoint((0.0, 0.0, 0.0), 0.0),
        ),
        limits=GuidanceLimits(speed=1.0, accel=1.0, yaw_rate=30.0 * _DEG, yaw_accel=30.0 * _DEG),
        tolerance=ArrivalTolerance(distance=0.5, speed=0.5, heading=10.0 * _DEG),
        tilt_max=30.0 * _DEG,
        disturbance=DisturbanceParams(
            force_std=1.0, force_time=3.0, torque_std=0.01, torque_time=0.5
        ),
    )


def _hover_in_place() -> Scenario:
    """Scenario 4: hover at the start point; no motion but what the disturbances cause (60 s)."""
    return Scenario(
        name="hover in place",
        duration=60.0,
        waypoints=(Waypoint((0.0, 0.0, 0.0), 0.0),),
        limits=GuidanceLimits(speed=1.0, accel=1.0, yaw_rate=30.0 * _DEG, yaw_accel=30.0 * _DEG),
        tolerance=ArrivalTolerance(distance=0.2, speed=0.2, heading=3.0 * _DEG),
    )


#: Registry of scenarios by number.
SCENARIOS: dict[int, Scenario] = {
    1: _square(),
    2: _aggressive(),
    3: _hover_in_wind(),
    4: _hover_in_place(),
}
