"""The flight-log type every reader returns and the simulator writes (docs/conventions.md, time bases).

Each stream has its own time base in seconds. Arrays are float64, read-only, in SI units and radians,
with the body frame FRD and the world frame NED. Values that a sensor did not deliver are NaN (never
zero placeholders); the readers translate the placeholders of each format.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavtrack._types import FloatArray
from uavtrack._validation import readonly
from uavtrack.errors import LogFormatError

__all__ = [
    "AirStream",
    "FlightLog",
    "GpsStream",
    "ImuStream",
    "MagStream",
    "ReferenceStream",
    "ThrottleStream",
    "TimedChannel",
    "TruthStream",
]


def _frozen_array(stream: str, name: str, value: Any, columns: int | None, length: int | None) -> FloatArray:
    array = readonly(value, float)
    expected = "(N,)" if columns is None else f"(N, {columns})"
    if columns is None and array.ndim != 1:
        raise LogFormatError(f"{stream}.{name}: expected shape {expected}, found {array.shape}")
    if columns is not None and (array.ndim != 2 or array.shape[1] != columns):
        raise LogFormatError(f"{stream}.{name}: expected shape {expected}, found {array.shape}")
    if length is not None and array.shape[0] != length:
        raise LogFormatError(
            f"{stream}.{name}: expected {length} rows to match {stream}.t, found {array.shape[0]}"
        )
    return array


def _time(stream: str, value: Any) -> FloatArray:
    t = _frozen_array(stream, "t", value, None, None)
    if t.size and not np.all(np.isfinite(t)):
        raise LogFormatError(f"{stream}.t: expected finite times in s, found {int(np.sum(~np.isfinite(t)))} non-finite")
    return t


@dataclass(frozen=True)
class ImuStream:
    """Strapdown IMU: ``gyro`` (N, 3) in rad/s and ``accel`` (N, 3) specific force in m/s², body FRD."""

    t: FloatArray
    gyro: FloatArray
    accel: FloatArray

    def __post_init__(self) -> None:
        t = _time("imu", self.t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "gyro", _frozen_array("imu", "gyro", self.gyro, 3, t.size))
        object.__setattr__(self, "accel", _frozen_array("imu", "accel", self.accel, 3, t.size))


@dataclass(frozen=True)
class MagStream:
    """Magnetometer: ``field`` (M, 3) in body FRD, in the unit named by ``unit`` (normalized by the filter)."""

    t: FloatArray
    field: FloatArray
    unit: str = "G"

    def __post_init__(self) -> None:
        t = _time("mag", self.t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "field", _frozen_array("mag", "field", self.field, 3, t.size))


@dataclass(frozen=True)
class GpsStream:
    """One row per GPS epoch: position in degrees and metres, ``vel_ned`` (K, 3) in m/s.

    ``tow`` is the receiver time of week in s (NaN where the log has none) and ``fix`` the fix quality
    (NaN where unknown; a good fix is ``>= 3`` in the u-blox / ArduPilot numbering).
    """

    t: FloatArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    alt_m: FloatArray
    vel_ned: FloatArray
    tow: FloatArray | None = None
    fix: FloatArray | None = None

    def __post_init__(self) -> None:
        t = _time("gps", self.t)
        n = t.size
        object.__setattr__(self, "t", t)
        for name in ("lat_deg", "lon_deg", "alt_m"):
            object.__setattr__(self, name, _frozen_array("gps", name, getattr(self, name), None, n))
        object.__setattr__(self, "vel_ned", _frozen_array("gps", "vel_ned", self.vel_ned, 3, n))
        for name in ("tow", "fix"):
            value = getattr(self, name)
            filled = np.full(n, np.nan) if value is None else value
            object.__setattr__(self, name, _frozen_array("gps", name, filled, None, n))


@dataclass(frozen=True)
class AirStream:
    """Air data: ``speed`` in m/s of the given ``kind`` ("IAS", "EAS" or "TAS"); optional ``aoa``/``aos`` in rad."""

    t: FloatArray
    speed: FloatArray
    kind: str = "IAS"
    aoa: FloatArray | None = None
    aos: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("IAS", "EAS", "TAS"):
            raise LogFormatError(f"air.kind: expected 'IAS', 'EAS' or 'TAS', found {self.kind!r}")
        t = _time("air", self.t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "speed", _frozen_array("air", "speed", self.speed, None, t.size))
        for name in ("aoa", "aos"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _frozen_array("air", name, value, None, t.size))


@dataclass(frozen=True)
class ThrottleStream:
    """Normalized throttle command (1 = full)."""

    t: FloatArray
    value: FloatArray

    def __post_init__(self) -> None:
        t = _time("throttle", self.t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "value", _frozen_array("throttle", "value", self.value, None, t.size))


@dataclass(frozen=True)
class ReferenceStream:
    """A reference attitude (an onboard estimate, or the truth of a simulated log, ``label="truth"``)."""

    t: FloatArray
    q_wxyz: FloatArray
    valid: FloatArray
    label: str = "onboard"

    def __post_init__(self) -> None:
        t = _time("reference", self.t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q_wxyz", _frozen_array("reference", "q_wxyz", self.q_wxyz, 4, t.size))
        valid = readonly(self.valid, bool)
        if valid.shape != t.shape:
            raise LogFormatError(f"reference.valid: expected shape {t.shape}, found {valid.shape}")
        object.__setattr__(self, "valid", valid)


@dataclass(frozen=True)
class TruthStream:
    """The exact state of a simulated flight (generators and the 6-DOF simulator only).

    ``wind_ned`` is the direction the air moves toward (m/s); ``bias`` is the gyro bias in rad/s, one row
    per sample so that a bias may step during the flight.
    """

    t: FloatArray
    q_wxyz: FloatArray
    bias: FloatArray
    wind_ned: FloatArray
    pos_ned: FloatArray
    vel_ned: FloatArray
    airspeed: FloatArray
    on_ground: FloatArray

    def __post_init__(self) -> None:
        t = _time("truth", self.t)
        n = t.size
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q_wxyz", _frozen_array("truth", "q_wxyz", self.q_wxyz, 4, n))
        for name in ("bias", "wind_ned", "pos_ned", "vel_ned"):
            object.__setattr__(self, name, _frozen_array("truth", name, getattr(self, name), 3, n))
        object.__setattr__(self, "airspeed", _frozen_array("truth", "airspeed", self.airspeed, None, n))
        on_ground = readonly(self.on_ground, bool)
        if on_ground.shape != t.shape:
            raise LogFormatError(f"truth.on_ground: expected shape {t.shape}, found {on_ground.shape}")
        object.__setattr__(self, "on_ground", on_ground)


@dataclass(frozen=True)
class TimedChannel:
    """A named extra channel with its own time base (surface commands, onboard biases, autopilot mode...)."""

    t: FloatArray
    value: FloatArray

    def __post_init__(self) -> None:
        t = _time("extras", self.t)
        object.__setattr__(self, "t", t)
        value = readonly(self.value, float)
        if value.shape[:1] != t.shape:
            raise LogFormatError(f"extras.value: expected {t.size} rows to match its t, found shape {value.shape}")
        object.__setattr__(self, "value", value)


@dataclass(frozen=True)
class FlightLog:
    """A flight log in uavtrack conventions (docs/conventions.md).

    Attributes
    ----------
    imu, mag, gps
        The required streams (``gps`` may hold zero epochs).
    air, throttle, reference, truth
        Optional streams (None when the log has none).
    extras
        Named channels with their own time base.
    events
        Named event times in s, such as ``{"liftoff": 213.0}``.
    meta
        Metadata: ``source``, ``sha256``, ``reader``, ``declination_deg``, ``gyro_range``, ``accel_range``,
        ``notes`` and any reader-specific values (JSON-serializable).
    """

    imu: ImuStream
    mag: MagStream
    gps: GpsStream
    air: AirStream | None = None
    throttle: ThrottleStream | None = None
    reference: ReferenceStream | None = None
    truth: TruthStream | None = None
    extras: dict[str, TimedChannel] = field(default_factory=dict)
    events: dict[str, float] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Length of the IMU record in s."""
        t = self.imu.t
        return float(t[-1] - t[0]) if t.size else 0.0
