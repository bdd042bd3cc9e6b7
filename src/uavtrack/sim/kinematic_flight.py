"""Moved to :mod:`uavtrack.sim.logs.kinematic_flight`; this path is kept for one release."""

from .logs.kinematic_flight import *  # noqa: F403
