"""Scalar helpers of the control-rate code: numpy's results on Python floats, without the array round trip."""

from __future__ import annotations

import math

__all__ = ["clip"]


def clip(value: float, low: float, high: float) -> float:
    """``float(np.clip(value, low, high))`` for floats, bit for bit.

    NaN in any argument gives NaN; a tie keeps ``value`` (its sign of zero), as numpy's clip does.
    """
    if value != value or low != low or high != high:
        return math.nan
    bounded = value if value >= low else low
    return float(bounded if bounded <= high else high)
