"""The packaged JSBSim definition of the Ultrastick 25e (docs/theory/nonlinear-flight.md, aircraft definition).

This module is the only place that locates the package data of the aircraft: the JSBSim root folder
holding ``aircraft/ultrastick25e/ultrastick25e.xml`` and its ``engine/`` folder (the motor and the
propeller). It is an I/O edge in the sense of docs/architecture.md: it returns paths, nothing reads the
files but JSBSim itself. The constants below are the figures the wrapper shares with the XML.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ...conventions import DEG

__all__ = [
    "AILERON_LIMIT_RAD",
    "AIRCRAFT_NAME",
    "ELEVATOR_LIMIT_RAD",
    "RUDDER_LIMIT_RAD",
    "SURFACE_LIMITS_RAD",
    "aircraft_paths",
]

AIRCRAFT_NAME = "ultrastick25e"
"""Model name: the folder and file name of the definition under ``aircraft/``."""

AILERON_LIMIT_RAD = 25.0 * DEG
"""Aileron limit ±25° (docs/theory/ultrastick-model.md, limits)."""
ELEVATOR_LIMIT_RAD = 25.0 * DEG
"""Elevator limit ±25° (ours; the data give none)."""
RUDDER_LIMIT_RAD = 10.0 * DEG
"""Rudder limit ±10° (docs/theory/ultrastick-model.md, limits)."""
SURFACE_LIMITS_RAD = (AILERON_LIMIT_RAD, ELEVATOR_LIMIT_RAD, RUDDER_LIMIT_RAD)
"""Limits of ``(delta_a, delta_e, delta_r)``; the XML channels use the same numbers (``<gain>``)."""


def aircraft_paths() -> tuple[Path, Path, Path]:
    """Return the JSBSim ``(root_dir, aircraft_path, engine_path)`` of the packaged definition.

    ``FGFDMExec(root_dir=str(root))`` followed by ``set_aircraft_path("aircraft")`` and
    ``set_engine_path(str(engine.relative_to(root)))`` loads ``ultrastick25e``; the paths are the
    installed package's own (editable or wheel install alike).
    """
    root = Path(str(resources.files(__package__)))
    aircraft = root / "aircraft"
    engine = aircraft / AIRCRAFT_NAME / "engine"
    return root, aircraft, engine
