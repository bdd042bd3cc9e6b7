"""Moved to :mod:`uavtrack.sim.robust.corner_plants`; this path is kept for one release."""

from .robust.corner_plants import *  # noqa: F403
