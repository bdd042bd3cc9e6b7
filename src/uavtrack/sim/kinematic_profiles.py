"""Moved to :mod:`uavtrack.sim.logs.kinematic_profiles`; this path is kept for one release."""

from .logs.kinematic_profiles import *  # noqa: F403
