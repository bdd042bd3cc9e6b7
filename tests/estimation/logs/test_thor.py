"""UMN Thor flight 75: read_umn_thor and prepare_thor (docs/theory/attitude-filters.md, Thor).

The expected numbers are the independent figures of docs/theory/attitude-filters.md (Thor) and of the data
README, not outputs of the reader. The error paths use small synthetic files of the Thor layout.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.io

from uavtrack.conventions import STANDARD_GRAVITY, quaternion_to_euler, rotation_body_to_ned
from uavtrack.errors import LogFormatError
from uavtrack.estimation.logs import FlightLog, fit_hard_iron, prepare_thor, read_log, read_umn_thor

THOR_FILE = "thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
THOR_SHA256 = "d87340d8a5ab2bbc0121e73521bb68bfc9042786c78329d965c5aca6d0431675"


@pytest.fixture(scope="module")
def thor_path(data_dir: Path) -> Path:
    path = data_dir / "flightlogs" / "umn_thor_flt75" / THOR_FILE
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path


@pytest.fixture(scope="module")
def raw_mat(thor_path: Path) -> Any:
    return scipy.io.loadmat(str(thor_path), struct_as_record=False, squeeze_me=True)["flight_data"]


@pytest.fixture(scope="module")
def thor(thor_path: Path) -> FlightLog:
    return read_umn_thor(thor_path)


@pytest.fixture(scope="module")
def prepared(thor: FlightLog) -> FlightLog:
    return prepare_thor(thor)


# --- the file as read -------------------------------------------------------------------------------


def test_samples_and_time_base(thor: FlightLog) -> None:
    t = thor.imu.t
    assert t.size == 34_812
    assert t[0] == pytest.approx(0.021, abs=1e-3)
    assert t[-1] == pytest.approx(696.241, abs=1e-3)
    assert np.allclose(np.diff(t), 0.020, atol=1e-4)  # 50 Hz, no gaps
    assert thor.mag.t.size == t.size
    assert thor.meta["sha256"] == THOR_SHA256
    assert thor.meta["reader"] == "read_umn_thor"
    assert thor.meta["declination_deg"] == 0.0


def test_sample_zero_is_nan_for_accel_and_mag(thor: FlightLog) -> None:
    assert np.all(np.isnan(thor.imu.accel[0])) and np.all(np.isnan(thor.mag.field[0]))
    assert np.all(np.isfinite(thor.imu.gyro[0]))
    assert np.all(np.isfinite(thor.imu.accel[1:])) and np.all(np.isfinite(thor.mag.field[1:]))


def test_raw_imu_adds_the_onboard_bias(thor: FlightLog, raw_mat: Any, thor_path: Path) -> None:
    logged = np.column_stack([raw_mat.p, raw_mat.q, raw_mat.r])
    bias = np.column_stack([raw_mat.p_bias, raw_mat.q_bias, raw_mat.r_bias])
    assert np.allclose(thor.imu.gyro, logged + bias)
    before = thor.imu.t < 24.8  # the onboard biases are 0 before 24.80 s
    assert np.all(bias[before] == 0.0) and np.any(bias[~before] != 0.0)
    # in flight the onboard gyro bias is about (-0.021, 0.000, 0.001) rad/s (README)
    onboard = thor.extras["gyro_bias_onboard"]
    flight = (onboard.t > 300.0) & (onboard.t < 579.0)
    assert np.allclose(onboard.value[flight].mean(axis=0), [-0.021, 0.0, 0.001], atol=0.003)
    assert thor.extras["accel_bias_onboard"].value.shape == (34_812, 3)
    as_logged = read_umn_thor(thor_path, add_onboard_bias=False)
    assert np.allclose(as_logged.imu.gyro, logged)
    assert np.allclose(as_logged.imu.accel[1:], np.column_stack([raw_mat.ax, raw_mat.ay, raw_mat.az])[1:])


def test_accelerometer_at_rest_and_initial_tilt(thor: FlightLog) -> None:
    window = (thor.imu.t >= 1.0) & (thor.imu.t < 11.0)
    f = thor.imu.accel[window].mean(axis=0)
    assert np.allclose(f, [1.92, -0.70, -9.69], atol=0.02)  # standard specific-force sign (docs/conventions.md)
    phi0 = np.degrees(np.arctan2(-f[1], -f[2]))
    theta0 = np.degrees(np.arctan2(f[0], np.hypot(f[1], f[2])))
    assert phi0 == pytest.approx(4.1, abs=0.1) and theta0 == pytest.approx(11.2, abs=0.1)  # thesis eq. 4.4


def test_touchdown_outliers(thor: FlightLog) -> None:
    spikes = thor.imu.t[np.any(np.abs(thor.imu.gyro) > 5.0, axis=1)]
    assert spikes.size == 3 and spikes.min() >= 578.49 and spikes.max() <= 578.55
    assert np.max(np.abs(thor.imu.gyro)) == pytest.approx(7.0, abs=0.05)
    norm = np.linalg.norm(thor.imu.accel, axis=1)
    assert np.count_nonzero(norm > 39.0) == 2
    assert np.nanmax(norm) == pytest.approx(44.5, abs=0.5)


def test_gps_epochs(thor: FlightLog) -> None:
    gps = thor.gps
    assert gps.t.size == 674  # GPS_TOW changes 674 times
    assert gps.t[0] == pytest.approx(22.04, abs=0.01)  # the first change is the first fix
    gaps = np.diff(gps.t)
    assert np.count_nonzero(gaps > 1.05) == 1
    assert gaps.max() == pytest.approx(2.0, abs=0.01) and gps.t[np.argmax(gaps)] == pytest.approx(222.8, abs=0.05)
    assert gaps[gaps <= 1.05].min() >= 0.78 - 1e-3 and gaps[gaps <= 1.05].max() <= 1.02 + 1e-3
    assert np.all(np.diff(gps.lat_deg) != 0) and np.all(np.diff(gps.lon_deg) != 0)
    assert np.all(np.diff(gps.tow) > 0)
    assert np.all(np.abs(gps.lat_deg - 45.0) < 1.0) and np.all(np.abs(gps.vel_ned) < 40.0)


def test_throttle_selected_by_mode(thor: FlightLog, raw_mat: Any) -> None:
    mode = thor.extras["autopilot_mode"].value
    value = thor.throttle.value
    assert np.array_equal(value[mode == 1], raw_mat.dthr_in[mode == 1])
    assert np.array_equal(value[mode == 2], raw_mat.dthr[mode == 2])
    assert value[mode == 1].min() == pytest.approx(-0.15, abs=0.02) and value.max() == pytest.approx(1.10, abs=0.01)
    # take-off (thesis Sec. 4.2): f_x > 0.32 g and throttle > 0.8 first hold together at 210.30 s (f_x alone at 107.7 s)
    fx = thor.imu.accel[:, 0] > 0.32 * STANDARD_GRAVITY
    after_init = thor.imu.t > 11.0
    assert thor.imu.t[fx & after_init][0] == pytest.approx(107.7, abs=0.05)
    assert thor.imu.t[fx & after_init & (value > 0.8)][0] == pytest.approx(210.30, abs=0.03)


def test_air_and_extras(thor: FlightLog, raw_mat: Any) -> None:
    assert thor.air.kind == "IAS"
    assert np.array_equal(thor.air.speed, raw_mat.ias)
    assert np.array_equal(thor.air.aoa, raw_mat.aoa) and np.array_equal(thor.extras["aos"].value, raw_mat.aos)
    assert {"gyro_bias_onboard", "accel_bias_onboard", "aoa", "aos", "autopilot_mode"} <= set(thor.extras)
    assert np.median(thor.air.speed[(thor.air.t > 240) & (thor.air.t < 530)]) == pytest.approx(17.0, abs=1.5)


def test_reference_valid_where_nav_valid(thor: FlightLog, raw_mat: Any) -> None:
    ref = thor.reference
    assert ref.label == "onboard"
    assert np.array_equal(ref.valid, raw_mat.navValid == 0)
    assert ref.t[ref.valid][0] == pytest.approx(24.8, abs=0.01)  # onboard EKF initialized at 24.8 s
    euler = quaternion_to_euler(ref.q_wxyz)
    psi = np.angle(np.exp(1j * raw_mat.psi))
    assert np.allclose(euler[:, 0], raw_mat.phi, atol=1e-9) and np.allclose(euler[:, 1], raw_mat.theta, atol=1e-9)
    assert np.allclose(np.angle(np.exp(1j * (euler[:, 2] - psi))), 0.0, atol=1e-9)


# --- prepared ---------------------------------------------------------------------------------------


def test_hard_iron_figures(prepared: FlightLog) -> None:
    meta = prepared.meta
    assert np.allclose(meta["hard_iron_offset"], [0.380, -0.158, 0.414], atol=0.005)  # preparation step 2
    assert meta["hard_iron_radius"] == pytest.approx(0.540, abs=0.005)
    assert meta["hard_iron_residual"] == pytest.approx(0.011, abs=0.002)
    assert meta["fit_window"] == [213.0, 380.0]


def test_mag_frd_keeps_the_earth_field_constant(prepared: FlightLog, thor: FlightLog, raw_mat: Any) -> None:
    """(hx, -hy, -hz) is the mapping that keeps the earth-frame field constant (0.01 G vs 0.1-0.2 G)."""
    ref = prepared.reference
    on = ref.valid
    k = np.searchsorted(prepared.mag.t, ref.t[on])
    r_nb = rotation_body_to_ned(ref.q_wxyz[on])
    h_n = np.einsum("nij,nj->ni", r_nb, prepared.mag.field[k])
    assert np.all(h_n.std(axis=0) < 0.02)
    mean = h_n.mean(axis=0)
    assert np.degrees(np.arctan2(mean[2], np.hypot(mean[0], mean[1]))) == pytest.approx(72.2, abs=0.5)  # dip
    assert np.linalg.norm(h_n, axis=1).mean() == pytest.approx(0.539, abs=0.005)
    assert np.degrees(np.arctan2(mean[1], mean[0])) == pytest.approx(-0.6, abs=0.5)  # azimuth vs onboard yaw
    # the unflipped mapping, hard-iron fitted the same way, does not keep the field constant
    flight = (thor.mag.t >= 213.0) & (thor.mag.t <= 380.0)
    wrong = np.column_stack([raw_mat.hx, raw_mat.hy, raw_mat.hz])
    offset, _, _ = fit_hard_iron(wrong, flight)
    t_ref = thor.reference.t
    sel = (thor.reference.valid) & (t_ref >= 215.0) & (t_ref <= 579.0)
    h_wrong = np.einsum("nij,nj->ni", rotation_body_to_ned(thor.reference.q_wxyz[sel]), (wrong - offset)[sel])
    assert np.max(h_wrong.std(axis=0)) > 0.08


def test_prepared_start_and_reference_window(prepared: FlightLog) -> None:
    assert 1.0 <= prepared.imu.t[0] < 1.02
    assert prepared.imu.t.size == np.count_nonzero(np.arange(34_812) * 0.02 + 0.021 >= 1.0 - 1e-3)
    for stream in (prepared.mag, prepared.air, prepared.throttle, prepared.reference, *prepared.extras.values()):
        assert stream.t[0] >= 1.0
    assert np.all(np.isfinite(prepared.imu.accel)) and np.all(np.isfinite(prepared.mag.field))
    ref = prepared.reference
    valid_t = ref.t[ref.valid]
    assert valid_t.min() >= 215.0 and valid_t.max() <= 579.0
    inside = (ref.t >= 215.0) & (ref.t <= 579.0)
    gap = ref.t[inside & ~ref.valid]  # navValid is 0 all through the flight except in the 2 s GPS gap
    assert gap.size <= 101 and gap.min() >= 222.7 and gap.max() <= 224.9
    assert prepared.gps.t.size == 674
    assert prepared.events["liftoff"] == pytest.approx(213.0)


def test_read_log_thor_is_prepared(thor_path: Path, prepared: FlightLog) -> None:
    log = read_log(thor_path)
    assert log.meta["hard_iron_offset"] == prepared.meta["hard_iron_offset"]
    assert log.imu.t[0] >= 1.0


def test_swapped_fit_window(thor: FlightLog) -> None:
    swapped = prepare_thor(thor, fit_window=(380.0, 579.0))
    assert swapped.meta["fit_window"] == [380.0, 579.0]
    assert swapped.meta["hard_iron_radius"] == pytest.approx(0.54, abs=0.03)  # the same aircraft and field
    assert np.allclose(swapped.meta["hard_iron_offset"], [0.380, -0.158, 0.414], atol=0.03)
    assert swapped.meta["hard_iron_offset"] != prepare_thor(thor).meta["hard_iron_offset"]


def test_prepare_twice_is_an_error(prepared: FlightLog) -> None:
    with pytest.raises(LogFormatError, match="already set"):
        prepare_thor(prepared)


def test_empty_fit_window_is_an_error(thor: FlightLog) -> None:
    with pytest.raises(LogFormatError, match="at least 4 finite"):
        prepare_thor(thor, fit_window=(1000.0, 1100.0))


# --- malformed logs, on synthetic files of the Thor layout ----------------------------------------

_THOR_CHANNELS = [
    *("p", "q", "r", "ax", "ay", "az", "hx", "hy", "hz"),
    *("p_bias", "q_bias", "r_bias", "ax_bias", "ay_bias", "az_bias"),
    *("lat", "lon", "alt", "vn", "ve", "vd", "GPS_TOW", "ias", "aoa", "aos", "phi", "theta", "psi", "navValid", "mode"),
    *("dthr", "dthr_in", "de", "de_in", "da_l", "da_l_in", "da_r", "da_r_in", "dr", "dr_in"),
]


def _synthetic_thor(n: int = 200) -> dict[str, Any]:
    rng = np.random.default_rng(75)
    data: dict[str, Any] = {name: np.zeros(n) for name in _THOR_CHANNELS}
    data["time"] = 0.021 + 0.02 * np.arange(n)
    for name in ("p", "q", "r"):
        data[name] = 0.01 * rng.standard_normal(n)
    data["az"] = -STANDARD_GRAVITY + 0.02 * rng.standard_normal(n)
    data["hx"], data["hz"] = np.full(n, 0.3), np.full(n, -0.8)
    data["lat"], data["lon"] = np.full(n, 45.0), np.full(n, -93.0)
    data["GPS_TOW"] = np.floor(data["time"])
    data["mode"] = np.ones(n)
    return data


def _write_thor(path: Path, data: dict[str, Any]) -> Path:
    scipy.io.savemat(str(path), {"flight_data": data, "flight_info": {"aircraft": "synthetic", "flight_num": 0}})
    return path


def test_synthetic_thor_reads(tmp_path: Path) -> None:
    log = read_umn_thor(_write_thor(tmp_path / "thor.mat", _synthetic_thor()))
    assert log.imu.t.size == 200
    assert log.gps.t.size == 4  # TOW steps at 1, 2, 3 and 4 s (the first sample, TOW 0, is no epoch)
    assert np.allclose(log.gps.tow, [1.0, 2.0, 3.0, 4.0])
    assert np.allclose(log.mag.field[:, 2], 0.8)  # -hz
    assert log.meta["flight_info"]["aircraft"] == "synthetic"


def _mutations() -> list[Any]:
    n = 200
    rng = np.random.default_rng(1)
    return [
        pytest.param(lambda d: d.pop("hx"), r"missing channel 'hx'", id="missing-channel"),
        pytest.param(lambda d: d.update(ay=np.zeros(n - 1)), r"flight_data\.ay.*length mismatch", id="length"),
        pytest.param(lambda d: d.update(ias="not a number"), r"flight_data\.ias: expected a numeric", id="non-numeric"),
        pytest.param(lambda d: d.update(hz=np.full(n, np.nan)), r"flight_data\.hz.*only NaN", id="all-nan"),
        pytest.param(lambda d: d.update(time=np.zeros((n, 2))), r"flight_data\.time: expected a 1-D", id="time-2d"),
        pytest.param(
            lambda d: d.update(p=np.degrees(0.05 * rng.standard_normal(n)), q=np.degrees(0.05 * rng.normal(size=n))),
            r"p/q/r.*\(degrees\?\)",
            id="gyro-degrees",
        ),
        pytest.param(
            lambda d: d.update(az=d["az"] / STANDARD_GRAVITY), r"ax/ay/az.*\(units of g\?\)", id="accel-in-g"
        ),
    ]


@pytest.mark.parametrize(("mutate", "message"), _mutations())
def test_malformed_thor(tmp_path: Path, mutate: Any, message: str) -> None:
    data = _synthetic_thor()
    mutate(data)
    path = _write_thor(tmp_path / "bad.mat", data)
    with pytest.raises(LogFormatError, match=message):
        read_umn_thor(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="no such flight-log file"):
        read_umn_thor(tmp_path / "absent.mat")


def test_not_a_mat_file(tmp_path: Path) -> None:
    path = tmp_path / "garbage.mat"
    path.write_bytes(b"this is not a MATLAB file" * 10)
    with pytest.raises(LogFormatError, match="UMN Thor layout, could not load it"):
        read_umn_thor(path)


def test_flight_data_missing_or_not_a_struct(tmp_path: Path) -> None:
    scipy.io.savemat(str(tmp_path / "a.mat"), {"other": np.zeros(3)})
    with pytest.raises(LogFormatError, match="missing channel 'flight_data'"):
        read_umn_thor(tmp_path / "a.mat")
    scipy.io.savemat(str(tmp_path / "b.mat"), {"flight_data": np.zeros(3)})
    with pytest.raises(LogFormatError, match="'flight_data' to be a struct"):
        read_umn_thor(tmp_path / "b.mat")
