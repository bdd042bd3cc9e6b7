"""Moved to :mod:`uavtrack.sim.linear.engine`; this path is kept for one release."""

from .linear.engine import *  # noqa: F403
