"""Nonlinear 6-DOF flight of the Ultrastick 25e through JSBSim (docs/theory/nonlinear-flight.md).

``jsbsim`` (the ``[sim]`` extra) is imported only when a :class:`JSBSimAircraft` is built, so this
package imports without it.
"""

from .actuators import ACTUATOR_DAMPING, ACTUATOR_NATURAL_FREQUENCY, SurfaceActuators
from .definition import (
    AILERON_LIMIT_RAD,
    AIRCRAFT_NAME,
    ELEVATOR_LIMIT_RAD,
    RUDDER_LIMIT_RAD,
    SURFACE_LIMITS_RAD,
    aircraft_paths,
)
from .jsbsim_aircraft import AircraftState, JSBSimAircraft, TrimPoint, Turbulence
from .sensors import FlightTruthRecord, SensorConfig
from .wind import steady_wind_ned, wind_from

__all__ = [
    "ACTUATOR_DAMPING",
    "ACTUATOR_NATURAL_FREQUENCY",
    "AILERON_LIMIT_RAD",
    "AIRCRAFT_NAME",
    "ELEVATOR_LIMIT_RAD",
    "RUDDER_LIMIT_RAD",
    "SURFACE_LIMITS_RAD",
    "AircraftState",
    "FlightTruthRecord",
    "JSBSimAircraft",
    "SensorConfig",
    "SurfaceActuators",
    "TrimPoint",
    "Turbulence",
    "aircraft_paths",
    "steady_wind_ned",
    "wind_from",
]
