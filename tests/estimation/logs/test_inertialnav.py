"""PX4 SwissLog1 in the InertialNav layout: read_inertialnav_mat (docs/theory/attitude-filters.md, SwissLog1).

Expected numbers come from the SwissLog1 notes of docs/theory/attitude-filters.md and the data README,
checked against the raw variables.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.io

from uavtrack.conventions import quaternion_to_euler
from uavtrack.errors import LogFormatError
from uavtrack.estimation.logs import FlightLog, LogUnitWarning, read_inertialnav_mat, read_log

SWISS_SHA256 = "c2a2fa79e92d87165dc3f0f476bb42e79d03f1e3e165cffa5d6fead0dd20226a"
EARTH_RADIUS = 6_371_000.0


@pytest.fixture(scope="module")
def swiss_path(data_dir: Path) -> Path:
    path = data_dir / "flightlogs" / "px4_fixedwing_swisslog1" / "SwissLog1.mat"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path


@pytest.fixture(scope="module")
def raw(swiss_path: Path) -> dict[str, Any]:
    return scipy.io.loadmat(str(swiss_path), squeeze_me=True)


@pytest.fixture(scope="module")
def swiss(swiss_path: Path) -> FlightLog:
    with pytest.warns(LogUnitWarning, match="CourseDeg"):
        return read_inertialnav_mat(swiss_path)


def test_imu_irregular_time_base(swiss: FlightLog) -> None:
    t = swiss.imu.t
    dt = np.diff(t)
    assert t.size == 13_656
    assert t[0] == pytest.approx(0.0) and t[-1] == pytest.approx(100.0, abs=0.01)
    assert dt.min() * 1e3 == pytest.approx(5.46, abs=0.01) and dt.max() * 1e3 == pytest.approx(18.20, abs=0.01)
    assert np.median(dt) * 1e3 == pytest.approx(6.86, abs=0.01)
    assert np.all(dt > 0)
    assert swiss.meta["sha256"] == SWISS_SHA256


def test_course_in_radians_warns_and_gives_ned_velocity(swiss: FlightLog) -> None:
    gps = swiss.gps
    assert gps.t.size == 502  # 5 Hz, every row a new epoch
    assert np.diff(gps.t).max() <= 0.28
    # the horizontal velocity from (GndSpd, CourseDeg as rad) matches the rate of the position
    lat = np.radians(gps.lat_deg)
    v_n = np.gradient(lat, gps.t) * EARTH_RADIUS
    v_e = np.gradient(np.radians(gps.lon_deg), gps.t) * EARTH_RADIUS * np.cos(lat)
    moving = np.hypot(gps.vel_ned[:, 0], gps.vel_ned[:, 1]) > 5.0
    assert np.corrcoef(v_n[moving], gps.vel_ned[moving, 0])[0, 1] > 0.95
    assert np.corrcoef(v_e[moving], gps.vel_ned[moving, 1])[0, 1] > 0.95
    # VelD is positive down: it matches minus the rate of the height
    assert np.corrcoef(-np.gradient(gps.alt_m, gps.t), gps.vel_ned[:, 2])[0, 1] > 0.9


def test_mag_new_samples_by_value_change(swiss: FlightLog, raw: dict[str, Any]) -> None:
    mag = swiss.mag
    assert mag.unit == "G"
    # MagX changes on 9,516 samples; the kept samples hold every change of any axis
    kept_x = np.count_nonzero(np.diff(mag.field[:, 0]) != 0) + 1
    assert kept_x == 9_516
    assert 9_516 <= mag.t.size < 13_656
    assert np.all(np.any(np.diff(mag.field, axis=0) != 0, axis=1))
    # holding the kept samples reproduces the logged channel exactly
    field = np.column_stack([raw["MagX"], raw["MagY"], raw["MagZ"]])
    held = mag.field[np.searchsorted(mag.t, raw["MAGtime"], side="right") - 1]
    assert np.array_equal(held, field)


def test_air_reference_and_meta(swiss: FlightLog, raw: dict[str, Any]) -> None:
    air = swiss.air
    assert air.kind == "EAS"
    assert air.speed[air.t < 10.0].mean() == pytest.approx(5.6, abs=0.2)  # Veas floor at rest
    assert air.t[np.argmax(air.speed > 8.0)] == pytest.approx(17.4, abs=0.1)  # hand launch
    assert swiss.throttle is None
    ref = swiss.reference
    assert ref.valid.all() and ref.t.size == 4_911
    euler = np.degrees(quaternion_to_euler(ref.q_wxyz))
    assert np.allclose(euler[:, 0], raw["Roll"], atol=1e-6) and np.allclose(euler[:, 1], raw["Pitch"], atol=1e-6)
    meta = swiss.meta
    assert meta["delays_ms"] == {
        "msecVelDelay": 230,
        "msecPosDelay": 210,
        "msecHgtDelay": 350,
        "msecMagDelay": 30,
        "msecTasDelay": 210,
    }
    assert meta["harness"]["startTime"] == 1 and meta["harness"]["alignTime"] == 11
    assert meta["harness"]["EAS2TAS"] == 1


def test_gyro_matches_the_onboard_euler_rates(swiss: FlightLog) -> None:
    """Gyro-derived and onboard Euler rates correlate at 0.98 / 0.99 (roll / pitch)."""
    t = swiss.imu.t
    euler = quaternion_to_euler(swiss.reference.q_wxyz)
    phi = np.interp(t, swiss.reference.t, np.unwrap(euler[:, 0]))
    theta = np.interp(t, swiss.reference.t, euler[:, 1])
    p, q, r = swiss.imu.gyro.T
    phi_dot = p + np.tan(theta) * (np.sin(phi) * q + np.cos(phi) * r)
    theta_dot = np.cos(phi) * q - np.sin(phi) * r
    kernel = np.ones(50) / 50.0
    flight = t > 20.0

    def smooth(x: np.ndarray) -> np.ndarray:
        return np.convolve(x, kernel, mode="same")[flight]

    assert np.corrcoef(smooth(phi_dot), smooth(np.gradient(phi, t)))[0, 1] > 0.95
    assert np.corrcoef(smooth(theta_dot), smooth(np.gradient(theta, t)))[0, 1] > 0.95


def test_eas_to_tas_and_read_log(swiss_path: Path) -> None:
    with pytest.warns(LogUnitWarning):
        log = read_inertialnav_mat(swiss_path, eas_to_tas=True)
    assert log.air.kind == "TAS"  # EAS2TAS = 1 in this file
    with pytest.warns(LogUnitWarning):
        auto = read_log(swiss_path)
    assert auto.meta["reader"] == "read_inertialnav_mat" and auto.imu.t.size == 13_656


# --- synthetic files of the layout: degrees course, bias subtraction, error paths -------------------


def _synthetic(n: int = 300, k: int = 20) -> dict[str, Any]:
    rng = np.random.default_rng(14)
    t = np.cumsum(rng.uniform(0.005, 0.018, n))
    accel = np.tile([0.0, 0.0, -9.81], (n, 1)) + 0.05 * rng.standard_normal((n, 3))
    mag_x = np.repeat(np.arange(n // 3, dtype=float), 3)[:n] * 1e-3 + 0.2
    t_gps = np.linspace(0.0, t[-1], k)
    return {
        "IMUtime": t,
        "angRate": 0.02 * rng.standard_normal((n, 3)),
        "accel": accel,
        "MAGtime": t,
        "MagX": mag_x,
        "MagY": np.full(n, 0.1),
        "MagZ": np.full(n, 0.4),
        "MagBiasX": np.full(n, 0.05),
        "GPStime": t_gps,
        "LatDeg": 47.0 + 1e-5 * np.arange(k),
        "LngDeg": np.full(k, 8.0),
        "Hgt": np.full(k, 400.0),
        "GndSpd": np.full(k, 10.0),
        "CourseDeg": np.full(k, 90.0),
        "VelD": np.zeros(k),
        "EAS2TAS": 1.1,
        "ADStime": t[::2],
        "Veas": np.full(t[::2].size, 12.0),
    }


def _write(path: Path, data: dict[str, Any]) -> Path:
    scipy.io.savemat(str(path), data)
    return path


def test_synthetic_degrees_course_and_bias(tmp_path: Path, recwarn: pytest.WarningsRecorder) -> None:
    log = read_inertialnav_mat(_write(tmp_path / "s.mat", _synthetic()), eas_to_tas=True)
    assert not [w for w in recwarn if issubclass(w.category, LogUnitWarning)]  # 90 is not within [0, 2π]
    assert np.allclose(log.gps.vel_ned[:, :2], [0.0, 10.0], atol=1e-9)  # course 90° = east
    assert log.mag.t.size == 100 and np.allclose(log.mag.field[0], [0.15, 0.1, 0.4])  # MagBiasX subtracted
    assert log.air.kind == "TAS" and np.allclose(log.air.speed, 13.2)
    assert log.reference is None


def _drop(name: str) -> Any:
    return lambda d: d.pop(name)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        pytest.param(_drop("angRate"), r"missing channel 'angRate'", id="missing-channel"),
        pytest.param(lambda d: d.update(MagY=np.zeros(10)), r"MagY.*length mismatch", id="length"),
        pytest.param(lambda d: d.update(Hgt="high"), r"Hgt: expected a numeric", id="non-numeric"),
        pytest.param(lambda d: d.update(VelD=np.full(20, np.nan)), r"VelD.*only NaN", id="all-nan"),
        pytest.param(lambda d: d.update(IMUtime=np.zeros((300, 2))), r"IMUtime: expected a 1-D", id="time-2d"),
        pytest.param(lambda d: d.update(angRate=np.degrees(d["angRate"]) * 5), r"\(degrees\?\)", id="gyro-degrees"),
        pytest.param(lambda d: d.update(accel=d["accel"] / 9.81), r"\(units of g\?\)", id="accel-in-g"),
        pytest.param(lambda d: d.update(angRate=d["angRate"][:, :2]), r"angRate: expected shape \(300, 3\)", id="cols"),
        pytest.param(lambda d: d.update(EAS2TAS=np.ones(3)), r"EAS2TAS: expected a numeric scalar", id="scalar"),
    ],
)
def test_malformed_inertialnav(tmp_path: Path, mutate: Any, message: str) -> None:
    data = _synthetic()
    mutate(data)
    with pytest.raises(LogFormatError, match=message):
        read_inertialnav_mat(_write(tmp_path / "bad.mat", data))


def test_eas_to_tas_needs_the_factor(tmp_path: Path) -> None:
    data = _synthetic()
    del data["EAS2TAS"]
    path = _write(tmp_path / "s.mat", data)
    assert read_inertialnav_mat(path).air.kind == "EAS"
    with pytest.raises(LogFormatError, match="needs the scalar 'EAS2TAS'"):
        read_inertialnav_mat(path, eas_to_tas=True)


def test_missing_and_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="no such flight-log file"):
        read_inertialnav_mat(tmp_path / "absent.mat")
    (tmp_path / "junk.mat").write_bytes(b"\x00" * 64)
    with pytest.raises(LogFormatError, match="InertialNav layout, could not load it"):
        read_inertialnav_mat(tmp_path / "junk.mat")
