"""Moved to :mod:`uavtrack.sim.logs.flight_log`; this path is kept for one release."""

from .logs.flight_log import *  # noqa: F403
