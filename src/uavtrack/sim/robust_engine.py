"""Moved to :mod:`uavtrack.sim.robust.engine`; this path is kept for one release."""

from .robust.engine import *  # noqa: F403
from .robust.engine import _settling_windows as _settling_windows
