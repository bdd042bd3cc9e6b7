"""Lateral guidance: a straight leg between two points turned into a bounded roll command.

The law is the nonlinear L1 guidance of Park, Deyst and How (AIAA GNC 2004): a reference point
on the leg at the distance ``L1`` ahead of the aircraft, the angle ``eta`` between the ground
velocity and the line of sight to it, the lateral acceleration ``a = 2 V^2 sin(eta) / L1`` and the
coordinated-turn roll angle ``phi = atan(a / g)``, bounded by the plan's largest bank
(docs/theory/nonlinear-flight.md, autopilot and flight plan: guidance turns waypoints into roll
commands). Positive roll is right wing down, i.e. a right turn (``conventions.py``: NED, FRD).
All functions are pure; positions and velocities are ``(north, east)`` pairs in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...conventions import STANDARD_GRAVITY, wrap_angle  # wrap_angle re-exported: [-pi, pi), float path
from ...errors import InvalidValueError

__all__ = ["LegGeometry", "l1_roll_command", "leg_geometry", "wrap_angle"]

MIN_GROUND_SPEED = 1.0
"""Below this ground speed [m/s] the heading replaces the ground track in the guidance."""


@dataclass(frozen=True)
class LegGeometry:
    """Where the aircraft is relative to a leg ``start -> end``.

    Attributes
    ----------
    along_m : float
        Distance along the leg from ``start`` of the aircraft's projection [m].
    cross_m : float
        Signed distance from the leg line, positive to the right of the leg direction [m].
    length_m : float
        Length of the leg [m].
    distance_to_end_m : float
        Horizontal distance to ``end`` [m].
    direction : tuple of float
        Unit vector ``(north, east)`` of the leg.
    """

    along_m: float
    cross_m: float
    length_m: float
    distance_to_end_m: float
    direction: tuple[float, float]


def leg_geometry(position: tuple[float, float], start: tuple[float, float],
                 end: tuple[float, float]) -> LegGeometry:
    """Projection of ``position`` on the leg ``start -> end`` (see :class:`LegGeometry`)."""
    dn, de = end[0] - start[0], end[1] - start[1]
    length = math.hypot(dn, de)
    if length < 1e-9:
        raise InvalidValueError(f"a leg needs distinct start and end points; got start = end = {start}")
    tn, te = dn / length, de / length
    rn, re = position[0] - start[0], position[1] - start[1]
    along = rn * tn + re * te
    cross = rn * (-te) + re * tn  # right of the direction (north-east, clockwise)
    distance = math.hypot(end[0] - position[0], end[1] - position[1])
    return LegGeometry(along, cross, length, distance, (tn, te))


def l1_roll_command(position: tuple[float, float], velocity: tuple[float, float], heading: float,
                    start: tuple[float, float], end: tuple[float, float], *, l1_distance: float,
                    max_bank: float, gravity: float = STANDARD_GRAVITY) -> float:
    """Roll command [rad] that steers onto and along the leg ``start -> end``.

    Parameters
    ----------
    position, velocity
        Aircraft ``(north, east)`` position [m] and ground velocity [m/s].
    heading
        True heading [rad]; used as the track when the ground speed is below 1 m/s.
    start, end
        The leg; the line is followed past ``end``.
    l1_distance
        Look-ahead distance ``L1`` [m] (larger: smoother, slower capture).
    max_bank
        Bound of the command [rad].

    Returns
    -------
    float
        Roll angle ``atan(2 V^2 sin(eta) / (L1 g))``, bounded to ``+-max_bank``; ``|eta| > 90 deg``
        (flying away from the reference point) commands the full bank towards it.
    """
    if l1_distance <= 0.0 or max_bank <= 0.0:
        raise InvalidValueError(f"l1_distance and max_bank must be positive; got {l1_distance}, {max_bank}")
    leg = leg_geometry(position, start, end)
    tn, te = leg.direction
    offset = math.sqrt(max(l1_distance**2 - leg.cross_m**2, 0.0))
    ref_along = leg.along_m + offset
    ref_n = start[0] + tn * ref_along
    ref_e = start[1] + te * ref_along
    ln, le = ref_n - position[0], ref_e - position[1]
    ground_speed = math.hypot(velocity[0], velocity[1])
    if ground_speed < MIN_GROUND_SPEED:
        vn, ve = math.cos(heading), math.sin(heading)
        speed = MIN_GROUND_SPEED
    else:
        vn, ve = velocity[0] / ground_speed, velocity[1] / ground_speed
        speed = ground_speed
    eta = math.atan2(vn * le - ve * ln, vn * ln + ve * le)  # > 0: reference point to the right
    line_of_sight = max(math.hypot(ln, le), 1e-6)
    sin_eta = math.copysign(1.0, eta) if abs(eta) > math.pi / 2 else math.sin(eta)
    lateral = 2.0 * speed**2 * sin_eta / max(line_of_sight, l1_distance)
    return max(-max_bank, min(max_bank, math.atan2(lateral, gravity)))
