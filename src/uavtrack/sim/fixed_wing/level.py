"""Trimmed level flight under the autopilot (docs/theory/nonlinear-flight.md, checks).

The check: "A trimmed level flight at 17 m/s holds altitude and heading within small bounds for
60 s without the autopilot's integrators saturating." :func:`fly_level` starts the aircraft in its
level trim, engages the :class:`~uavtrack.sim.fixed_wing.autopilot.Autopilot` in its cruise phase on a
straight leg along the trim heading (guidance, roll channel, altitude and airspeed hold) and records
what the check needs at the control rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ...conventions import wrap_angle
from ...design.controller import Controller
from ...errors import InvalidValueError
from ...models.ultrastick import SAMPLE_TIME
from .aircraft_protocol import FlightAircraft
from .autopilot import CRUISE, Autopilot, AutopilotGains, AutopilotMemory
from .flight import nav_input
from .loops import LongitudinalMemory
from .plan import FlightPlan, Waypoint, default_plan
from .trim import lateral_trim_of, trim_of

__all__ = ["LevelHoldResult", "fly_level"]


@dataclass(frozen=True, eq=False)
class LevelHoldResult:
    """Control-rate samples of a level flight under the autopilot.

    Attributes
    ----------
    t : (T,)
        Time [s].
    altitude, heading, airspeed, phi : (T,)
        Altitude [m], heading [rad], airspeed [m/s], roll [rad].
    climb_integral, speed_integral : (T,)
        The integrators of the climb-rate and airspeed loops.
    climb_integral_limit, speed_integral_limit : float
        Their bounds.
    altitude_ref, heading_ref, airspeed_ref : float
        The trim altitude [m], heading [rad] and airspeed [m/s].
    """

    t: FloatArray
    altitude: FloatArray
    heading: FloatArray
    airspeed: FloatArray
    phi: FloatArray
    climb_integral: FloatArray
    speed_integral: FloatArray
    climb_integral_limit: float
    speed_integral_limit: float
    altitude_ref: float
    heading_ref: float
    airspeed_ref: float

    @property
    def max_altitude_error(self) -> float:
        """Largest ``|h - h_ref|`` [m]."""
        return float(np.max(np.abs(self.altitude - self.altitude_ref)))

    @property
    def max_heading_error(self) -> float:
        """Largest ``|psi - psi_ref|`` [rad] (wrapped)."""
        return float(np.max(np.abs([wrap_angle(float(v) - self.heading_ref) for v in self.heading])))

    @property
    def max_airspeed_error(self) -> float:
        """Largest ``|V - V_ref|`` [m/s]."""
        return float(np.max(np.abs(self.airspeed - self.airspeed_ref)))

    @property
    def integrator_usage(self) -> float:
        """Largest integrator magnitude as a fraction of its bound (1 = saturated)."""
        return float(max(np.max(np.abs(self.climb_integral)) / self.climb_integral_limit,
                         np.max(np.abs(self.speed_integral)) / self.speed_integral_limit))


def fly_level(aircraft: FlightAircraft, controller: Controller, *, duration_s: float = 60.0,
              airspeed_mps: float = 17.0, altitude_m: float = 100.0, heading_rad: float = 0.0,
              gains: AutopilotGains | None = None, plan: FlightPlan | None = None) -> LevelHoldResult:
    """Level flight from the trim under the autopilot (module docstring).

    Parameters
    ----------
    aircraft
        The 6-DOF aircraft; it is reset to its level trim.
    controller
        The roll channel's lateral controller.
    duration_s
        Flight time [s].
    airspeed_mps, altitude_m, heading_rad
        Trim condition; the autopilot holds them (a straight leg along ``heading_rad``).
    gains
        Autopilot gains (default :class:`AutopilotGains`).
    plan
        Plan whose limits apply (default :func:`default_plan`); its route is replaced by the leg.
    """
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise InvalidValueError(f"duration_s must be a positive number of seconds; got {duration_s!r}")
    dt = float(aircraft.dt)
    decimation = int(round(SAMPLE_TIME / dt))
    point = aircraft.reset_trimmed(airspeed_mps=airspeed_mps, altitude_m=altitude_m, heading_rad=heading_rad)
    state = aircraft.state()
    far = 1.0e5
    start = (float(state.pos_ned[0]), float(state.pos_ned[1]))
    target = Waypoint(start[0] + far * math.cos(heading_rad), start[1] + far * math.sin(heading_rad), altitude_m,
                      radius_m=30.0)
    base = default_plan() if plan is None else plan
    flight_plan = FlightPlan(**{**{k: getattr(base, k) for k in base.__dataclass_fields__},
                                "waypoints": (target,), "cruise_speed_mps": airspeed_mps,
                                "cruise_altitude_m": altitude_m})
    autopilot = Autopilot(flight_plan, controller, gains=gains, trim=trim_of(point, float(point.theta_rad)),
                          lateral_trim=lateral_trim_of(point))
    nav = nav_input(state)
    memory = AutopilotMemory(
        phase=CRUISE, phase_since=nav.t, waypoint=0, passed=(False,), leg_start=start, leg_since=nav.t,
        ground_altitude=0.0, lateral=autopilot.lateral.initial_memory(), longitudinal=LongitudinalMemory(),
        phi_ref=0.0, applied=lateral_trim_of(point), airborne_since=nav.t - 10.0, lifted_off=True,
        touchdown_time=math.nan, stop_time=math.nan)
    steps = int(round(duration_s / SAMPLE_TIME))
    rows = np.empty((steps + 1, 7))
    for k in range(steps + 1):
        rows[k] = (state.t, -state.pos_ned[2], state.euler[2], nav.airspeed, state.euler[0],
                   memory.longitudinal.climb_integral, memory.longitudinal.speed_integral)
        if k == steps:
            break
        command, memory = autopilot.step(memory, nav)
        aircraft.command(command.aileron, command.elevator, command.rudder, command.throttle, command.brake)
        aircraft.step(decimation)
        state = aircraft.state()
        nav = nav_input(state)
    g = autopilot.gains.longitudinal
    return LevelHoldResult(
        t=rows[:, 0], altitude=rows[:, 1], heading=rows[:, 2], airspeed=rows[:, 3], phi=rows[:, 4],
        climb_integral=rows[:, 5], speed_integral=rows[:, 6],
        climb_integral_limit=g.climb_integral_limit, speed_integral_limit=g.speed_integral_limit,
        altitude_ref=altitude_m,
        heading_ref=heading_rad, airspeed_ref=airspeed_mps)
