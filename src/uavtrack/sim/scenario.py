"""Moved to :mod:`uavtrack.sim.linear.scenario`; this path is kept for one release."""

from .linear.scenario import *  # noqa: F403
