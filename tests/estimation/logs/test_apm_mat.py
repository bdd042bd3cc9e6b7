"""Mission Planner exports of ArduPilot logs: read_apm_mat (docs/theory/attitude-filters.md, log readers).

No such log is in shared/data, so each test writes a small file of the Mission Planner layout with
``scipy.io.savemat``: a matrix per message type and an object array of strings that becomes the
``NAME_label`` cell array. Columns are deliberately out of the usual order, so that only a
by-name lookup passes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.io

from uavtrack.conventions import quaternion_to_euler
from uavtrack.errors import LogFormatError
from uavtrack.estimation.logs import LogUnitWarning, detect_format, read_apm_mat, read_log

BOOT_S = 120.0
"""Boot-clock time of the first IMU row, in s."""
TOW0_MS = 345_600_000.0
"""GPS time of week of the first GPS row, in ms (Thursday 00:00)."""


def _table(columns: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    labels = np.array(list(columns), dtype=object)
    return np.column_stack([np.asarray(v, dtype=float) for v in columns.values()]), labels


def _layout(*, vz_up: bool = False, lat_scale: float = 1.0, n: int = 200, k: int = 25) -> dict[str, Any]:
    rng = np.random.default_rng(3)
    t_imu = BOOT_S + 0.02 * np.arange(n)
    line = np.arange(n, dtype=float)
    tables: dict[str, dict[str, np.ndarray]] = {
        "IMU": {
            "LineNo": line,
            "AccX": np.full(n, 0.5),
            "GyrZ": np.full(n, 0.03),
            "TimeMS": t_imu * 1000.0,
            "AccZ": np.full(n, -9.8),
            "GyrX": 0.01 * rng.standard_normal(n),
            "AccY": np.full(n, -0.2),
            "GyrY": np.full(n, -0.02),
        },
        "MAG": {
            "LineNo": line[::5],
            "TimeMS": t_imu[::5] * 1000.0,
            "OfsX": np.full(n // 5, 12.0),
            "MagX": np.full(n // 5, 210.0),
            "MagY": np.full(n // 5, -30.0),
            "MagZ": np.full(n // 5, 420.0),
            "OfsY": np.full(n // 5, -7.0),
            "OfsZ": np.full(n // 5, 3.0),
        },
    }
    # GPS at 5 Hz on the boot clock T, climbing at 5 sin(2π s / 4 s) m/s; the last row repeats its TimeMS
    t_gps = BOOT_S + 0.5 + 0.2 * np.arange(k)
    tow = TOW0_MS + 200.0 * np.arange(k)
    tow[-1] = tow[-2]
    s = t_gps - t_gps[0]
    climb = 5.0 * np.sin(2 * np.pi * s / 4.0)
    alt = 500.0 + 5.0 * 4.0 / (2 * np.pi) * (1 - np.cos(2 * np.pi * s / 4.0))
    tables["GPS"] = {
        "LineNo": np.linspace(0, n, k),
        "Status": np.r_[2.0, np.full(k - 1, 3.0)],
        "TimeMS": tow,
        "Week": np.full(k, 1800.0),
        "Lat": (47.0 + 1e-5 * np.arange(k)) * lat_scale,
        "Lng": np.full(k, 8.0) * lat_scale,
        "Alt": alt,
        "Spd": np.full(k, 12.0),
        "GCrs": np.full(k, 90.0),
        "VZ": (climb if vz_up else -climb) + 0.2 * rng.standard_normal(k),
        "T": t_gps * 1000.0,
    }
    tables["NTUN"] = {"LineNo": line[::10], "Arspd": np.full(n // 10, 14.5), "TimeMS": t_imu[::10] * 1000.0}
    tables["CTUN"] = {"LineNo": line[::10], "TimeMS": t_imu[::10] * 1000.0, "ThrIn": np.zeros(n // 10),
                      "ThrOut": np.full(n // 10, 65.0)}
    tables["ATT"] = {
        "LineNo": line[::2],
        "TimeMS": t_imu[::2] * 1000.0,
        "RollIn": np.zeros(n // 2),
        "Roll": np.full(n // 2, 10.0),
        "PitchIn": np.zeros(n // 2),
        "Pitch": np.full(n // 2, -5.0),
        "Yaw": np.full(n // 2, 270.0),
    }
    mat: dict[str, Any] = {}
    for name, columns in tables.items():
        mat[name], mat[f"{name}_label"] = _table(columns)
    return mat


def _write(path: Path, mat: dict[str, Any]) -> Path:
    scipy.io.savemat(str(path), mat)
    return path


@pytest.fixture
def apm_path(tmp_path: Path) -> Path:
    return _write(tmp_path / "apm.mat", _layout())


def test_column_mapping_units_and_time_bases(apm_path: Path) -> None:
    log = read_apm_mat(apm_path)
    assert log.imu.t[0] == pytest.approx(BOOT_S) and np.allclose(np.diff(log.imu.t), 0.02)  # TimeMS ms -> s
    assert np.allclose(log.imu.gyro[:, 1:], [-0.02, 0.03]) and np.allclose(log.imu.accel, [0.5, -0.2, -9.8])
    assert log.mag.unit == "mG" and np.allclose(log.mag.field, [210.0, -30.0, 420.0])  # offsets not re-applied
    assert np.allclose(log.extras["mag_offsets"].value, [12.0, -7.0, 3.0])
    gps = log.gps
    assert gps.t.size == 24  # 25 rows, the last repeats the previous TimeMS (no new epoch)
    assert gps.t[0] == pytest.approx(BOOT_S + 0.5)  # boot time T, not TimeMS
    assert gps.tow[0] == pytest.approx(TOW0_MS / 1000.0)  # TimeMS of GPS is the time of week
    assert np.array_equal(gps.fix[:3], [2.0, 3.0, 3.0])
    assert gps.lat_deg[0] == pytest.approx(47.0) and gps.lon_deg[0] == pytest.approx(8.0)
    assert np.allclose(gps.vel_ned[:, :2], [0.0, 12.0], atol=1e-9)  # GCrs 90° = east
    assert log.air.kind == "IAS" and np.allclose(log.air.speed, 14.5)
    assert np.allclose(log.throttle.value, 0.65)  # ThrOut percent / 100
    euler = np.degrees(quaternion_to_euler(log.reference.q_wxyz))
    assert np.allclose(euler, [10.0, -5.0, -90.0]) and log.reference.valid.all()
    assert log.meta["reader"] == "read_apm_mat"


def _climb(log: Any) -> np.ndarray:
    s = log.gps.t - log.gps.t[0]
    return 5.0 * np.sin(2 * np.pi * s / 4.0)


def test_vz_down_is_kept(apm_path: Path, recwarn: pytest.WarningsRecorder) -> None:
    log = read_apm_mat(apm_path)
    assert log.meta["gps_vz_sign"] == "down"
    assert np.allclose(log.gps.vel_ned[:, 2], -_climb(log), atol=1.0)  # NED down = minus the climb rate
    assert not [w for w in recwarn if issubclass(w.category, LogUnitWarning)]


def test_vz_up_is_negated(tmp_path: Path) -> None:
    path = _write(tmp_path / "up.mat", _layout(vz_up=True))
    with pytest.warns(LogUnitWarning, match="positive up: negated"):
        log = read_apm_mat(path)
    assert log.meta["gps_vz_sign"] == "up-negated"
    assert np.allclose(log.gps.vel_ned[:, 2], -_climb(log), atol=1.0)  # the same climb, now in NED down


def test_vz_unverified_without_climb(tmp_path: Path) -> None:
    mat = _layout(k=4)
    path = _write(tmp_path / "short.mat", mat)
    assert read_apm_mat(path).meta["gps_vz_sign"] == "unverified"  # fewer than 5 good epochs


def test_lat_in_1e7_degrees_is_rescaled(tmp_path: Path) -> None:
    path = _write(tmp_path / "e7.mat", _layout(lat_scale=1e7))
    with pytest.warns(LogUnitWarning, match="1e-7 degrees"):
        log = read_apm_mat(path)
    assert log.gps.lat_deg[0] == pytest.approx(47.0) and log.gps.lon_deg[0] == pytest.approx(8.0)
    assert log.meta["gps_latlon_rescaled"] is True


def test_optional_tables_and_one_row_table(tmp_path: Path) -> None:
    mat = _layout()
    for name in ("NTUN", "ATT"):
        del mat[name], mat[f"{name}_label"]
    mat["CTUN"] = mat["CTUN"][:1]  # squeeze_me turns a one-row table into a vector
    log = read_apm_mat(_write(tmp_path / "min.mat", mat))
    assert log.air is None and log.reference is None
    assert log.throttle.t.size == 1 and log.throttle.value[0] == pytest.approx(0.65)


def test_detected_as_apm(apm_path: Path) -> None:
    assert detect_format(apm_path) == "apm-mat"
    assert read_log(apm_path).meta["reader"] == "read_apm_mat"


def _remove_column(table: str, column: str) -> Any:
    def mutate(mat: dict[str, Any]) -> None:
        labels = list(mat[f"{table}_label"])
        keep = [i for i, label in enumerate(labels) if label != column]
        mat[table] = mat[table][:, keep]
        mat[f"{table}_label"] = np.array([labels[i] for i in keep], dtype=object)

    return mutate


def _remove_table(table: str) -> Any:
    return lambda mat: (mat.pop(table), mat.pop(f"{table}_label"))


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        pytest.param(_remove_table("MAG"), r"missing table MAG", id="missing-table"),
        pytest.param(lambda m: m.pop("GPS_label"), r"missing table GPS.*GPS_label not found", id="missing-label"),
        pytest.param(_remove_column("IMU", "GyrZ"), r"table IMU: missing column 'GyrZ'", id="missing-column"),
        pytest.param(_remove_column("GPS", "T"), r"table GPS: missing column 'T'", id="missing-gps-boot-time"),
        pytest.param(
            lambda m: m.update(IMU=m["IMU"][:, :-1]), r"IMU: expected 8 columns to match IMU_label", id="columns"
        ),
        pytest.param(lambda m: m.update(MAG="text"), r"table MAG: expected a numeric matrix", id="non-numeric"),
        pytest.param(
            lambda m: m["NTUN"].__setitem__((slice(None), 1), np.nan), r"NTUN\.Arspd.*only NaN", id="all-nan"
        ),
        pytest.param(
            lambda m: m["IMU"].__setitem__((slice(None), [2, 5, 7]), m["IMU"][:, [2, 5, 7]] * 57.3 * 10),
            r"\(degrees\?\)",
            id="gyro-degrees",
        ),
        pytest.param(
            lambda m: m["IMU"].__setitem__((slice(None), [1, 4, 6]), m["IMU"][:, [1, 4, 6]] / 9.81),
            r"\(units of g\?\)",
            id="accel-in-g",
        ),
    ],
)
def test_malformed_apm(tmp_path: Path, mutate: Any, message: str) -> None:
    mat = _layout()
    mutate(mat)
    with pytest.raises(LogFormatError, match=message):
        read_apm_mat(_write(tmp_path / "bad.mat", mat))


def test_missing_and_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="no such flight-log file"):
        read_apm_mat(tmp_path / "absent.mat")
    (tmp_path / "junk.mat").write_bytes(b"junk" * 40)
    with pytest.raises(LogFormatError, match="could not load it"):
        read_apm_mat(tmp_path / "junk.mat")
