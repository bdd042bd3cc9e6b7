"""Reader of PX4 ULog files through pyulog, the ``[logs]`` extra (docs/theory/attitude-filters.md, log readers).

pyulog is imported when :func:`read_ulog` runs, never at import time of this module.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.errors import LogFormatError, MissingDependencyError

from .types import AirStream, FlightLog, GpsStream, ImuStream, MagStream, ReferenceStream, ThrottleStream
from .utils import (
    as_channel,
    as_time,
    check_accel_units,
    check_gyro_units,
    require_file,
    sha256_of,
    zero_rows_to_nan,
)

__all__ = ["ULOG_TOPICS", "PyulogMissingError", "read_ulog"]

IMU_TOPIC = "sensor_combined"
MAG_TOPIC = "vehicle_magnetometer"
GPS_TOPICS = ("vehicle_gps_position", "sensor_gps")
AIR_TOPIC = "airspeed"
THROTTLE_TOPICS = ("actuator_controls_0", "vehicle_thrust_setpoint")
ATTITUDE_TOPIC = "vehicle_attitude"
ULOG_TOPICS = (IMU_TOPIC, MAG_TOPIC, *GPS_TOPICS, AIR_TOPIC, *THROTTLE_TOPICS, ATTITUDE_TOPIC)
"""Every topic the reader loads (multi-instance topics: instance 0 only)."""


class PyulogMissingError(MissingDependencyError):
    """pyulog is not installed: ``pip install uavtrack[logs]``.

    A :class:`uavtrack.errors.MissingDependencyError`, hence also an :class:`ImportError`.
    """


def _load(path: Path) -> Any:
    try:
        from pyulog import ULog
    except ImportError as exc:
        raise PyulogMissingError(
            "read_ulog needs pyulog, which is not installed: pip install uavtrack[logs]"
        ) from exc
    try:
        return ULog(str(path), message_name_filter_list=list(ULOG_TOPICS))
    except Exception as exc:  # pyulog raises ULogException and low-level struct/index errors
        raise LogFormatError(f"{path}: expected a ULog file, pyulog could not parse it: {exc}") from exc


class _Topic:
    """The fields of one logged topic, with times in s relative to ``origin_us`` (its own first stamp if None)."""

    def __init__(self, name: str, data: Mapping[str, Any], origin_us: float | None) -> None:
        self.name = name
        self.data = data
        stamp_us = as_time(f"{name}.timestamp", self._raw("timestamp"))
        self.origin_us = float(stamp_us[0]) if origin_us is None else origin_us
        self.t = (stamp_us - self.origin_us) * 1e-6

    def _raw(self, field: str) -> Any:
        if field not in self.data:
            found = ", ".join(sorted(self.data))
            raise LogFormatError(f"topic {self.name}: missing field {field!r}; found fields {found}")
        return self.data[field]

    def __contains__(self, field: str) -> bool:
        return field in self.data

    def field(self, field: str) -> FloatArray:
        return as_channel(f"{self.name}.{field}", self._raw(field), self.t.size)

    def vector(self, field: str, size: int = 3) -> FloatArray:
        """An array field ``field[0] ... field[size-1]`` as (N, size)."""
        return np.column_stack([self.field(f"{field}[{i}]") for i in range(size)])


def _gps(topic: _Topic) -> GpsStream:
    if "latitude_deg" in topic:
        lat, lon = topic.field("latitude_deg"), topic.field("longitude_deg")
    else:
        lat, lon = topic.field("lat") * 1e-7, topic.field("lon") * 1e-7
    alt = topic.field("altitude_msl_m") if "altitude_msl_m" in topic else topic.field("alt") * 1e-3
    vel = np.column_stack([topic.field(f"vel_{axis}_m_s") for axis in "ned"])
    fix = topic.field("fix_type") if "fix_type" in topic else None
    return GpsStream(t=topic.t, lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned=vel, fix=fix)


def read_ulog(path: str | Path) -> FlightLog:
    """Read a PX4 ULog file into a :class:`FlightLog` (topic table below).

    Topics (instance 0 of each; fallbacks across PX4 versions):

    * IMU: ``sensor_combined``: ``gyro_rad`` (rad/s), ``accelerometer_m_s2`` (specific force, FRD);
    * magnetometer: ``vehicle_magnetometer``: ``magnetometer_ga`` (gauss, ``unit`` "G");
    * GPS: ``vehicle_gps_position`` or else ``sensor_gps``: ``lat``/``lon`` (1e-7°) or
      ``latitude_deg``/``longitude_deg``; ``alt`` (mm) or ``altitude_msl_m``; ``vel_n_m_s``,
      ``vel_e_m_s``, ``vel_d_m_s``; ``fix_type`` as ``fix``. Every message is one epoch (the topic is
      published once per receiver solution), ``tow`` NaN;
    * optional: ``airspeed``: ``indicated_airspeed_m_s`` (IAS); throttle ``actuator_controls_0``:
      ``control[3]`` or else ``vehicle_thrust_setpoint``: ``xyz[0]``; reference ``vehicle_attitude``:
      ``q`` (scalar first, body to NED, as uavtrack), valid everywhere.

    Times: each topic's own ``timestamp`` (µs, the autopilot's boot clock), converted to s relative to
    the first ``sensor_combined`` timestamp, so the IMU starts at 0; the origin is kept in
    ``meta["time_origin_us"]``. Streams keep samples that precede the origin (negative times).

    Parameters
    ----------
    path
        The ``.ulg`` file.

    Returns
    -------
    FlightLog

    Raises
    ------
    PyulogMissingError
        A :class:`~uavtrack.errors.MissingDependencyError` (an :class:`ImportError`) when pyulog is not
        installed (``pip install uavtrack[logs]``).
    LogFormatError
        A missing file, an unparsable file, missing IMU / magnetometer / GPS topics (all listed), a
        missing field, or a malformed channel (malformed-log checks, docs/theory/attitude-filters.md).
    """
    source = require_file(path)
    ulog = _load(source)
    topics: dict[str, Mapping[str, Any]] = {}
    for dataset in ulog.data_list:
        if dataset.multi_id == 0:
            topics.setdefault(dataset.name, dataset.data)

    gps_name = next((name for name in GPS_TOPICS if name in topics), None)
    missing = [name for name in (IMU_TOPIC, MAG_TOPIC) if name not in topics]
    if gps_name is None:
        missing.append(" or ".join(GPS_TOPICS))
    if missing or gps_name is None:
        raise LogFormatError(
            f"{source}: missing ULog topics {', '.join(missing)} (IMU, magnetometer and GPS are required)"
        )

    imu_topic = _Topic(IMU_TOPIC, topics[IMU_TOPIC], None)
    origin_us = imu_topic.origin_us

    def topic(name: str) -> _Topic:
        return _Topic(name, topics[name], origin_us)

    gyro = imu_topic.vector("gyro_rad")
    accel = zero_rows_to_nan(imu_topic.vector("accelerometer_m_s2"))
    check_accel_units(f"{IMU_TOPIC}.accelerometer_m_s2", accel)
    check_gyro_units(f"{IMU_TOPIC}.gyro_rad", gyro, accel)
    mag_topic = topic(MAG_TOPIC)
    mag = MagStream(t=mag_topic.t, field=zero_rows_to_nan(mag_topic.vector("magnetometer_ga")), unit="G")
    gps = _gps(topic(gps_name))

    air = None
    if AIR_TOPIC in topics:
        air_topic = topic(AIR_TOPIC)
        air = AirStream(t=air_topic.t, speed=air_topic.field("indicated_airspeed_m_s"), kind="IAS")
    throttle = None
    if THROTTLE_TOPICS[0] in topics:
        controls = topic(THROTTLE_TOPICS[0])
        throttle = ThrottleStream(t=controls.t, value=controls.field("control[3]"))
    elif THROTTLE_TOPICS[1] in topics:
        thrust = topic(THROTTLE_TOPICS[1])
        throttle = ThrottleStream(t=thrust.t, value=thrust.field("xyz[0]"))
    reference = None
    if ATTITUDE_TOPIC in topics:
        attitude = topic(ATTITUDE_TOPIC)
        q = attitude.vector("q", 4)
        reference = ReferenceStream(t=attitude.t, q_wxyz=q, valid=np.ones(attitude.t.size, dtype=bool))

    meta: dict[str, Any] = {
        "source": str(source),
        "sha256": sha256_of(source),
        "reader": "read_ulog",
        "format": "ulog",
        "declination_deg": 0.0,
        "gyro_range": None,
        "accel_range": None,
        "mag_unit": "G",
        "time_origin_us": origin_us,
        "gps_topic": gps_name,
        "topics": sorted(topics),
        "notes": [
            "times relative to the first sensor_combined timestamp",
            "multi-instance topics: instance 0",
            "declination unknown; 0 assumed",
        ],
    }
    return FlightLog(
        imu=ImuStream(t=imu_topic.t, gyro=gyro, accel=accel),
        mag=mag,
        gps=gps,
        air=air,
        throttle=throttle,
        reference=reference,
        meta=meta,
    )
