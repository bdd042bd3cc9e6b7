"""Array type aliases used in annotations (float64 / complex128 arrays of any shape)."""

from __future__ import annotations

from typing import Any

from numpy.typing import NDArray

FloatArray = NDArray[Any]
"""A float array (float64 by construction at the public entry points)."""
ComplexArray = NDArray[Any]
"""A complex array, e.g. eigenvalues."""
