"""Closed-loop nonlinear flight of the Ultrastick 25e in JSBSim
(docs/theory/nonlinear-flight.md; plant ``nonlinear`` of docs/theory/ultrastick-model.md).

- :mod:`.plan`: the flight plan (:class:`FlightPlan`, :func:`default_plan`, :func:`plan_from_mapping`);
- :mod:`.guidance`: waypoint legs to bounded roll commands (L1 guidance);
- :mod:`.loops`: our pitch / altitude and airspeed hold loops;
- :mod:`.lateral`: the roll channel (a ``design/`` controller with saturation and its 5-sample delay);
- :mod:`.autopilot`: the 25 Hz phase logic of the plan;
- :mod:`.flight`: :func:`fly`, the 200 Hz loop and its :class:`FlightRecord`;
- :mod:`.doublet`: :func:`fly_roll_doublet`, plant ``nonlinear`` of the comparison;
- :mod:`.level`: :func:`fly_level`, the trimmed level-flight hold check.

Nothing here imports JSBSim: the aircraft is passed in (``models.flight``).
"""

from .autopilot import PHASES, UMN_TRIM, Autopilot, AutopilotCommand, AutopilotGains, AutopilotMemory, NavInput
from .doublet import fly_roll_doublet
from .flight import fly
from .lateral import LateralChannel
from .level import LevelHoldResult, fly_level
from .loops import LongitudinalGains, LongitudinalTrim
from .plan import FlightPlan, Waypoint, default_plan, plan_from_mapping
from .record import COMMAND_NAMES, FlightRecord, FlightSummary, summarize

__all__ = [
    "COMMAND_NAMES",
    "PHASES",
    "UMN_TRIM",
    "Autopilot",
    "AutopilotCommand",
    "AutopilotGains",
    "AutopilotMemory",
    "FlightPlan",
    "FlightRecord",
    "FlightSummary",
    "LateralChannel",
    "LevelHoldResult",
    "LongitudinalGains",
    "LongitudinalTrim",
    "NavInput",
    "Waypoint",
    "default_plan",
    "fly",
    "fly_level",
    "fly_roll_doublet",
    "plan_from_mapping",
    "summarize",
]
