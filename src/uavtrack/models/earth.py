"""Flat-earth helpers shared by the sensor generators (docs/conventions.md; docs/theory/nonlinear-flight.md, sensors).

Both the kinematic generator (:mod:`uavtrack.sim.logs.kinematic_flight`) and the 6-DOF sensor models
(:mod:`uavtrack.models.flight.sensors`) turn NED offsets from a runway origin into GPS latitude, longitude and
altitude, and build the earth magnetic field from its magnitude, dip and declination. The world is flat and
non-rotating (docs/conventions.md): latitude and longitude are the NED offsets over a sphere of radius
:data:`EARTH_RADIUS_M`, the longitude scaled by the cosine of the origin's latitude.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray
from ..conventions import DEG

__all__ = [
    "DEFAULT_FIELD_NED",
    "EARTH_RADIUS_M",
    "FIELD_DIP_DEG",
    "FIELD_STRENGTH_G",
    "GPS_ORIGIN",
    "GPS_TOW0_S",
    "MAX_ORIGIN_LATITUDE_DEG",
    "earth_field_ned",
    "geodetic_to_ned",
    "ned_to_geodetic",
]

EARTH_RADIUS_M = 6378137.0
"""Radius [m] of the flat-earth conversion from NED offsets to latitude and longitude."""

GPS_ORIGIN = (44.7, -93.0, 300.0)
"""Default latitude [deg], longitude [deg] and altitude [m] of the NED origin."""

GPS_TOW0_S = 345600.0
"""GPS time of week [s] at t = 0 (a Thursday, 00:00)."""

MAX_ORIGIN_LATITUDE_DEG = 89.0
"""The flat-earth conversion is refused for origins at or beyond this latitude [deg] (the cosine vanishes)."""

FIELD_STRENGTH_G = 0.54
"""Default earth field magnitude [G] (Thor's in-flight value; docs/theory/attitude-filters.md, Thor flight)."""

FIELD_DIP_DEG = 72.0
"""Default magnetic dip [deg], positive down (Thor's in-flight value; docs/theory/attitude-filters.md, Thor flight)."""

DEFAULT_FIELD_NED = (
    FIELD_STRENGTH_G * np.cos(FIELD_DIP_DEG * DEG),
    0.0,
    FIELD_STRENGTH_G * np.sin(FIELD_DIP_DEG * DEG),
)
"""Earth field [G]: 0.54 G at 72° dip, declination 0 (Thor's in-flight values; docs/theory/attitude-filters.md)."""


def earth_field_ned(strength: float, dip_deg: float, declination_deg: float) -> FloatArray:
    """The earth magnetic field in NED from its magnitude, dip and declination (docs/conventions.md).

    Parameters
    ----------
    strength : float
        Field magnitude (any unit; the sensors use gauss).
    dip_deg : float
        Dip (inclination) [deg], positive when the field points below the horizon (northern hemisphere).
    declination_deg : float
        Declination D [deg], positive east: the horizontal field points to the geographic azimuth D.

    Returns
    -------
    numpy.ndarray (3,)
        ``strength (cos dip cos D, cos dip sin D, sin dip)``.
    """
    dip, declination = dip_deg * DEG, declination_deg * DEG
    horizontal = strength * np.cos(dip)
    return np.array([horizontal * np.cos(declination), horizontal * np.sin(declination), strength * np.sin(dip)])


def ned_to_geodetic(pos_ned: ArrayLike, origin: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Flat-earth latitude, longitude and altitude of NED offsets from ``origin`` (docs/conventions.md).

    Parameters
    ----------
    pos_ned : array_like (K, 3)
        NED offsets [m] from the origin.
    origin : array_like (3,)
        Latitude [deg], longitude [deg] and altitude [m] of the NED origin; the caller checks that the
        latitude lies within ±:data:`MAX_ORIGIN_LATITUDE_DEG`.

    Returns
    -------
    lat_deg, lon_deg, alt_m : numpy.ndarray (K,)
        ``lat = lat0 + n / R``, ``lon = lon0 + e / (R cos lat0)`` (in degrees) and ``alt = alt0 − d``.
    """
    pos = np.asarray(pos_ned, dtype=float)
    lat0, lon0, alt0 = (float(x) for x in np.asarray(origin, dtype=float))
    lat = lat0 + pos[:, 0] / EARTH_RADIUS_M / DEG
    lon = lon0 + pos[:, 1] / (EARTH_RADIUS_M * np.cos(lat0 * DEG)) / DEG
    return lat, lon, alt0 - pos[:, 2]


def geodetic_to_ned(lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike, origin: ArrayLike) -> FloatArray:
    """The inverse of :func:`ned_to_geodetic`: NED offsets [m] ``(K, 3)`` of flat-earth positions."""
    lat0, lon0, alt0 = (float(x) for x in np.asarray(origin, dtype=float))
    north = (np.asarray(lat_deg, dtype=float) - lat0) * DEG * EARTH_RADIUS_M
    east = (np.asarray(lon_deg, dtype=float) - lon0) * DEG * EARTH_RADIUS_M * np.cos(lat0 * DEG)
    return np.column_stack([north, east, alt0 - np.asarray(alt_m, dtype=float)])
