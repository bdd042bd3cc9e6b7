"""Moved to :mod:`uavtrack.sim.linear.batch`; this path is kept for one release."""

from .linear.batch import *  # noqa: F403
