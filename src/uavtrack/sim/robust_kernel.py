"""Moved to :mod:`uavtrack.sim.robust.kernel`; this path is kept for one release.

The names here are copies: to switch the compiled kernel off (``AVAILABLE``), patch the new module.
"""

from .robust.kernel import *  # noqa: F403
