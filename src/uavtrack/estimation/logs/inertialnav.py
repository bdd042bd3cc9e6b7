"""Reader of the InertialNav EKF test-harness ``.mat`` layout, e.g. PX4 SwissLog1.

See docs/theory/attitude-filters.md (log readers, the SwissLog1 log).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.conventions import DEG, euler_to_quaternion
from uavtrack.errors import LogFormatError

from .types import AirStream, FlightLog, GpsStream, ImuStream, MagStream, ReferenceStream, TimedChannel
from .utils import (
    LogUnitWarning,
    as_channel,
    as_time,
    changed_rows,
    check_accel_units,
    check_gyro_units,
    get_channel,
    gps_epochs,
    load_mat,
    require_file,
    sha256_of,
    zero_rows_to_nan,
)

__all__ = ["read_inertialnav_mat"]

_HARNESS = ("startTime", "alignTime", "endTime", "EAS2TAS")
_DELAYS = ("msecVelDelay", "msecPosDelay", "msecHgtDelay", "msecMagDelay", "msecTasDelay")


def _scalar(mat: dict[str, Any], name: str) -> float | None:
    if name not in mat:
        return None
    value = np.asarray(mat[name])
    if value.size != 1 or value.dtype.kind not in "biuf":
        raise LogFormatError(f"{name}: expected a numeric scalar, found shape {value.shape} of type {value.dtype}")
    return float(value.reshape(()))


def _course_rad(course: FloatArray) -> FloatArray:
    """``CourseDeg`` in rad: read as radians, with a warning, when its range lies within [0, 2π]."""
    finite = course[np.isfinite(course)]
    if finite.size and finite.min() >= 0.0 and finite.max() <= 2.0 * np.pi:
        warnings.warn(
            f"CourseDeg spans {finite.min():.3f}-{finite.max():.3f}, within [0, 2π]: reading it as radians "
            "despite its name",
            LogUnitWarning,
            stacklevel=3,
        )
        return course
    return course * DEG


def read_inertialnav_mat(path: str | Path, *, eas_to_tas: bool = False) -> FlightLog:
    """Read an InertialNav test-harness log (SwissLog1 layout) into a :class:`FlightLog`.

    * IMU: ``IMUtime``, ``angRate`` (N, 3) rad/s and ``accel`` (N, 3) m/s², body FRD, each sample on
      its own (irregular) time stamp.
    * Magnetometer: ``MagX MagY MagZ`` minus ``MagBiasX/Y/Z`` (0 when absent), in gauss; the channel is
      sample-and-hold on ``MAGtime``, so only the samples whose value differs from the previous one
      are kept (the first sample always).
    * GPS: one row per ``GPStime`` epoch (rows repeating the previous one are dropped);
      v_ned = (GndSpd cos C, GndSpd sin C, VelD) with C = ``CourseDeg``, read as radians with a
      :class:`~uavtrack.estimation.logs.utils.LogUnitWarning` when its range lies within [0, 2π].
    * Air: ``Veas`` on ``ADStime``, kind "EAS"; with ``eas_to_tas`` multiplied by ``EAS2TAS``, kind "TAS".
    * Reference: ``Roll Pitch Yaw`` in degrees on ``ATTtime``, valid everywhere.
    * No throttle. ``HgtBaro`` goes to ``extras["baro_alt"]``; the ``msec*Delay`` values and the
      harness settings (``startTime``, ``alignTime``, ``endTime``, ``EAS2TAS``) go to ``meta``.

    Parameters
    ----------
    path
        The ``.mat`` file (MATLAB v5, flat variables).
    eas_to_tas
        Scale the airspeed by ``EAS2TAS`` and label it TAS.

    Returns
    -------
    FlightLog

    Raises
    ------
    LogFormatError
        A missing file or variable, or a malformed channel (malformed-log checks, docs/theory/attitude-filters.md).
    """
    source = require_file(path)
    mat = load_mat(source, "InertialNav", squeeze_me=True)
    where = str(source)

    def time(name: str) -> FloatArray:
        return as_time(name, get_channel(mat, name, where))

    def channel(name: str, n: int, columns: int | None = None) -> FloatArray:
        return as_channel(name, get_channel(mat, name, where), n, columns)

    t_imu = time("IMUtime")
    gyro = channel("angRate", t_imu.size, 3)
    accel = zero_rows_to_nan(channel("accel", t_imu.size, 3))
    check_accel_units("accel", accel)
    check_gyro_units("angRate", gyro, accel)

    t_mag = time("MAGtime")
    raw = np.column_stack([channel(f"Mag{axis}", t_mag.size) for axis in "XYZ"])
    bias = np.column_stack(
        [channel(f"MagBias{axis}", t_mag.size) if f"MagBias{axis}" in mat else np.zeros(t_mag.size) for axis in "XYZ"]
    )
    field = raw - bias
    new_mag = changed_rows(field)
    mag = MagStream(t=t_mag[new_mag], field=zero_rows_to_nan(field[new_mag]), unit="G")

    t_gps = as_time("GPStime", get_channel(mat, "GPStime", where), allow_empty=True)
    k = t_gps.size
    lat, lon, alt = channel("LatDeg", k), channel("LngDeg", k), channel("Hgt", k)
    speed, course = channel("GndSpd", k), _course_rad(channel("CourseDeg", k))
    vel = np.column_stack([speed * np.cos(course), speed * np.sin(course), channel("VelD", k)])
    epochs = gps_epochs(t_gps, None, lat, lon, alt, vel, include_first=True)
    gps = GpsStream(t=t_gps[epochs], lat_deg=lat[epochs], lon_deg=lon[epochs], alt_m=alt[epochs], vel_ned=vel[epochs])

    harness = {name: _scalar(mat, name) for name in _HARNESS if name in mat}
    delays = {name: _scalar(mat, name) for name in _DELAYS if name in mat}

    air = None
    extras: dict[str, TimedChannel] = {}
    if "ADStime" in mat:
        t_ads = time("ADStime")
        veas = channel("Veas", t_ads.size)
        if eas_to_tas:
            factor = harness.get("EAS2TAS")
            if factor is None:
                raise LogFormatError(f"{where}: eas_to_tas=True needs the scalar 'EAS2TAS', found none")
            air = AirStream(t=t_ads, speed=veas * factor, kind="TAS")
        else:
            air = AirStream(t=t_ads, speed=veas, kind="EAS")
        if "HgtBaro" in mat:
            extras["baro_alt"] = TimedChannel(t=t_ads, value=channel("HgtBaro", t_ads.size))

    reference = None
    if "ATTtime" in mat:
        t_att = time("ATTtime")
        roll, pitch, yaw = (channel(name, t_att.size) * DEG for name in ("Roll", "Pitch", "Yaw"))
        reference = ReferenceStream(
            t=t_att, q_wxyz=euler_to_quaternion(roll, pitch, yaw), valid=np.ones(t_att.size, dtype=bool)
        )

    meta: dict[str, Any] = {
        "source": where,
        "sha256": sha256_of(source),
        "reader": "read_inertialnav_mat",
        "format": "inertialnav",
        "declination_deg": 0.0,
        "gyro_range": None,
        "accel_range": None,
        "mag_unit": "G",
        "harness": harness,
        "delays_ms": delays,
        "eas_to_tas": eas_to_tas,
        "mag_samples_kept": int(new_mag.size),
        "notes": [
            "mag: MagBias* subtracted; new samples detected by a change of value",
            "CourseDeg read as radians when its range lies within [0, 2π]",
            "no throttle channel",
            "declination unknown; 0 assumed",
        ],
    }
    return FlightLog(
        imu=ImuStream(t=t_imu, gyro=gyro, accel=accel),
        mag=mag,
        gps=gps,
        air=air,
        reference=reference,
        extras=extras,
        meta=meta,
    )
