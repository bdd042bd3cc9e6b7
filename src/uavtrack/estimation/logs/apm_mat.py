"""Reader of ArduPilot DataFlash logs exported to MATLAB by Mission Planner (docs/theory/attitude-filters.md).

Each message type ``NAME`` is a matrix whose columns are named by the cell array ``NAME_label``;
columns are found by name, never by position, because the set changes between firmware versions.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.conventions import DEG, euler_to_quaternion
from uavtrack.errors import LogFormatError

from .types import AirStream, FlightLog, GpsStream, ImuStream, MagStream, ReferenceStream, ThrottleStream, TimedChannel
from .utils import (
    LogUnitWarning,
    as_channel,
    as_time,
    check_accel_units,
    check_gyro_units,
    gps_epochs,
    load_mat,
    require_file,
    sha256_of,
    zero_rows_to_nan,
)

__all__ = ["VZ_MIN_CORRELATION", "read_apm_mat"]

VZ_MIN_CORRELATION = 0.5
"""``|corr(VZ, dAlt/dt)|`` needed to decide the sign of ``GPS.VZ``; below it VZ is kept as logged (down)."""


class _Table:
    """One Mission Planner message table: its columns by name."""

    def __init__(self, mat: dict[str, Any], name: str) -> None:
        label_name = f"{name}_label"
        missing = [key for key in (name, label_name) if key not in mat]
        if missing:
            raise LogFormatError(f"missing table {name}: expected the variables {name} and {label_name}, "
                                 f"{' and '.join(missing)} not found")
        labels = [str(item).strip() for item in np.atleast_1d(mat[label_name]).ravel()]
        data = np.asarray(mat[name])
        if data.dtype.kind not in "biuf":
            raise LogFormatError(f"table {name}: expected a numeric matrix, found values of type {data.dtype}")
        if data.ndim == 1 and data.size == len(labels):
            data = data.reshape(1, -1)  # squeeze_me turned a one-row table into a vector
        if data.ndim != 2 or data.shape[1] != len(labels):
            raise LogFormatError(
                f"table {name}: expected {len(labels)} columns to match {label_name}, found shape {data.shape}"
            )
        self.name = name
        self.labels = labels
        self.data = np.array(data, dtype=float)

    def __contains__(self, column: str) -> bool:
        return column in self.labels

    def column(self, column: str) -> FloatArray:
        """The column named ``column``, or a :class:`LogFormatError` naming it."""
        if column not in self.labels:
            raise LogFormatError(
                f"table {self.name}: missing column {column!r}; found columns {', '.join(self.labels)}"
            )
        return as_channel(f"{self.name}.{column}", self.data[:, self.labels.index(column)], self.data.shape[0])

    def time(self, column: str = "TimeMS") -> FloatArray:
        """A time column in ms as s."""
        return as_time(f"{self.name}.{column}", self.column(column)) / 1000.0

    def columns(self, *names: str) -> FloatArray:
        return np.column_stack([self.column(name) for name in names])


def _degrees(lat: FloatArray, lon: FloatArray) -> tuple[FloatArray, FloatArray, bool]:
    """Lat/Lng in degrees; |Lat| > 90 or |Lng| > 180 means units of 1e-7° (rescaled with a warning)."""
    if np.max(np.abs(lat[np.isfinite(lat)]), initial=0.0) > 90.0 or np.max(
        np.abs(lon[np.isfinite(lon)]), initial=0.0
    ) > 180.0:
        warnings.warn(
            "GPS.Lat/Lng exceed ±90°/±180°: reading them as units of 1e-7 degrees", LogUnitWarning, stacklevel=3
        )
        return lat * 1e-7, lon * 1e-7, True
    return lat, lon, False


def _vz_down(
    t: FloatArray, alt: FloatArray, vz: FloatArray, good: FloatArray
) -> tuple[FloatArray, str, float | None]:
    """``VZ`` positive down: negated when it correlates positively with dAlt/dt (then it is "up").

    The check uses the rows selected by ``good`` (epochs with a good fix) whose time increases.
    Returns the down velocity, the decision (``"down"``, ``"up-negated"``, ``"unverified"``) and the
    correlation (None when it cannot be computed: fewer than 5 usable epochs, or constant signals).
    """
    ok = np.asarray(good, dtype=bool) & np.isfinite(t) & np.isfinite(alt) & np.isfinite(vz)
    t_ok, alt_ok, vz_ok = t[ok], alt[ok], vz[ok]
    increasing = np.concatenate([[True], np.diff(t_ok) > 0]) if t_ok.size else np.zeros(0, dtype=bool)
    t_ok, alt_ok, vz_ok = t_ok[increasing], alt_ok[increasing], vz_ok[increasing]
    if t_ok.size >= 5:
        climb = np.gradient(alt_ok, t_ok)
        if np.std(climb) > 0.0 and np.std(vz_ok) > 0.0:
            corr = float(np.corrcoef(vz_ok, climb)[0, 1])
            if corr >= VZ_MIN_CORRELATION:
                warnings.warn(
                    f"GPS.VZ correlates with the rate of GPS.Alt (r = {corr:.2f}), so it is positive up: negated "
                    "to NED down",
                    LogUnitWarning,
                    stacklevel=3,
                )
                return -vz, "up-negated", corr
            if corr <= -VZ_MIN_CORRELATION:
                return vz, "down", corr
            return vz, "unverified", corr
    return vz, "unverified", None


def read_apm_mat(path: str | Path) -> FlightLog:
    """Read a Mission Planner ``.mat`` export of an ArduPilot DataFlash log (column table below).

    Loads with ``scipy.io.loadmat(path, squeeze_me=True)``. Times: ``TimeMS`` (boot clock, ms) in every
    table except ``GPS``, whose boot time is ``T`` and whose ``TimeMS`` is the GPS time of week, kept
    as ``tow`` (s) for epoch detection. All times are the boot clock in s, not shifted.

    * IMU: ``GyrX GyrY GyrZ`` (rad/s), ``AccX AccY AccZ`` (m/s², specific force, FRD).
    * MAG: ``MagX MagY MagZ`` in milligauss (``unit`` "mG"), offsets already applied by the firmware;
      ``OfsX OfsY OfsZ``, when present, go to ``extras["mag_offsets"]`` and are not subtracted again.
    * GPS: ``Status`` as ``fix`` (good when ≥ 3), ``Lat Lng`` (°; |Lat| > 90 means 1e-7°, rescaled
      with a :class:`~uavtrack.estimation.logs.utils.LogUnitWarning`), ``Alt`` (m),
      v_ned = (Spd cos GCrs, Spd sin GCrs, VZ). The sign of ``VZ`` is checked against the rate of
      ``Alt``: a correlation ≥ 0.5 means VZ is positive up, and it is negated to NED down with a
      warning; ≤ −0.5 confirms down; otherwise it is kept as logged (ArduPilot logs the NED z
      velocity) and ``meta["gps_vz_sign"]`` says "unverified". Epochs where ``TimeMS`` (tow) changes.
    * Optional: ``NTUN.Arspd`` (IAS), ``CTUN.ThrOut`` (percent, divided by 100), ``ATT.Roll Pitch Yaw``
      (°, ZYX Euler) as the reference, valid everywhere.

    Parameters
    ----------
    path
        The ``.mat`` file.

    Returns
    -------
    FlightLog

    Raises
    ------
    LogFormatError
        A missing file, table or column (named), or a malformed channel (malformed-log checks,
        docs/theory/attitude-filters.md).
    """
    source = require_file(path)
    mat = load_mat(source, "Mission Planner (ArduPilot)", squeeze_me=True)

    imu_table = _Table(mat, "IMU")
    t_imu = imu_table.time()
    gyro = imu_table.columns("GyrX", "GyrY", "GyrZ")
    accel = zero_rows_to_nan(imu_table.columns("AccX", "AccY", "AccZ"))
    check_accel_units("IMU.AccX/AccY/AccZ", accel)
    check_gyro_units("IMU.GyrX/GyrY/GyrZ", gyro, accel)

    mag_table = _Table(mat, "MAG")
    t_mag = mag_table.time()
    mag = MagStream(t=t_mag, field=zero_rows_to_nan(mag_table.columns("MagX", "MagY", "MagZ")), unit="mG")
    extras: dict[str, TimedChannel] = {}
    if all(name in mag_table for name in ("OfsX", "OfsY", "OfsZ")):
        extras["mag_offsets"] = TimedChannel(t=t_mag, value=mag_table.columns("OfsX", "OfsY", "OfsZ"))

    gps_table = _Table(mat, "GPS")
    t_gps = gps_table.time("T")
    tow = gps_table.time("TimeMS") if "TimeMS" in gps_table else None
    lat, lon, rescaled = _degrees(gps_table.column("Lat"), gps_table.column("Lng"))
    alt = gps_table.column("Alt")
    speed, course = gps_table.column("Spd"), gps_table.column("GCrs") * DEG
    status = gps_table.column("Status")
    vel = np.column_stack([speed * np.cos(course), speed * np.sin(course), gps_table.column("VZ")])
    epochs = gps_epochs(t_gps, tow, lat, lon, alt, vel, include_first=True)
    vz, vz_sign, vz_corr = _vz_down(t_gps[epochs], alt[epochs], vel[epochs, 2], status[epochs] >= 3)
    vel = vel[epochs]
    vel[:, 2] = vz
    gps = GpsStream(
        t=t_gps[epochs],
        lat_deg=lat[epochs],
        lon_deg=lon[epochs],
        alt_m=alt[epochs],
        vel_ned=vel,
        tow=None if tow is None else tow[epochs],
        fix=status[epochs],
    )

    air = None
    if "NTUN" in mat:
        ntun = _Table(mat, "NTUN")
        air = AirStream(t=ntun.time(), speed=ntun.column("Arspd"), kind="IAS")
    throttle = None
    if "CTUN" in mat:
        ctun = _Table(mat, "CTUN")
        throttle = ThrottleStream(t=ctun.time(), value=ctun.column("ThrOut") / 100.0)
    reference = None
    if "ATT" in mat:
        att = _Table(mat, "ATT")
        euler = att.columns("Roll", "Pitch", "Yaw") * DEG
        t_att = att.time()
        reference = ReferenceStream(
            t=t_att,
            q_wxyz=euler_to_quaternion(euler[:, 0], euler[:, 1], euler[:, 2]),
            valid=np.ones(t_att.size, dtype=bool),
        )

    meta: dict[str, Any] = {
        "source": str(source),
        "sha256": sha256_of(source),
        "reader": "read_apm_mat",
        "format": "apm-mat",
        "declination_deg": 0.0,
        "gyro_range": None,
        "accel_range": None,
        "mag_unit": "mG",
        "time_base": "boot clock (TimeMS, GPS.T) in s",
        "gps_latlon_rescaled": rescaled,
        "gps_vz_sign": vz_sign,
        "gps_vz_alt_rate_correlation": vz_corr,
        "notes": [
            "mag offsets already applied by the firmware; OfsX/Y/Z kept in extras['mag_offsets']",
            f"GPS.VZ sign: {vz_sign}",
            "declination unknown; 0 assumed",
        ],
    }
    return FlightLog(
        imu=ImuStream(t=t_imu, gyro=gyro, accel=accel),
        mag=mag,
        gps=gps,
        air=air,
        throttle=throttle,
        reference=reference,
        extras=extras,
        meta=meta,
    )
