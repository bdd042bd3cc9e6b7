"""Moved to :mod:`uavtrack.sim.quadrotor.loop`; this path is kept for one release."""

from ...sim.quadrotor.loop import *  # noqa: F403
