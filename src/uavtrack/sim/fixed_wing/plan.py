"""The flight plan of the nonlinear 6-DOF flight (docs/theory/nonlinear-flight.md,
autopilot and flight plan).

A :class:`FlightPlan` is the thesis' HIL path as data: standing on the runway, full-throttle
take-off roll with the rudder holding the runway heading, rotation, climb to the cruise altitude,
waypoint legs (a right turn, level flight with roll doublets, a horizontal figure eight, level
flight with roll doublets), the approach on the extended runway centre line, flare, touchdown,
roll-out to a stop with brakes and a final standing period.

Positions are NED metres about the runway origin (where the aircraft stands at ``t = 0``),
altitudes are metres above the runway, angles are given in degrees in the plan (``*_deg`` fields,
as a user edits them) and converted to radians by the autopilot. :func:`plan_from_mapping` builds
a plan from a plain mapping (the parsed TOML file of ``experiments/fly``) and names the offending
key in every validation error; :func:`default_plan` is the packaged default.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np

from ...errors import InvalidValueError

__all__ = [
    "DEFAULT_RUNWAY_HEADING_DEG",
    "FEEDBACK_MODES",
    "IDENTIFICATION_SHAPES",
    "MIN_FINAL_STAND_S",
    "MIN_STAND_S",
    "FlightPlan",
    "Waypoint",
    "default_plan",
    "describe",
    "figure_eight",
    "plan_from_mapping",
]

MIN_STAND_S = 15.0
"""Shortest initial standing period [s] (the estimator's initialization window)."""
MIN_FINAL_STAND_S = 10.0
"""Shortest final standing period [s]."""
FEEDBACK_MODES = ("truth", "estimate")
"""What the roll channel is fed: the true roll angle or the estimator's."""

IDENTIFICATION_SHAPES = ("3211", "doublet")
"""Pulse shapes of the identification manoeuvre: the 3-2-1-1 (``+3T, -2T, +T, -T``) or a doublet (``+T, -T``)."""

Feedback = Literal["truth", "estimate"]
IdentificationShape = Literal["3211", "doublet"]


def _number(key: str, value: object, *, low: float | None = None, high: float | None = None,
            low_open: bool = False) -> float:
    """``value`` as a finite float inside the bounds, or an error naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InvalidValueError(f"plan key '{key}' must be a number; got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise InvalidValueError(f"plan key '{key}' must be finite; got {value!r}")
    if low is not None and (number <= low if low_open else number < low):
        relation = ">" if low_open else ">="
        raise InvalidValueError(f"plan key '{key}' must be {relation} {low:g}; got {number:g}")
    if high is not None and number > high:
        raise InvalidValueError(f"plan key '{key}' must be <= {high:g}; got {number:g}")
    return number


@dataclass(frozen=True)
class Waypoint:
    """A point of the route; passed when the aircraft comes within ``radius_m`` horizontally.

    Attributes
    ----------
    north_m, east_m : float
        Horizontal position about the runway origin [m].
    altitude_m : float
        Altitude above the runway held on the leg towards this waypoint [m].
    radius_m : float
        Acceptance radius [m].
    doublets : bool
        Fly the plan's roll doublets on the leg towards this waypoint.
    identification : bool
        Fly the plan's identification manoeuvre (open-loop aileron and rudder sequences added to the
        autopilot's surface commands) on the leg towards this waypoint; not together with ``doublets``.
    """

    north_m: float
    east_m: float
    altitude_m: float
    radius_m: float = 25.0
    doublets: bool = False
    identification: bool = False

    def __post_init__(self) -> None:
        for name in ("north_m", "east_m"):
            object.__setattr__(self, name, _number(f"waypoints.{name}", getattr(self, name)))
        object.__setattr__(self, "altitude_m", _number("waypoints.altitude_m", self.altitude_m, low=10.0))
        object.__setattr__(self, "radius_m", _number("waypoints.radius_m", self.radius_m, low=0.0, low_open=True))
        for name in ("doublets", "identification"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidValueError(
                    f"plan key 'waypoints.{name}' must be true or false; got {getattr(self, name)!r}")
        if self.doublets and self.identification:
            raise InvalidValueError("plan key 'waypoints.identification' cannot be true on a leg with doublets = true; "
                                    "fly them on different legs")

    @property
    def position(self) -> tuple[float, float]:
        """``(north, east)`` [m]."""
        return (self.north_m, self.east_m)


@dataclass(frozen=True)
class FlightPlan:
    """Every number of the test flight (docs/theory/nonlinear-flight.md, autopilot and flight plan).

    Attributes
    ----------
    waypoints : tuple of Waypoint
        The route after the climb-out, in order; the last one should lie before the approach.
    runway_heading_deg : float
        Heading of the runway (take-off and landing direction) [deg from north].
    stand_s : float
        Initial standing time, brakes on, engine idle [s] (at least :data:`MIN_STAND_S`).
    takeoff_throttle : float
        Throttle of the take-off roll and the climb (1 = full).
    rotation_speed_mps : float
        Airspeed at which the autopilot rotates [m/s].
    climb_pitch_deg : float
        Largest pitch attitude commanded in the rotation and climb [deg].
    cruise_altitude_m : float
        Altitude of the climb target [m above the runway].
    cruise_speed_mps : float
        Airspeed held in flight [m/s].
    max_bank_deg : float
        Bound of the guidance's roll command [deg].
    max_climb_rate_mps : float
        Bound of the commanded climb rate [m/s].
    doublet_amplitude_deg : float
        Roll-doublet amplitude [deg]: ``+A`` for ``doublet_hold_s``, then ``-A`` for as long.
    doublet_hold_s : float
        Duration of each half of a doublet [s].
    doublet_count : int
        Doublets per doublet leg.
    doublet_lead_s : float
        Time from being established on a doublet leg (on its line, wings level) to its first
        doublet [s].
    doublet_gap_s : float
        Time between the doublets of a leg [s] (guidance).
    identification_shape : {"3211", "doublet"}
        Pulse shape of the identification sequences (:data:`IDENTIFICATION_SHAPES`).
    identification_pulse_s : float
        Base pulse length ``T`` of the sequences [s] (a 3-2-1-1 lasts ``7 T``, a doublet ``2 T``); the
        25 Hz autopilot samples it, so a whole number of 0.04 s steps is exact.
    identification_aileron_deg, identification_rudder_deg : float
        Amplitudes of the aileron and of the rudder sequence [deg], added to the autopilot's surface
        commands (package signs: ``delta_a > 0`` rolls right, ``delta_r > 0`` is trailing edge left); 0
        leaves that surface's sequence out.
    identification_lead_s : float
        Time from being established on an identification leg (as for the doublets) to its first
        sequence [s].
    identification_gap_s : float
        Quiet time after each sequence, before the next one and before the manoeuvre's end [s].
    identification_count : int
        Repetitions of the pair (aileron sequence, rudder sequence) on each identification leg.
    approach_length_m : float
        Length of the straight final approach before the touchdown point [m].
    approach_altitude_m : float
        Altitude at the start of the final approach [m]; the glide path descends linearly from it.
    approach_speed_mps : float
        Airspeed of the final approach [m/s].
    touchdown_m : float
        Distance of the aim point from the runway origin along the runway heading [m].
    flare_height_m : float
        Height of the wheels above the runway at which the flare begins [m].
    flare_sink_rate_mps : float
        Sink rate aimed at in the flare [m/s].
    brake_delay_s : float
        Time after touchdown before the brakes are applied [s].
    final_stand_s : float
        Final standing time after the stop [s] (at least :data:`MIN_FINAL_STAND_S`).
    sink_rate_limit_mps : float
        Largest acceptable sink rate in the second before touchdown [m/s] (the check of
        docs/theory/nonlinear-flight.md; 1.5 m/s, our choice).
    max_duration_s : float
        Safety bound on the whole flight [s].
    feedback : {"truth", "estimate"}
        What the roll channel measures: the true state, or the attitude filter run in the loop
        (:mod:`~uavtrack.sim.fixed_wing.onboard`).
    """

    waypoints: tuple[Waypoint, ...]
    runway_heading_deg: float = 0.0
    stand_s: float = 20.0
    takeoff_throttle: float = 1.0
    rotation_speed_mps: float = 13.0
    climb_pitch_deg: float = 12.0
    cruise_altitude_m: float = 70.0
    cruise_speed_mps: float = 17.0
    max_bank_deg: float = 35.0
    max_climb_rate_mps: float = 2.5
    doublet_amplitude_deg: float = 20.0
    doublet_hold_s: float = 3.0
    doublet_count: int = 2
    doublet_lead_s: float = 3.0
    doublet_gap_s: float = 5.0
    identification_shape: IdentificationShape = "3211"
    identification_pulse_s: float = 0.32
    identification_aileron_deg: float = 3.0
    identification_rudder_deg: float = 2.0
    identification_lead_s: float = 3.0
    identification_gap_s: float = 5.0
    identification_count: int = 2
    approach_length_m: float = 450.0
    approach_altitude_m: float = 25.0
    approach_speed_mps: float = 15.0
    touchdown_m: float = 40.0
    flare_height_m: float = 2.0
    flare_sink_rate_mps: float = 0.35
    brake_delay_s: float = 1.0
    final_stand_s: float = 12.0
    sink_rate_limit_mps: float = 1.5
    max_duration_s: float = 900.0
    feedback: Feedback = "truth"

    def __post_init__(self) -> None:
        if not isinstance(self.waypoints, Sequence) or isinstance(self.waypoints, str) or not self.waypoints:
            raise InvalidValueError(
                f"plan key 'waypoints' must be a non-empty list of waypoints; got {self.waypoints!r}")
        if not all(isinstance(w, Waypoint) for w in self.waypoints):
            raise InvalidValueError("plan key 'waypoints' must hold Waypoint entries")
        object.__setattr__(self, "waypoints", tuple(self.waypoints))
        bounds: dict[str, tuple[float | None, float | None, bool]] = {
            "runway_heading_deg": (-360.0, 360.0, False),
            "stand_s": (MIN_STAND_S, None, False),
            "takeoff_throttle": (0.0, 1.0, True),
            "rotation_speed_mps": (5.0, None, False),
            "climb_pitch_deg": (0.0, 25.0, True),
            "cruise_altitude_m": (10.0, None, False),
            "cruise_speed_mps": (5.0, None, False),
            "max_bank_deg": (0.0, 60.0, True),
            "max_climb_rate_mps": (0.0, None, True),
            "doublet_amplitude_deg": (0.0, 45.0, False),
            "doublet_hold_s": (0.0, None, True),
            "doublet_lead_s": (0.0, None, False),
            "doublet_gap_s": (0.0, None, False),
            "identification_pulse_s": (0.0, 2.0, True),
            "identification_aileron_deg": (0.0, 15.0, False),
            "identification_rudder_deg": (0.0, 10.0, False),
            "identification_lead_s": (0.0, None, False),
            "identification_gap_s": (0.0, None, False),
            "approach_length_m": (0.0, None, True),
            "approach_altitude_m": (1.0, None, False),
            "approach_speed_mps": (5.0, None, False),
            "touchdown_m": (None, None, False),
            "flare_height_m": (0.0, None, True),
            "flare_sink_rate_mps": (0.0, None, True),
            "brake_delay_s": (0.0, None, False),
            "final_stand_s": (MIN_FINAL_STAND_S, None, False),
            "sink_rate_limit_mps": (0.0, None, True),
            "max_duration_s": (0.0, None, True),
        }
        for key, (low, high, low_open) in bounds.items():
            object.__setattr__(self, key, _number(key, getattr(self, key), low=low, high=high, low_open=low_open))
        for key in ("doublet_count", "identification_count"):
            count = getattr(self, key)
            if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
                raise InvalidValueError(f"plan key '{key}' must be a whole number >= 0; got {count!r}")
            object.__setattr__(self, key, int(count))
        if self.identification_shape not in IDENTIFICATION_SHAPES:
            raise InvalidValueError(f"plan key 'identification_shape' must be one of {IDENTIFICATION_SHAPES}; "
                                    f"got {self.identification_shape!r}")
        if self.feedback not in FEEDBACK_MODES:
            raise InvalidValueError(f"plan key 'feedback' must be one of {FEEDBACK_MODES}; got {self.feedback!r}")
        if self.approach_speed_mps > self.cruise_speed_mps + 5.0:
            raise InvalidValueError(
                f"plan key 'approach_speed_mps' must not exceed cruise_speed_mps + 5 = "
                f"{self.cruise_speed_mps + 5.0:g} m/s; got {self.approach_speed_mps:g}"
            )
        if self.rotation_speed_mps > self.cruise_speed_mps:
            raise InvalidValueError(
                f"plan key 'rotation_speed_mps' must not exceed cruise_speed_mps = {self.cruise_speed_mps:g} m/s; "
                f"got {self.rotation_speed_mps:g}"
            )

    # ------------------------------------------------------------------ geometry
    @property
    def runway_direction(self) -> tuple[float, float]:
        """Unit vector ``(north, east)`` of the runway heading."""
        heading = math.radians(self.runway_heading_deg)
        return (math.cos(heading), math.sin(heading))

    @property
    def touchdown_point(self) -> tuple[float, float]:
        """``(north, east)`` of the aim point on the runway centre line [m]."""
        n, e = self.runway_direction
        return (self.touchdown_m * n, self.touchdown_m * e)

    @property
    def approach_entry(self) -> tuple[float, float]:
        """``(north, east)`` where the straight final approach begins [m]."""
        n, e = self.runway_direction
        distance = self.touchdown_m - self.approach_length_m
        return (distance * n, distance * e)

    @property
    def glide_slope_deg(self) -> float:
        """Angle of the glide path from the approach entry to the aim point [deg]."""
        return math.degrees(math.atan2(self.approach_altitude_m, self.approach_length_m))

    @property
    def identifies(self) -> bool:
        """Some waypoint's leg flies the identification manoeuvre."""
        return any(w.identification for w in self.waypoints)

    @property
    def identification_pulses(self) -> tuple[int, ...]:
        """Signed pulse lengths of one sequence in units of ``identification_pulse_s``: ``(3, -2, 1, -1)`` or
        ``(1, -1)``."""
        return (3, -2, 1, -1) if self.identification_shape == "3211" else (1, -1)

    @property
    def identification_sequence_s(self) -> float:
        """Duration of one sequence (one surface) [s]."""
        return sum(abs(n) for n in self.identification_pulses) * self.identification_pulse_s

    @property
    def identification_duration_s(self) -> float:
        """Duration of a leg's manoeuvre [s], from its first pulse to the end of the gap after its last
        sequence: ``identification_count`` times (aileron sequence, gap, rudder sequence, gap)."""
        return self.identification_count * 2.0 * (self.identification_sequence_s + self.identification_gap_s)

    def to_mapping(self) -> dict[str, Any]:
        """The plan as the plain mapping :func:`plan_from_mapping` reads (the TOML layout)."""
        out: dict[str, Any] = {}
        for field in fields(self):
            value = getattr(self, field.name)
            if field.name == "waypoints":
                value = [{f.name: getattr(w, f.name) for f in fields(Waypoint)} for w in value]
            out[field.name] = value
        return out


_PLAN_KEYS = tuple(f.name for f in fields(FlightPlan))
_WAYPOINT_KEYS = tuple(f.name for f in fields(Waypoint))


def plan_from_mapping(mapping: Mapping[str, Any], *, base: FlightPlan | None = None) -> FlightPlan:
    """Build a :class:`FlightPlan` from a mapping (a parsed TOML file).

    Parameters
    ----------
    mapping
        Keys are the fields of :class:`FlightPlan`; any key left out keeps the value of ``base``.
        ``waypoints`` is a list of tables with the fields of :class:`Waypoint`; a waypoint's
        ``altitude_m`` defaults to the plan's ``cruise_altitude_m``.
    base
        The plan supplying the missing keys (default :func:`default_plan`).

    Raises
    ------
    InvalidValueError
        For an unknown key or a bad value; the message names the key (``waypoints[3].radius_m``).
    """
    if not isinstance(mapping, Mapping):
        raise InvalidValueError(f"a flight plan must be a mapping of keys to values; got {type(mapping).__name__}")
    unknown = sorted(set(mapping) - set(_PLAN_KEYS))
    if unknown:
        raise InvalidValueError(f"unknown plan key '{unknown[0]}'; the keys are {', '.join(_PLAN_KEYS)}")
    base = default_plan() if base is None else base
    values: dict[str, Any] = {key: getattr(base, key) for key in _PLAN_KEYS}
    values.update({key: value for key, value in mapping.items() if key != "waypoints"})
    if "waypoints" in mapping:
        raw = mapping["waypoints"]
        if not isinstance(raw, Sequence) or isinstance(raw, str | bytes) or not raw:
            raise InvalidValueError(f"plan key 'waypoints' must be a non-empty list of tables; got {raw!r}")
        cruise = mapping.get("cruise_altitude_m", base.cruise_altitude_m)
        values["waypoints"] = tuple(_waypoint(i, entry, cruise) for i, entry in enumerate(raw))
    try:
        return FlightPlan(**values)
    except TypeError as exc:  # pragma: no cover - the keys are checked above
        raise InvalidValueError(f"bad flight plan: {exc}") from exc


def _waypoint(index: int, entry: object, cruise_altitude: object) -> Waypoint:
    prefix = f"waypoints[{index}]"
    if not isinstance(entry, Mapping):
        raise InvalidValueError(f"plan key '{prefix}' must be a table with north_m, east_m, ...; got {entry!r}")
    unknown = sorted(set(entry) - set(_WAYPOINT_KEYS))
    if unknown:
        raise InvalidValueError(f"unknown plan key '{prefix}.{unknown[0]}'; the keys are {', '.join(_WAYPOINT_KEYS)}")
    for key in ("north_m", "east_m"):
        if key not in entry:
            raise InvalidValueError(f"plan key '{prefix}.{key}' is missing")
    values = dict(entry)
    values.setdefault("altitude_m", cruise_altitude)
    try:
        return Waypoint(**values)
    except InvalidValueError as exc:
        raise InvalidValueError(str(exc).replace("'waypoints.", f"'{prefix}.")) from exc


def figure_eight(center: tuple[float, float], half_length_m: float, axis_deg: float, altitude_m: float,
                 *, points: int = 12, radius_m: float = 25.0) -> tuple[Waypoint, ...]:
    """Waypoints of a horizontal figure eight (lemniscate of Bernoulli), crossing point excluded.

    The lemniscate ``x = a cos s / (1 + sin^2 s)``, ``y = a sin s cos s / (1 + sin^2 s)`` has its
    long axis (length ``2 a``) along ``axis_deg`` (from north) and its tightest radius of curvature,
    ``a / 3``, at the lobe tips. Starting just after the crossing point (``s = -pi / 2``) it is sampled
    at ``points`` equally spaced parameters per loop and ends back near the crossing point. The path
    crosses the centre at 45 deg to the axis and flies the lobe on the ``axis_deg`` side first.
    """
    a = float(half_length_m)
    axis = math.radians(axis_deg)
    cos_axis, sin_axis = math.cos(axis), math.sin(axis)
    out = []
    for k in range(1, points):
        s = -math.pi / 2 + 2.0 * math.pi * k / points
        denominator = 1.0 + math.sin(s) ** 2
        x = a * math.cos(s) / denominator
        y = a * math.sin(s) * math.cos(s) / denominator
        north = center[0] + x * cos_axis - y * sin_axis
        east = center[1] + x * sin_axis + y * cos_axis
        out.append(Waypoint(round(north, 1) + 0.0, round(east, 1) + 0.0, altitude_m, radius_m))
    return tuple(out)


DEFAULT_RUNWAY_HEADING_DEG = 270.0
"""Runway heading of the default plan [deg]: west, into the default wind of the flights (about
6 m/s from 277 deg, the Thor flight's; docs/theory/nonlinear-flight.md), as a pilot picks the runway."""


def _runway_point(along: float, right: float, heading_deg: float) -> tuple[float, float]:
    """``(north, east)`` of a point ``along`` metres down the runway heading and ``right`` metres to its right."""
    heading = math.radians(heading_deg)
    north = along * math.cos(heading) - right * math.sin(heading)
    east = along * math.sin(heading) + right * math.cos(heading)
    return (round(north, 1) + 0.0, round(east, 1) + 0.0)


def default_plan() -> FlightPlan:
    """The default test flight (the thesis' HIL path, our numbers).

    In runway coordinates (metres along the runway heading, metres to its right): climb-out to 450 m
    along, a right turn, a 650 m doublet leg to the right of the runway, a horizontal figure eight
    (lemniscate, long axis 2 x 300 m across the runway line, tightest radius 100 m), an 800 m
    doublet leg back parallel to the runway, a base leg descending to 35 m and a right turn onto
    the 450 m final approach (glide path from 25 m) to the aim point 40 m down the runway. The
    runway heads :data:`DEFAULT_RUNWAY_HEADING_DEG`; the waypoints are stored in NED. Acceptance
    radius 40 m: L1 guidance at up to 35 deg of bank cuts the corners of the route by up to about
    25 m in the default wind (23 m/s ground speed downwind).
    """
    cruise, heading = 70.0, DEFAULT_RUNWAY_HEADING_DEG

    def point(along: float, right: float, altitude: float = cruise, doublets: bool = False) -> Waypoint:
        north, east = _runway_point(along, right, heading)
        return Waypoint(north, east, altitude, 40.0, doublets=doublets)

    center = _runway_point(620.0, 1150.0, heading)
    eight = figure_eight(center, 300.0, heading + 90.0, cruise, points=12, radius_m=40.0)
    route = [
        point(450.0, 0.0),
        point(600.0, 150.0),
        point(600.0, 800.0, doublets=True),
        *eight,
        point(500.0, 1300.0),
        point(-300.0, 1300.0, doublets=True),
        point(-600.0, 1000.0, 50.0),
        point(-620.0, 250.0, 35.0),
    ]
    return FlightPlan(waypoints=tuple(route), runway_heading_deg=heading, cruise_altitude_m=cruise)


def describe(plan: FlightPlan) -> str:
    """One line per leg, for logs and reports."""
    lines = [f"runway heading {plan.runway_heading_deg:g} deg, cruise {plan.cruise_altitude_m:g} m at "
             f"{plan.cruise_speed_mps:g} m/s, {len(plan.waypoints)} waypoints"]
    for i, w in enumerate(plan.waypoints):
        lines.append(f"  {i:2d}: N {w.north_m:8.1f}  E {w.east_m:8.1f}  h {w.altitude_m:5.1f}  r {w.radius_m:4.1f}"
                     + ("  doublets" if w.doublets else "") + ("  identification" if w.identification else ""))
    return "\n".join(lines)

