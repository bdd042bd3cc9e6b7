"""Operating points of the loops from the wrapper's trim point (docs/theory/ultrastick-model.md:
the 17 m/s trim)."""

from __future__ import annotations

from typing import Any

from .loops import LongitudinalTrim

__all__ = ["lateral_trim_of", "trim_of"]


def trim_of(trim: Any, theta: float) -> LongitudinalTrim:
    """:class:`LongitudinalTrim` from the wrapper's trim point (``elevator_rad``, ``throttle``) and pitch [rad]."""
    elevator = trim.elevator_rad if hasattr(trim, "elevator_rad") else trim.elevator
    return LongitudinalTrim(theta=float(theta), elevator=float(elevator), throttle=float(trim.throttle))


def lateral_trim_of(trim: Any) -> tuple[float, float]:
    """``(delta_a0, delta_r0)`` of the wrapper's trim point [rad] (zero when it has none)."""
    return (float(getattr(trim, "aileron_rad", 0.0)), float(getattr(trim, "rudder_rad", 0.0)))
