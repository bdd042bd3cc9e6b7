"""Steady wind of the 6-DOF flight (docs/theory/nonlinear-flight.md, wind; docs/conventions.md).

A steady wind is given as a speed and the meteorological direction it blows **from** (``6 m/s from 277°``,
the W case of thesis Section 4.5). The simulator, JSBSim and the truth use the NED vector the air moves **toward**
(docs/conventions.md, wind direction): ``w_n = V (cos ψ_W, sin ψ_W, 0)`` with ``ψ_W = from − 180°``.
JSBSim takes that vector in ft/s (:func:`wind_ned_fps`); the truth stores it in m/s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..._types import FloatArray
from ..._validation import as_vector, finite_number
from ...conventions import DEG, RAD_TO_DEG
from ...errors import InvalidValueError

__all__ = [
    "FOOT_M",
    "THESIS_WIND_FROM_DEG",
    "THESIS_WIND_SPEED_MPS",
    "case_wind_ned",
    "steady_wind_ned",
    "wind_from",
    "wind_ned_fps",
]

THESIS_WIND_SPEED_MPS = 6.0
"""Wind speed [m/s] of the W cases (thesis Section 4.5), close to Thor's 6.4 m/s."""

THESIS_WIND_FROM_DEG = 277.0
"""Direction the W-case wind blows from [deg] (thesis Section 4.5), close to Thor's 276°."""

FOOT_M = 0.3048
"""One international foot in metres (JSBSim's length unit)."""


def steady_wind_ned(speed_mps: float, from_deg: float) -> FloatArray:
    """The NED wind vector [m/s] the air moves toward, from a speed and the direction it blows from.

    Parameters
    ----------
    speed_mps : float
        Wind speed [m/s], ``>= 0``.
    from_deg : float
        Meteorological direction [deg] the wind blows from (clockwise from north; 270 = from the west).

    Returns
    -------
    numpy.ndarray (3,)
        ``V (cos ψ_W, sin ψ_W, 0)`` with ``ψ_W = from − 180°`` (docs/conventions.md).

    Raises
    ------
    InvalidValueError
        A negative or non-finite speed, a non-finite direction.
    """
    speed = finite_number("speed_mps", speed_mps)
    if speed < 0.0:
        raise InvalidValueError(f"speed_mps must be >= 0 m/s; got {speed_mps!r}")
    toward = (finite_number("from_deg", from_deg) - 180.0) * DEG
    return np.array([speed * np.cos(toward), speed * np.sin(toward), 0.0])


def wind_from(wind_ned: ArrayLike) -> tuple[float, float]:
    """Horizontal speed [m/s] and the "from" direction [deg, in [0, 360)] of a NED wind vector (toward).

    The inverse of :func:`steady_wind_ned` for a horizontal wind; a calm wind reports the direction 0.
    """
    wind = as_vector("wind_ned", wind_ned, 3, "NED wind in m/s")
    speed = float(np.hypot(wind[0], wind[1]))
    toward = float(np.arctan2(wind[1], wind[0]) * RAD_TO_DEG) if speed > 0.0 else 180.0
    return speed, float(np.mod(toward + 180.0, 360.0))


def case_wind_ned(
    wind: bool, *, speed_mps: float = THESIS_WIND_SPEED_MPS, from_deg: float = THESIS_WIND_FROM_DEG
) -> FloatArray:
    """The steady wind [m/s, NED, toward] of a flight with or without wind (the W / NW cases, thesis Section 4.5).

    Parameters
    ----------
    wind : bool
        False (NW): no wind; True (W): ``speed_mps`` from ``from_deg``.
    speed_mps, from_deg : float
        Speed [m/s] and "from" direction [deg] of the W wind (:func:`steady_wind_ned`).

    Returns
    -------
    numpy.ndarray (3,)

    Raises
    ------
    InvalidValueError
        ``wind`` not a bool (a case name is parsed one layer up, :func:`uavtrack.experiments.fly.cases.parse_case`).

    Examples
    --------
    >>> case_wind_ned(False)
    array([0., 0., 0.])
    >>> speed, from_deg = wind_from(case_wind_ned(True))
    >>> round(speed, 6), round(from_deg, 6)
    (6.0, 277.0)
    """
    if not isinstance(wind, bool | np.bool_):
        raise InvalidValueError(f"wind must be a bool (True: the W wind, False: none); got {wind!r}")
    if not wind:
        return np.zeros(3)
    return steady_wind_ned(speed_mps, from_deg)


def wind_ned_fps(wind_ned: ArrayLike) -> FloatArray:
    """A NED wind vector [m/s] in ft/s, the unit of JSBSim's ``atmosphere/wind-*-fps`` properties."""
    return as_vector("wind_ned", wind_ned, 3, "NED wind in m/s") / FOOT_M
