"""PX4 ULog files: read_ulog (docs/theory/attitude-filters.md, log readers).

No ULog file is in shared/data and the pyulog wheel ships none, so the files are packed by hand
(``ulog_writer``, from the published ULog format) and read back through pyulog. Tests that need
pyulog skip without the [logs] extra.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from ulog_writer import HEADER_MAGIC, Topic, write_ulog

from uavtrack.errors import LogFormatError, MissingDependencyError, UavtrackError
from uavtrack.estimation.logs import PyulogMissingError, detect_format, read_log, read_ulog

T0_US = 5_000_000
"""Boot-clock time of the first IMU sample, in µs."""


@pytest.fixture
def pyulog() -> object:
    return pytest.importorskip("pyulog")


def _imu(n: int = 100, *, accel_z: float = -9.81, with_accel: bool = True) -> Topic:
    fields = [("uint64_t", "timestamp"), ("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt")]
    if with_accel:
        fields += [("int32_t", "accelerometer_timestamp_relative"), ("float[3]", "accelerometer_m_s2")]
    rows = []
    for i in range(n):
        row: list[object] = [T0_US + 4_000 * i, [0.01, -0.02, 0.03 + 1e-4 * i], 4_000]
        if with_accel:
            row += [0, [0.5, -0.25, accel_z]]
        rows.append(row)
    return Topic("sensor_combined", fields, rows)


def _mag(n: int = 20) -> Topic:
    fields = [("uint64_t", "timestamp"), ("uint32_t", "device_id"), ("float[3]", "magnetometer_ga")]
    rows: list[list[object]] = [[T0_US - 10_000 + 20_000 * i, 1, [0.2, 0.05, 0.43]] for i in range(n)]
    return Topic("vehicle_magnetometer", fields, rows)


def _gps_old(n: int = 5) -> Topic:
    fields = [
        ("uint64_t", "timestamp"),
        ("int32_t", "lat"),
        ("int32_t", "lon"),
        ("int32_t", "alt"),
        ("float", "vel_n_m_s"),
        ("float", "vel_e_m_s"),
        ("float", "vel_d_m_s"),
        ("uint8_t", "fix_type"),
    ]
    rows = [[T0_US + 100_000 * i, 473_890_000 + 10 * i, 80_340_000, 420_500, 3.0, 4.0, -0.5, 3] for i in range(n)]
    return Topic("vehicle_gps_position", fields, rows)


def _gps_new(n: int = 5) -> Topic:
    fields = [
        ("uint64_t", "timestamp"),
        ("double", "latitude_deg"),
        ("double", "longitude_deg"),
        ("double", "altitude_msl_m"),
        ("float", "vel_n_m_s"),
        ("float", "vel_e_m_s"),
        ("float", "vel_d_m_s"),
        ("uint8_t", "fix_type"),
    ]
    return Topic("sensor_gps", fields, [[T0_US + 200_000 * i, 47.1, 8.2, 433.25, 1.0, 2.0, 0.25, 4] for i in range(n)])


def _airspeed() -> Topic:
    fields = [("uint64_t", "timestamp"), ("float", "indicated_airspeed_m_s"), ("float", "true_airspeed_m_s")]
    return Topic("airspeed", fields, [[T0_US + 50_000 * i, 15.5, 16.0] for i in range(8)])


def _attitude() -> Topic:
    q = [0.9238795, 0.0, 0.0, 0.3826834]  # 45° yaw
    rows: list[list[object]] = [[T0_US + 8_000 * i, q] for i in range(10)]
    return Topic("vehicle_attitude", [("uint64_t", "timestamp"), ("float[4]", "q")], rows)


def _controls() -> Topic:
    return Topic(
        "actuator_controls_0",
        [("uint64_t", "timestamp"), ("float[8]", "control")],
        [[T0_US + 10_000 * i, [0.0, 0.1, 0.2, 0.75, 0, 0, 0, 0]] for i in range(6)],
    )


def _thrust() -> Topic:
    return Topic(
        "vehicle_thrust_setpoint",
        [("uint64_t", "timestamp"), ("float[3]", "xyz")],
        [[T0_US + 10_000 * i, [0.4, 0.0, 0.0]] for i in range(6)],
    )


@pytest.mark.usefixtures("pyulog")
def test_full_file_round_trip(tmp_path: Path) -> None:
    path = write_ulog(tmp_path / "flight.ulg", [_imu(), _mag(), _gps_old(), _airspeed(), _attitude(), _controls()])
    log = read_ulog(path)
    assert log.imu.t.size == 100 and log.imu.t[0] == 0.0
    assert np.allclose(np.diff(log.imu.t), 0.004)  # µs -> s
    assert np.allclose(log.imu.gyro[0], [0.01, -0.02, 0.03]) and np.allclose(log.imu.accel, [0.5, -0.25, -9.81])
    assert log.mag.unit == "G" and np.allclose(log.mag.field, [0.2, 0.05, 0.43])
    assert log.mag.t[0] == pytest.approx(-0.01)  # relative to the first IMU timestamp
    gps = log.gps
    assert gps.t.size == 5 and np.allclose(gps.t, 0.1 * np.arange(5))
    assert gps.lat_deg[0] == pytest.approx(47.389) and gps.lon_deg[0] == pytest.approx(8.034)  # 1e-7 deg
    assert gps.alt_m[0] == pytest.approx(420.5)  # mm -> m
    assert np.allclose(gps.vel_ned, [3.0, 4.0, -0.5]) and np.all(gps.fix == 3) and np.all(np.isnan(gps.tow))
    assert log.air.kind == "IAS" and np.allclose(log.air.speed, 15.5)
    assert np.allclose(log.throttle.value, 0.75)  # control[3]
    assert np.allclose(log.reference.q_wxyz, [0.9238795, 0.0, 0.0, 0.3826834], atol=1e-6)
    assert log.reference.valid.all()
    assert log.meta["time_origin_us"] == T0_US and log.meta["reader"] == "read_ulog"


@pytest.mark.usefixtures("pyulog")
def test_newer_topics_fallbacks(tmp_path: Path) -> None:
    path = write_ulog(tmp_path / "new.ulg", [_imu(), _mag(), _gps_new(), _thrust()])
    log = read_ulog(path)
    assert log.meta["gps_topic"] == "sensor_gps"
    assert np.allclose(log.gps.lat_deg, 47.1) and np.allclose(log.gps.alt_m, 433.25) and np.all(log.gps.fix == 4)
    assert np.allclose(log.throttle.value, 0.4)  # vehicle_thrust_setpoint.xyz[0]
    assert log.air is None and log.reference is None


@pytest.mark.usefixtures("pyulog")
def test_missing_gps_topic(tmp_path: Path) -> None:
    path = write_ulog(tmp_path / "nogps.ulg", [_imu(), _mag()])
    with pytest.raises(LogFormatError, match=r"missing ULog topics vehicle_gps_position or sensor_gps"):
        read_ulog(path)


@pytest.mark.usefixtures("pyulog")
def test_missing_topics_are_all_listed(tmp_path: Path) -> None:
    path = write_ulog(tmp_path / "imu_only.ulg", [_airspeed()])
    listed = r"sensor_combined, vehicle_magnetometer, vehicle_gps_position or sensor_gps"
    with pytest.raises(LogFormatError, match=listed):
        read_ulog(path)


@pytest.mark.usefixtures("pyulog")
def test_missing_field(tmp_path: Path) -> None:
    path = write_ulog(tmp_path / "noacc.ulg", [_imu(with_accel=False), _mag(), _gps_old()])
    with pytest.raises(LogFormatError, match=r"topic sensor_combined: missing field 'accelerometer_m_s2\[0\]'"):
        read_ulog(path)


@pytest.mark.usefixtures("pyulog")
def test_accel_in_g(tmp_path: Path) -> None:
    path = write_ulog(tmp_path / "g.ulg", [_imu(accel_z=-1.0), _mag(), _gps_old()])
    with pytest.raises(LogFormatError, match=r"accelerometer_m_s2.*\(units of g\?\)"):
        read_ulog(path)


@pytest.mark.usefixtures("pyulog")
def test_unparsable_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.ulg"
    path.write_bytes(b"not a ulog file at all")
    with pytest.raises(LogFormatError, match="pyulog could not parse it"):
        read_ulog(path)


@pytest.mark.usefixtures("pyulog")
def test_read_log_and_detection(tmp_path: Path) -> None:
    topics = [_imu(), _mag(), _gps_old()]
    named = write_ulog(tmp_path / "a.ulg", topics)
    unnamed = write_ulog(tmp_path / "a.bin", topics)  # detected by the magic bytes
    assert unnamed.read_bytes().startswith(HEADER_MAGIC)
    assert detect_format(named) == "ulog" and detect_format(unnamed) == "ulog"
    assert read_log(unnamed).imu.t.size == 100


def test_without_pyulog(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_ulog(tmp_path / "a.ulg", [_imu(), _mag(), _gps_old()])
    monkeypatch.setitem(sys.modules, "pyulog", None)  # makes ``import pyulog`` raise ImportError
    with pytest.raises(ImportError, match=r"pip install uavtrack\[logs\]") as info:
        read_ulog(path)
    assert isinstance(info.value, PyulogMissingError)
    assert isinstance(info.value, MissingDependencyError) and isinstance(info.value, UavtrackError)
    with pytest.raises(MissingDependencyError, match=r"pip install uavtrack\[logs\]"):
        read_ulog(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="no such flight-log file"):
        read_ulog(tmp_path / "absent.ulg")
