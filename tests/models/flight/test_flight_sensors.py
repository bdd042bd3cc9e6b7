"""Sensor models of the 6-DOF flight and their FlightLog packing (docs/theory/nonlinear-flight.md, sensors and output).

Properties: the noise statistics against the configured σ, the bias (constant and B-late), the standing
accelerometer, the magnetometer's magnitude and dip, the GPS rate, time of week and dropouts, the pitot
scale, the NN case, determinism and the independence of the noise streams, the noise/bias/wind flags, the
wind and flat-earth helpers, and every bad-input path. (The case names such as "N/NB/W" are tested with
their module, tests/experiments/test_fly_cases.py.)
"""

from __future__ import annotations

import dataclasses
from functools import cache
from typing import Any

import numpy as np
import pytest

from uavtrack.conventions import DEG, STANDARD_GRAVITY, euler_to_quaternion, rotation_body_to_ned
from uavtrack.errors import DimensionError, InvalidValueError, LogFormatError
from uavtrack.estimation.logs.types import FlightLog, TimedChannel
from uavtrack.models.earth import (
    DEFAULT_FIELD_NED,
    EARTH_RADIUS_M,
    GPS_TOW0_S,
    earth_field_ned,
    geodetic_to_ned,
    ned_to_geodetic,
)
from uavtrack.models.flight.sensors import (
    CASE_BIAS_RAD_S,
    SENSOR_STREAMS,
    FlightTruthRecord,
    SensorConfig,
    sensor_streams,
    simulate_sensors,
    stream_code,
)
from uavtrack.models.flight.wind import (
    FOOT_M,
    case_wind_ned,
    steady_wind_ned,
    wind_from,
    wind_ned_fps,
)
from uavtrack.sim.logs.flight_log import FLY_SOURCE, flags_label, sensor_log

RATE = 200.0
ORIGIN = (44.7, -93.0, 300.0)


def case_args(name: str) -> dict[str, Any]:
    """The flags and label of a case name such as ``"N/NB/W"`` (the sensor models take plain flags)."""
    noise, bias, wind = name.split("/")
    return {"noise": noise == "N", "bias": bias == "B", "wind": wind == "W", "label": name}


def case_flags(name: str) -> dict[str, bool]:
    """:func:`case_args` without the label, for the functions below the log."""
    return {key: value for key, value in case_args(name).items() if key != "label"}


def make_record(
    duration: float,
    *,
    euler: Any = None,
    airspeed: Any = 17.0,
    wind: Any = (0.0, 0.0, 0.0),
    on_ground: Any = False,
    standing: bool = False,
) -> FlightTruthRecord:
    """An analytic record at 200 Hz: a slow attitude oscillation, straight flight at ``airspeed``.

    ``standing``: at rest at the given attitude, the specific force ``R_bn (0, 0, −g)`` (docs/conventions.md).
    """
    t = np.arange(int(round(duration * RATE)) + 1) / RATE
    n = t.size
    if euler is None:
        angles = np.column_stack([0.3 * np.sin(0.2 * t), 0.1 * np.cos(0.13 * t), 0.5 * t * 0.01])
    else:
        angles = np.tile(np.asarray(euler, dtype=float), (n, 1))
    q = euler_to_quaternion(angles[:, 0], angles[:, 1], angles[:, 2])
    speed = np.broadcast_to(np.asarray(airspeed, dtype=float), (n,)).copy()
    wind_n = np.tile(np.asarray(wind, dtype=float), (n, 1))
    if standing:
        vel = np.zeros((n, 3))
        omega = np.zeros((n, 3))
        force = np.einsum("nji,j->ni", rotation_body_to_ned(q), [0.0, 0.0, -STANDARD_GRAVITY])
    else:
        vel = np.column_stack([speed, np.zeros(n), np.zeros(n)]) + wind_n
        omega = np.column_stack([0.06 * np.cos(0.2 * t), -0.013 * np.sin(0.13 * t), np.full(n, 0.005)])
        force = np.column_stack([0.3 * np.sin(t), 0.1 * np.cos(t), np.full(n, -STANDARD_GRAVITY)])
    pos = np.cumsum(vel, axis=0) / RATE + [0.0, 0.0, -50.0]
    return FlightTruthRecord(
        t=t,
        pos_ned=pos,
        vel_ned=vel,
        q_wxyz=q,
        omega_body=omega,
        specific_force_body=force,
        airspeed=speed,
        wind_ned=wind_n,
        on_ground=np.broadcast_to(np.asarray(on_ground, dtype=bool), (n,)).copy(),
        origin_lat_deg=ORIGIN[0],
        origin_lon_deg=ORIGIN[1],
        origin_alt_m=ORIGIN[2],
    )


def record_fields(record: FlightTruthRecord) -> dict[str, Any]:
    return {item.name: getattr(record, item.name) for item in dataclasses.fields(record)}


@cache
def long_record() -> FlightTruthRecord:
    return make_record(2000.0)


@cache
def long_log(case: str = "N/NB/NW", seed: int = 11) -> FlightLog:
    return sensor_log(long_record(), **case_args(case), seed=seed)


def gps_position_ned(log: FlightLog) -> np.ndarray:
    return geodetic_to_ned(log.gps.lat_deg, log.gps.lon_deg, log.gps.alt_m, ORIGIN)


def residuals(log: FlightLog, record: FlightTruthRecord, config: SensorConfig | None = None) -> dict[str, np.ndarray]:
    """Measurement minus the exact value, per noise stream (the noise the sensors added)."""
    config = config or SensorConfig()
    imu = np.searchsorted(record.t, log.imu.t)
    gps = np.searchsorted(record.t, log.gps.t)
    assert np.array_equal(record.t[imu], log.imu.t) and np.array_equal(record.t[gps], log.gps.t)
    assert log.truth is not None and log.air is not None
    field_b = np.einsum("nji,j->ni", rotation_body_to_ned(record.q_wxyz[imu]), config.field_ned())
    return {
        "gyro": log.imu.gyro - record.omega_body[imu] - log.truth.bias[imu],
        "accel": log.imu.accel - record.specific_force_body[imu],
        "mag": log.mag.field - field_b,
        "gps_pos": gps_position_ned(log) - record.pos_ned[gps],
        "gps_vel": log.gps.vel_ned - record.vel_ned[gps],
        "airspeed": log.air.speed - record.airspeed[imu] / config.pitot_scale,
    }


# ------------------------------------------------------------------------------------------ statistics


def test_noise_matches_the_configured_sigmas():
    """Sample σ within 3 % of the configured σ per axis, and zero mean, on a 2000 s record."""
    log = long_log()
    sigma = SensorConfig().sigmas(noise=True)
    assert sigma == {
        "gyro": 0.0035, "accel": 0.025, "mag": 0.001, "gps_pos": 0.3, "gps_vel": 0.06, "airspeed": 0.45
    }
    for name, noise in residuals(log, long_record()).items():
        noise = noise.reshape(noise.shape[0], -1)
        n = noise.shape[0]
        std = noise.std(axis=0, ddof=1)
        np.testing.assert_allclose(std, sigma[name], rtol=0.03, err_msg=name)
        assert np.all(np.abs(noise.mean(axis=0)) < 5.0 * sigma[name] / np.sqrt(n)), name
        if noise.shape[1] == 3:  # axes independent
            corr = np.corrcoef(noise.T)
            assert np.max(np.abs(corr - np.eye(3))) < 0.05, name


def test_noise_is_white():
    """Lag-1 autocorrelation of every stream near zero (one draw per sample)."""
    for name, noise in residuals(long_log(), long_record()).items():
        x = noise.reshape(noise.shape[0], -1)[:, 0]
        rho = np.corrcoef(x[:-1], x[1:])[0, 1]
        assert abs(rho) < 0.05, (name, rho)


def test_bias_mean_in_case_b():
    log = long_log("N/B/NW")
    record = long_record()
    imu = np.searchsorted(record.t, log.imu.t)
    error = log.imu.gyro - record.omega_body[imu]
    n = error.shape[0]
    np.testing.assert_allclose(error.mean(axis=0), CASE_BIAS_RAD_S, atol=5 * 0.0035 / np.sqrt(n))
    assert log.truth is not None
    assert np.array_equal(log.truth.bias, np.tile(CASE_BIAS_RAD_S, (record.size, 1)))
    # NB: no bias, in the truth and in the readings
    unbiased = long_log("N/NB/NW")
    assert unbiased.truth is not None and not np.any(unbiased.truth.bias)
    assert np.all(np.abs(residuals(unbiased, record)["gyro"].mean(axis=0)) < 5 * 0.0035 / np.sqrt(n))


def test_b_late_bias_steps_on_at_the_given_time():
    record = make_record(60.0)
    config = SensorConfig(gyro_bias=(0.02, -0.01, 0.005), gyro_bias_step_s=21.6)
    log = sensor_log(record, **case_args("NN/B/NW"), seed=1, config=config)
    assert log.truth is not None
    after = record.t >= 21.6
    assert np.array_equal(log.truth.bias[after], np.tile([0.02, -0.01, 0.005], (int(after.sum()), 1)))
    assert not np.any(log.truth.bias[~after])
    imu_after = log.imu.t >= 21.6
    imu = np.searchsorted(record.t, log.imu.t)
    np.testing.assert_array_equal(log.imu.gyro[~imu_after], record.omega_body[imu][~imu_after])
    offset = log.imu.gyro[imu_after] - record.omega_body[imu][imu_after]
    np.testing.assert_allclose(offset, np.tile([0.02, -0.01, 0.005], (offset.shape[0], 1)), rtol=0, atol=1e-15)
    assert log.meta["bias_step_time"] == 21.6


# ---------------------------------------------------------------------------------------- sensor models


@pytest.mark.parametrize("theta_deg", [9.0, 11.0])
def test_standing_aircraft_reads_g_sin_theta_0_minus_g_cos_theta(theta_deg):
    """At rest nose-up by θ the accelerometer reads (g sin θ, 0, −g cos θ) (docs/theory/nonlinear-flight.md)."""
    theta = theta_deg * DEG
    record = make_record(120.0, euler=(0.0, theta, 0.7), airspeed=0.0, on_ground=True, standing=True)
    expected = STANDARD_GRAVITY * np.array([np.sin(theta), 0.0, -np.cos(theta)])
    clean = sensor_log(record, **case_args("NN/NB/NW"), seed=4)
    np.testing.assert_allclose(clean.imu.accel, np.tile(expected, (clean.imu.t.size, 1)), rtol=0, atol=1e-12)
    noisy = sensor_log(record, **case_args("N/NB/NW"), seed=4)
    n = noisy.imu.t.size
    np.testing.assert_allclose(noisy.imu.accel.mean(axis=0), expected, rtol=0, atol=5 * 0.025 / np.sqrt(n))
    # the static gravity direction d_b = −f/|f| points down and aft of the body z-axis
    assert noisy.truth is not None and np.all(noisy.truth.on_ground)


def test_magnetometer_magnitude_dip_and_declination():
    record = make_record(30.0)
    log = sensor_log(record, **case_args("NN/NB/NW"), seed=2)
    imu = np.searchsorted(record.t, log.mag.t)
    assert np.array_equal(log.mag.t, log.imu.t) and log.mag.unit == "G"
    np.testing.assert_allclose(np.linalg.norm(log.mag.field, axis=1), 0.54, rtol=0, atol=1e-12)
    field_n = np.einsum("nij,nj->ni", rotation_body_to_ned(record.q_wxyz[imu]), log.mag.field)
    dip = np.arctan2(field_n[:, 2], np.hypot(field_n[:, 0], field_n[:, 1]))
    np.testing.assert_allclose(dip, 72.0 * DEG, rtol=0, atol=1e-12)
    np.testing.assert_allclose(field_n[:, 1], 0.0, atol=1e-12)  # declination 0: the field points north
    # level, heading north: the body reading is the NED field itself
    level = sensor_log(make_record(5.0, euler=(0.0, 0.0, 0.0)), **case_args("NN/NB/NW"), seed=2)
    np.testing.assert_allclose(level.mag.field, np.tile(DEFAULT_FIELD_NED, (level.mag.t.size, 1)), atol=1e-15)
    # the three parameters
    config = SensorConfig(field_strength_g=0.5, field_dip_deg=60.0, declination_deg=12.0)
    other = sensor_log(record, **case_args("NN/NB/NW"), seed=2, config=config)
    other_n = np.einsum("nij,nj->ni", rotation_body_to_ned(record.q_wxyz[imu]), other.mag.field)
    np.testing.assert_allclose(np.linalg.norm(other_n, axis=1), 0.5, atol=1e-12)
    np.testing.assert_allclose(np.arctan2(other_n[:, 1], other_n[:, 0]), 12.0 * DEG, atol=1e-12)
    np.testing.assert_allclose(np.arcsin(other_n[:, 2] / 0.5), 60.0 * DEG, atol=1e-12)
    assert other.meta["declination_deg"] == 12.0 and log.meta["declination_deg"] == 0.0


def test_imu_and_gps_rates():
    record = make_record(100.0)
    log = sensor_log(record, **case_args("N/NB/NW"), seed=5)
    np.testing.assert_allclose(np.diff(log.imu.t), 0.02, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(log.imu.t, record.t[::4])
    np.testing.assert_allclose(np.diff(log.gps.t), 0.25, rtol=0, atol=1e-12)
    assert log.gps.t.size == 401 and log.gps.t[0] == 0.0 and log.gps.t[-1] == 100.0
    np.testing.assert_array_equal(log.gps.tow, GPS_TOW0_S + log.gps.t)
    np.testing.assert_array_equal(log.gps.fix, 3.0)


def test_gps_dropouts_remove_exactly_the_epochs_in_the_window():
    record = make_record(60.0)
    windows = ((10.0, 2.1), (30.3, 0.2), (59.9, 5.0))
    full = sensor_log(record, **case_args("N/NB/NW"), seed=6)
    cut = sensor_log(record, **case_args("N/NB/NW"), seed=6, config=SensorConfig(gps_dropouts=windows))
    inside = np.zeros(full.gps.t.size, dtype=bool)
    for start, duration in windows:
        inside |= (full.gps.t >= start) & (full.gps.t < start + duration)
    # [10, 12.1): 10.0 ... 12.0 (9 epochs); [30.3, 30.5): 30.25 is before it, 30.5 after it; 60.0 at the end
    assert int(inside.sum()) == 9 + 0 + 1
    assert np.array_equal(cut.gps.t, full.gps.t[~inside])
    for name in ("lat_deg", "lon_deg", "alt_m", "vel_ned", "tow", "fix"):
        # the remaining epochs keep their noise bitwise (the dropout does not shift the stream)
        assert np.array_equal(getattr(cut.gps, name), getattr(full.gps, name)[~inside]), name
    assert np.array_equal(cut.imu.gyro, full.imu.gyro)
    assert cut.meta["sensor_config"]["gps_dropouts"] == [list(w) for w in windows]


@pytest.mark.parametrize("scale", [1.0, 1.05, 0.9])
def test_pitot_reads_airspeed_over_k(scale):
    record = make_record(200.0, airspeed=np.linspace(12.0, 24.0, 40001))
    clean = sensor_log(record, **case_args("NN/NB/NW"), seed=3, config=SensorConfig(pitot_scale=scale))
    assert clean.air is not None and clean.air.kind == "IAS"
    imu = np.searchsorted(record.t, clean.air.t)
    np.testing.assert_allclose(clean.air.speed * scale, record.airspeed[imu], rtol=1e-14)
    noisy = sensor_log(record, **case_args("N/NB/NW"), seed=3, config=SensorConfig(pitot_scale=scale))
    assert noisy.air is not None
    error = noisy.air.speed - record.airspeed[imu] / scale
    assert abs(error.mean()) < 5 * 0.45 / np.sqrt(error.size)
    # least-squares k of TAS = k IAS (what the wind filter estimates, docs/theory/attitude-filters.md)
    k = np.sum(record.airspeed[imu] * noisy.air.speed) / np.sum(noisy.air.speed**2)
    assert abs(k - scale) < 0.005


def test_pitot_never_reads_negative():
    record = make_record(50.0, airspeed=0.0, standing=True, on_ground=True)
    log = sensor_log(record, **case_args("N/NB/NW"), seed=8)
    assert log.air is not None and np.all(log.air.speed >= 0.0) and np.any(log.air.speed > 0.0)


def test_nn_case_is_noise_free_except_gps_position():
    record = make_record(600.0)
    log = sensor_log(record, **case_args("NN/NB/NW"), seed=9)
    noise = residuals(log, record)
    for name in ("gyro", "accel", "mag", "gps_vel", "airspeed"):
        assert np.max(np.abs(noise[name])) < 1e-12, name
    imu = np.searchsorted(record.t, log.imu.t)
    assert np.array_equal(log.imu.gyro, record.omega_body[imu]) and np.array_equal(log.imu.accel,
                                                                                   record.specific_force_body[imu])
    np.testing.assert_allclose(noise["gps_pos"].std(axis=0, ddof=1), 0.01, rtol=0.05)
    # no two consecutive epochs repeat their position (the frozen-receiver test, docs/theory/attitude-filters.md)
    assert np.all(np.diff(log.gps.lat_deg) != 0.0) and np.all(np.diff(log.gps.lon_deg) != 0.0)
    assert SensorConfig().sigmas(noise=False) == {
        "gyro": 0.0, "accel": 0.0, "mag": 0.0, "gps_pos": 0.01, "gps_vel": 0.0, "airspeed": 0.0
    }
    assert log.meta["applied_sigmas"]["gps_pos"] == 0.01 and log.meta["applied_sigmas"]["gyro"] == 0.0


# ------------------------------------------------------------------------------------------ randomness


def _arrays(log: FlightLog) -> dict[str, np.ndarray]:
    assert log.air is not None
    return {
        "gyro": log.imu.gyro, "accel": log.imu.accel, "mag": log.mag.field, "gps_lat": log.gps.lat_deg,
        "gps_vel": log.gps.vel_ned, "airspeed": log.air.speed,
    }


def test_same_seed_same_log_and_other_seeds_differ():
    record = make_record(30.0)
    first = sensor_log(record, **case_args("N/B/NW"), seed=21)
    again = sensor_log(record, **case_args("N/B/NW"), seed=21)
    for name, array in _arrays(first).items():
        assert np.array_equal(array, _arrays(again)[name]), name
    for other in (
        sensor_log(record, **case_args("N/B/NW"), seed=22),
        sensor_log(record, **case_args("N/B/NW"), seed=21, repetition=1),
        sensor_log(record, **case_args("N/NB/NW"), seed=21),
    ):
        for name in ("accel", "mag", "gps_vel", "airspeed"):  # gyro differs by the bias in the NB case anyway
            assert not np.array_equal(_arrays(other)[name], _arrays(first)[name]), name


@pytest.mark.parametrize(
    ("changed", "stream"),
    [
        ({"sigma_gyro": 0.01}, "gyro"),
        ({"sigma_accel": 0.05}, "accel"),
        ({"sigma_mag": 0.0}, "mag"),
        ({"sigma_gps_vel": 0.2}, "gps_vel"),
        ({"sigma_ias": 1.0}, "airspeed"),
    ],
)
def test_changing_one_sigma_leaves_the_other_streams_unchanged(changed, stream):
    record = make_record(30.0)
    base = _arrays(sensor_log(record, **case_args("N/NB/NW"), seed=5))
    other = _arrays(sensor_log(record, **case_args("N/NB/NW"), seed=5, config=SensorConfig(**changed)))
    for name in base:
        same = np.array_equal(base[name], other[name])
        assert same == (name != stream), name


def test_streams_follow_the_documented_spawn_order():
    """Stream k of case c, repetition r is SeedSequence(seed).spawn(8)[c].spawn(r + 1)[r].spawn(6)[k]."""
    seed, code, repetition = 1234, stream_code(noise=True, bias=True, wind=True), 3
    assert code == 7 and stream_code(False, False, False) == 0 and stream_code(True, False, True) == 5
    codes = [stream_code(bool(n), bool(b), bool(w)) for n in (0, 1) for b in (0, 1) for w in (0, 1)]
    assert codes == list(range(8))
    streams = sensor_streams(seed, noise=True, bias=True, wind=True, repetition=repetition)
    assert tuple(streams) == SENSOR_STREAMS == ("gyro", "accel", "mag", "gps_pos", "gps_vel", "airspeed")
    chain = np.random.SeedSequence(seed).spawn(8)[code].spawn(repetition + 1)[repetition].spawn(6)
    for k, name in enumerate(SENSOR_STREAMS):
        expected = np.random.default_rng(chain[k]).standard_normal(5)
        assert np.array_equal(streams[name].standard_normal(5), expected), name
    # and the gyro noise of a log is the first draw of its stream
    record = make_record(10.0, wind=(2.0, 1.0, 0.0))
    log = sensor_log(record, **case_args("N/B/W"), seed=seed, repetition=repetition,
                     config=SensorConfig(gyro_bias=(0, 0, 0)))
    m = log.imu.t.size
    gyro_noise = 0.0035 * np.random.default_rng(chain[0]).standard_normal((m, 3))
    assert np.array_equal(log.imu.gyro, record.omega_body[::4] + gyro_noise)
    assert log.meta["noise_streams"] == list(SENSOR_STREAMS)


# ----------------------------------------------------------------------------------------------- flags


@pytest.mark.parametrize("name", ["noise", "bias", "wind"])
def test_flags_must_be_bool(name):
    flags = {"noise": True, "bias": False, "wind": False} | {name: 1}
    with pytest.raises(InvalidValueError, match=rf"{name} must be a bool; got 1"):
        stream_code(**flags)
    with pytest.raises(InvalidValueError, match=rf"{name} must be a bool; got 1"):
        sensor_streams(0, **flags)
    with pytest.raises(InvalidValueError, match=rf"{name} must be a bool; got 1"):
        sensor_log(make_record(1.0), **flags, seed=0)
    assert stream_code(np.bool_(True), np.bool_(False), np.bool_(True)) == 5


def test_flag_label_and_the_default_case_in_meta():
    assert flags_label(True, False, True) == "noise on, bias off, wind on"
    log = sensor_log(make_record(1.0), noise=False, bias=True, wind=False, seed=0)
    assert log.meta["case"] == "noise off, bias on, wind off" and log.meta["notes"].count("noise off, bias on") == 1
    with pytest.raises(InvalidValueError, match=r"label must be a string or None; got int"):
        sensor_log(make_record(1.0), **case_flags("N/NB/NW"), label=3, seed=0)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------- the log


def test_log_structure_truth_reference_extras_events_meta():
    record = make_record(40.0, wind=steady_wind_ned(6.0, 277.0), on_ground=np.arange(8001) < 1000)
    throttle = np.clip(np.arange(record.size) / 4000.0, 0.0, 1.0)
    commands = {
        "cmd_aileron": TimedChannel(record.t[::8], np.sin(record.t[::8])),
        "cmd_throttle": (record.t[::8], throttle[::8]),
    }
    events = {"liftoff": 5.0, "touchdown": 30.0, "stop": 38.0}
    log = sensor_log(record, **case_args("N/B/W"), seed=7, throttle=throttle, commands=commands, events=events,
                     notes="unit test")
    assert log.truth is not None and log.reference is not None and log.throttle is not None
    assert np.array_equal(log.truth.t, record.t)  # truth at the record rate
    for name in ("q_wxyz", "wind_ned", "pos_ned", "vel_ned", "airspeed", "on_ground"):
        assert np.array_equal(getattr(log.truth, name), getattr(record, name)), name
    assert log.reference.label == "truth" and np.all(log.reference.valid)
    assert np.array_equal(log.reference.t, log.imu.t)
    assert np.array_equal(log.reference.q_wxyz, record.q_wxyz[::4])
    assert np.array_equal(log.throttle.t, log.imu.t) and np.array_equal(log.throttle.value, throttle[::4])
    assert set(log.extras) == {"cmd_aileron", "cmd_throttle"}
    assert np.array_equal(log.extras["cmd_throttle"].value, throttle[::8])
    assert log.events == events
    meta = log.meta
    assert meta["source"] == FLY_SOURCE == "uavtrack fly"
    assert meta["case"] == "N/B/W" and meta["seed"] == 7 and meta["repetition"] == 0
    assert meta["sensor_config"] == SensorConfig().to_json() and meta["declination_deg"] == 0.0
    assert meta["applied_gyro_bias"] == list(CASE_BIAS_RAD_S)
    assert meta["gps_origin"] == list(ORIGIN) and meta["record_rate_hz"] == pytest.approx(200.0)
    assert "case N/B/W" in meta["notes"] and meta["notes"].endswith("unit test")
    assert meta["wind_peak_mps"] == pytest.approx(6.0)


def test_gps_position_converts_from_the_runway_origin():
    record = make_record(20.0)
    log = sensor_log(record, **case_args("NN/NB/NW"), seed=1)
    gps = np.searchsorted(record.t, log.gps.t)
    pos = record.pos_ned[gps]
    north = (log.gps.lat_deg - ORIGIN[0]) * DEG * EARTH_RADIUS_M
    east = (log.gps.lon_deg - ORIGIN[1]) * DEG * EARTH_RADIUS_M * np.cos(ORIGIN[0] * DEG)
    np.testing.assert_allclose(north, pos[:, 0], atol=0.06)
    np.testing.assert_allclose(east, pos[:, 1], atol=0.06)
    np.testing.assert_allclose(log.gps.alt_m, ORIGIN[2] - pos[:, 2], atol=0.06)
    assert np.all(log.gps.alt_m > ORIGIN[2] + 49.0)  # 50 m up: altitude grows upward


def test_flat_earth_and_field_helpers():
    rng = np.random.default_rng(0)
    pos = rng.normal(0.0, 2000.0, (50, 3))
    lat, lon, alt = ned_to_geodetic(pos, ORIGIN)
    np.testing.assert_allclose(geodetic_to_ned(lat, lon, alt, ORIGIN), pos, atol=1e-7)
    one_km_north = ned_to_geodetic([[1000.0, 0.0, 0.0]], ORIGIN)[0][0] - ORIGIN[0]
    assert one_km_north == pytest.approx(1000.0 / 111319.49, rel=1e-6)
    field = earth_field_ned(0.54, 72.0, 0.0)
    np.testing.assert_allclose(field, DEFAULT_FIELD_NED, atol=1e-16)
    assert np.linalg.norm(earth_field_ned(0.3, -40.0, 25.0)) == pytest.approx(0.3)


def test_wind_helpers():
    wind = steady_wind_ned(6.0, 277.0)  # from 277°: the air moves toward 97°, east and a little south
    np.testing.assert_allclose(wind, [6.0 * np.cos(97.0 * DEG), 6.0 * np.sin(97.0 * DEG), 0.0], atol=1e-12)
    assert wind[0] < 0.0 < wind[1]
    speed, source = wind_from(wind)
    assert speed == pytest.approx(6.0) and source == pytest.approx(277.0)
    assert wind_from(steady_wind_ned(3.0, 0.0))[1] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(steady_wind_ned(3.0, 0.0), [-3.0, 0.0, 0.0], atol=1e-12)  # from north: southward
    assert not np.any(case_wind_ned(False))
    np.testing.assert_allclose(case_wind_ned(True), wind)
    np.testing.assert_allclose(case_wind_ned(np.bool_(True), speed_mps=3.0, from_deg=0.0), [-3.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(wind_ned_fps(wind) * FOOT_M, wind)
    with pytest.raises(InvalidValueError, match=r"speed_mps must be >= 0 m/s; got -1"):
        steady_wind_ned(-1.0, 10.0)
    with pytest.raises(InvalidValueError, match=r"from_deg must be a finite number; got nan"):
        steady_wind_ned(1.0, float("nan"))
    with pytest.raises(InvalidValueError, match=r"wind must be a bool \(True: the W wind, False: none\); got 'N/NB/W'"):
        case_wind_ned("N/NB/W")  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match=r"wind_ned must be \(3,\)"):
        wind_ned_fps([1.0, 2.0])


# ------------------------------------------------------------------------------------------ bad input


def _bad_record(**changes: Any) -> dict[str, Any]:
    values = record_fields(make_record(1.0))
    values.update(changes)
    return values


N = 201


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        ({"t": np.zeros((N, 1))}, DimensionError, r"FlightTruthRecord.t must be \(N,\) times in s; got shape"),
        ({"t": [0.0]}, DimensionError, r"FlightTruthRecord.t must hold at least 2 samples; got 1"),
        ({"t": np.r_[0.0, 0.0, np.arange(2, N) / RATE]}, InvalidValueError, r"strictly increasing; t\[1\] = 0.0"),
        ({"t": np.r_[np.arange(N - 1) / RATE, 1.2]}, InvalidValueError, r"must be uniformly sampled"),
        ({"t": np.r_[np.nan, np.arange(1, N) / RATE]}, InvalidValueError, r"FlightTruthRecord.t must be finite"),
        ({"t": "abc"}, InvalidValueError, r"FlightTruthRecord.t must be a numeric array"),
        ({"pos_ned": np.zeros((N, 2))}, DimensionError,
         r"FlightTruthRecord.pos_ned must be \(N = 201, 3\) NED positions in m; got shape \(201, 2\)"),
        ({"vel_ned": np.zeros((N - 1, 3))}, DimensionError, r"vel_ned must be \(N = 201, 3\).*got shape \(200, 3\)"),
        ({"q_wxyz": np.zeros((N, 3))}, DimensionError, r"q_wxyz must be \(N = 201, 4\) unit quaternions"),
        ({"q_wxyz": np.tile([1.0, 0.1, 0.0, 0.0], (N, 1))}, InvalidValueError, r"unit quaternions.*row 0 has \|q\|"),
        ({"omega_body": np.full((N, 3), np.inf)}, InvalidValueError, r"omega_body must be finite; entry \(0, 0\)"),
        ({"specific_force_body": np.zeros(N)}, DimensionError, r"specific_force_body must be \(N = 201, 3\)"),
        ({"airspeed": np.zeros((N, 1))}, DimensionError, r"airspeed must be \(N = 201,\) true airspeeds"),
        ({"airspeed": np.full(N, -1.0)}, InvalidValueError, r"airspeed must be >= 0 m/s; airspeed\[0\] = -1.0"),
        ({"wind_ned": np.zeros((3, N))}, DimensionError, r"wind_ned must be \(N = 201, 3\)"),
        ({"on_ground": np.full(N, 0.5)}, InvalidValueError, r"on_ground must be bool \(or 0/1\); on_ground\[0\] = 0.5"),
        ({"on_ground": np.zeros(N + 1, dtype=bool)}, DimensionError, r"on_ground must be \(N = 201,\)"),
        ({"origin_lat_deg": 89.5}, InvalidValueError, r"origin_lat_deg must lie within ±89° \(flat earth\); got 89.5"),
        ({"origin_lat_deg": "north"}, InvalidValueError, r"origin_lat_deg must be a finite number"),
        ({"origin_lon_deg": np.nan}, InvalidValueError, r"origin_lon_deg must be a finite number"),
        ({"origin_alt_m": True}, InvalidValueError, r"origin_alt_m must be a finite number"),
    ],
)
def test_bad_records(changes, error, message):
    with pytest.raises(error, match=message):
        FlightTruthRecord(**_bad_record(**changes))


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        ({"sigma_gyro": -0.1}, InvalidValueError, r"SensorConfig.sigma_gyro must be a standard deviation >= 0"),
        ({"sigma_ias": float("nan")}, InvalidValueError, r"SensorConfig.sigma_ias must be a finite number"),
        ({"imu_rate_hz": 0.0}, InvalidValueError, r"SensorConfig.imu_rate_hz must be > 0 \(a rate in Hz\)"),
        ({"gyro_bias": (0.1, 0.2)}, DimensionError,
         r"SensorConfig.gyro_bias must be \(3,\) gyro bias \(p, q, r\) in rad/s; got shape \(2,\)"),
        ({"gyro_bias_step_s": "late"}, InvalidValueError, r"gyro_bias_step_s must be a finite number"),
        ({"field_dip_deg": 95.0}, InvalidValueError, r"field_dip_deg must lie within \[-90, 90\] deg; got 95.0"),
        ({"field_strength_g": 0.0}, InvalidValueError, r"field_strength_g must be > 0"),
        ({"pitot_scale": -1.0}, InvalidValueError, r"pitot_scale must be > 0 \(k of TAS = k·IAS\)"),
        ({"gps_dropouts": 5}, InvalidValueError, r"gps_dropouts must be a sequence of \(start_s, duration_s\)"),
        ({"gps_dropouts": [(1.0,)]}, InvalidValueError, r"gps_dropouts\[0\] must be a \(start_s, duration_s\) pair"),
        ({"gps_dropouts": [(1.0, 0.0)]}, InvalidValueError, r"gps_dropouts\[0\] duration must be > 0 s; got 0.0"),
        ({"gps_dropouts": [(np.inf, 1.0)]}, InvalidValueError, r"gps_dropouts\[0\] start must be a finite number"),
        ({"gps_tow0_s": None}, InvalidValueError, r"gps_tow0_s must be a finite number"),
    ],
)
def test_bad_configs(changes, error, message):
    with pytest.raises(error, match=message):
        SensorConfig(**changes)


def test_rates_must_be_whole_record_steps():
    record = make_record(2.0)
    with pytest.raises(InvalidValueError, match=r"imu_rate_hz = 60 Hz must be the record rate 200 Hz over a whole "
                                                r"number of steps; got 3.33333 steps"):
        simulate_sensors(record, config=SensorConfig(imu_rate_hz=60.0), **case_flags("N/NB/NW"), seed=0)
    with pytest.raises(InvalidValueError, match=r"gps_rate_hz = 400 Hz .* got 0.5 steps"):
        simulate_sensors(record, config=SensorConfig(gps_rate_hz=400.0), **case_flags("N/NB/NW"), seed=0)


@pytest.mark.parametrize(
    ("options", "error", "message"),
    [
        ({"record": "log"}, InvalidValueError, r"record must be a FlightTruthRecord; got str"),
        ({"config": {"sigma_gyro": 0.1}}, InvalidValueError, r"config must be a SensorConfig or None; got dict"),
        ({"bias": "B"}, InvalidValueError, r"bias must be a bool; got 'B'"),
        ({"seed": -1}, InvalidValueError, r"seed must be a whole number >= 0; got -1"),
        ({"seed": 1.5}, InvalidValueError, r"seed must be a whole number >= 0; got 1.5"),
        ({"repetition": "0"}, InvalidValueError, r"repetition must be a whole number >= 0; got '0'"),
        ({"throttle": np.zeros(5)}, DimensionError, r"throttle must be \(N,\) = \(201,\), one normalized command"),
        ({"throttle": np.full(201, 1.5)}, InvalidValueError, r"throttle must be a normalized command in \[0, 1\]"),
        ({"throttle": "full"}, InvalidValueError, r"throttle must be a numeric \(N,\) array"),
        ({"commands": [1, 2]}, InvalidValueError, r"commands must be a mapping name -> TimedChannel"),
        ({"commands": {"": ([0.0], [1.0])}}, InvalidValueError, r"commands: every name must be a non-empty string"),
        ({"commands": {"cmd": 3.0}}, InvalidValueError, r"commands\['cmd'\] must be a TimedChannel or a \(t, value\)"),
        ({"commands": {"cmd": ([0.0, 1.0], [1.0])}}, LogFormatError, r"extras.value: expected 2 rows"),
        ({"commands": {"cmd": ([0.0], [np.nan])}}, InvalidValueError, r"commands\['cmd'\].value must be finite"),
        ({"events": {"liftoff": np.nan}}, InvalidValueError, r"events\['liftoff'\] must be a finite number \(a time"),
        ({"events": {"liftoff": "soon"}}, InvalidValueError, r"events\['liftoff'\] must be a finite number \(a time"),
        ({"events": {3: 1.0}}, InvalidValueError, r"events: every name must be a non-empty string; got 3"),
        ({"events": [("liftoff", 1.0)]}, InvalidValueError, r"events must be a mapping name -> time in s"),
        ({"notes": 5}, InvalidValueError, r"notes must be a string; got int"),
        ({"wind": True}, InvalidValueError, r"case N/NB/NW says wind \(W, wind=True\), but record.wind_ned is calm"),
        ({"wind": True, "label": None}, InvalidValueError,
         r"the flags \(noise on, bias off, wind on\) say wind \(W, wind=True\), but record.wind_ned is calm"),
    ],
)
def test_bad_sensor_log_arguments(options, error, message):
    arguments: dict[str, Any] = {"record": make_record(1.0), **case_args("N/NB/NW"), "seed": 0} | options
    with pytest.raises(error, match=message):
        sensor_log(**arguments)


def test_windy_record_needs_a_w_case():
    record = make_record(1.0, wind=(1.0, 0.0, 0.0))
    message = r"case N/NB/NW says no wind \(NW, wind=False\), but record.wind_ned reaches 1 m/s"
    with pytest.raises(InvalidValueError, match=message):
        sensor_log(record, **case_args("N/NB/NW"), seed=0)
    assert sensor_log(record, **case_args("N/NB/W"), seed=0).meta["case"] == "N/NB/W"


def test_simulate_sensors_rejects_non_records():
    with pytest.raises(InvalidValueError, match=r"record must be a FlightTruthRecord; got dict"):
        simulate_sensors({}, **case_flags("N/NB/NW"), seed=0)  # type: ignore[arg-type]


def test_record_arrays_are_read_only_copies():
    values = _bad_record()
    source = values["pos_ned"].copy()
    values["pos_ned"] = source
    record = FlightTruthRecord(**values)
    source[0, 0] = 99.0
    assert record.pos_ned[0, 0] != 99.0
    with pytest.raises(ValueError, match="read-only"):
        record.pos_ned[0, 0] = 1.0
    assert record.on_ground.dtype == bool and record.size == N and record.rate_hz == pytest.approx(RATE)


def test_ground_flags_are_a_locked_bool_copy_and_readings_are_locked():
    values = _bad_record()
    ground = np.asarray(values["on_ground"], dtype=float).copy()
    values["on_ground"] = ground
    record = FlightTruthRecord(**values)
    assert record.on_ground.dtype == bool and not record.on_ground.flags.writeable and ground.flags.writeable
    np.testing.assert_array_equal(record.on_ground, ground.astype(bool))
    readings = simulate_sensors(record, **case_flags("N/B/W"), seed=0)
    for item in dataclasses.fields(readings):
        value = getattr(readings, item.name)
        if isinstance(value, np.ndarray):
            assert not value.flags.writeable, item.name


def test_config_round_trips_through_its_dict():
    """``SensorConfig(**config.to_json())`` rebuilds the config (how meta and callers copy it with changes)."""
    config = SensorConfig(gps_dropouts=[(100.0, 30.0)], gyro_bias=[0.01, 0.0, -0.02], gyro_bias_step_s=21.6)
    values = config.to_json()
    assert values["gps_dropouts"] == [[100.0, 30.0]] and values["gyro_bias"] == [0.01, 0.0, -0.02]
    assert SensorConfig(**values) == config
    assert SensorConfig(**{**values, "pitot_scale": 1.05}) == dataclasses.replace(config, pitot_scale=1.05)
    assert config.gps_dropouts == ((100.0, 30.0),) and config.gyro_bias == (0.01, 0.0, -0.02)
