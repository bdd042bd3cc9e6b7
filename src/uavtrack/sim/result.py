"""Moved to :mod:`uavtrack.sim.linear.result`; this path is kept for one release."""

from .linear.result import *  # noqa: F403
