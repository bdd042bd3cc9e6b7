"""Moved to :mod:`uavtrack.sim.robust.linear_form`; this path is kept for one release."""

from .robust.linear_form import *  # noqa: F403
