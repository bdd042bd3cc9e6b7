"""Bad input (docs/theory/attitude-filters.md): one test per row, on short kinematic logs with injected faults.

Each test corrupts a clean log at known steps (with ``dataclasses.replace`` on the frozen ``FlightLog``)
and checks the flag of that rule on exactly those steps, that the corresponding update is skipped (no innovation
row) or handled as specified, and that the state stays finite and close to the truth. The base logs are
a 25 s stand-still (mode 2 from 10 s) and a 40 s straight-then-turning flight forced into mode 3.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pydantic
import pytest
from flights import (
    QUIET_GPS,
    TURN_FORCE,
    euler_error,
    index_at,
    keep_imu_rows,
    mode1_angles,
    run,
    still_log,
    turn_log,
    with_gps,
    with_imu,
    with_mag,
    writable,
)

from uavtrack.conventions import DEG
from uavtrack.errors import InvalidValueError, LogFormatError
from uavtrack.estimation.attitude import (
    AttitudeEKFConfig,
    AttitudeResult,
    Mode,
    Sensor,
    StatusFlag,
    run_attitude_ekf,
)
from uavtrack.estimation.logs.types import FlightLog
from uavtrack.sim.logs.kinematic_flight import generate_log, still

T_FAULT = 15.5
"""Time of a single injected fault in the stand-still log (mode 2)."""

BAD_VALUES = {"nan": np.nan, "inf": np.inf, "zero": 0.0}


@pytest.fixture(scope="module")
def clean() -> AttitudeResult:
    return run(still_log())


def _steps(result: AttitudeResult, flag: StatusFlag) -> np.ndarray:
    return np.flatnonzero(result.flags & flag)


def _rows_at(result: AttitudeResult, t: float, sensor: Sensor | None = None) -> np.ndarray:
    inn = result.innovations
    sel = inn["t_s"] == t
    if sensor is not None:
        sel &= inn["sensor"] == int(sensor)
    return inn[sel]


def _assert_healthy(result: AttitudeResult, log: FlightLog, tolerance_deg: float = 1.0) -> None:
    k = index_at(result, result.events[0].t)
    assert np.all(np.isfinite(result.q_wxyz[k:])) and np.all(np.isfinite(result.sigma[k:]))
    assert np.all(np.isfinite(result.bias[k:]))
    settled = result.t >= result.events[0].t + 2.0  # after the transient of the P0 = (5°)² start
    error = np.abs(euler_error(result, log)[settled])
    assert np.max(error) < tolerance_deg * DEG, np.max(error, axis=0) / DEG


# --------------------------------------------------------------------------------------------- gyro


@pytest.mark.parametrize("value", ["nan", "inf"])
def test_nonfinite_gyro_sample(value, clean):
    """GYRO_INVALID on that step only; the step propagates on the last valid rate with a larger σ_g."""
    log = still_log()
    gyro = writable(log.imu.gyro)
    k = index_at(clean, T_FAULT)
    gyro[k, 1] = BAD_VALUES[value]
    result = run(with_imu(log, gyro=gyro))
    np.testing.assert_array_equal(_steps(result, StatusFlag.GYRO_INVALID), [k])
    assert not np.any(result.flags & StatusFlag.DEGRADED)
    assert result.sigma[k, 0] > clean.sigma[k, 0] + 0.05 * DEG, (result.sigma[k, :3], clean.sigma[k, :3])
    _assert_healthy(result, log, 0.5)


def test_invalid_gyro_for_one_second_sets_degraded(clean):
    """1.5 s of NaN gyro: GYRO_INVALID throughout, DEGRADED from 1 s after the first invalid sample, not before."""
    log = still_log()
    gyro = writable(log.imu.gyro)
    invalid = (log.imu.t >= 15.0) & (log.imu.t <= 16.5)
    gyro[invalid] = np.nan
    result = run(with_imu(log, gyro=gyro))
    np.testing.assert_array_equal(_steps(result, StatusFlag.GYRO_INVALID), np.flatnonzero(invalid))
    t_first = result.t[invalid][0]
    expected = np.flatnonzero(invalid & (result.t - t_first >= 1.0))
    np.testing.assert_array_equal(_steps(result, StatusFlag.DEGRADED), expected)
    assert result.t[expected[0]] - t_first == pytest.approx(1.0, abs=0.021)
    _assert_healthy(result, log, 1.0)


# ------------------------------------------------------------------------------ accelerometer / magnetometer


@pytest.mark.parametrize("value", ["nan", "inf", "zero"])
@pytest.mark.parametrize("sensor", ["acc", "mag"])
def test_invalid_acc_or_mag_sample_skips_its_update(sensor, value, clean):
    """Mode 2: ACC_INVALID / MAG_INVALID on that step, no row of that update, the other update still runs."""
    log = still_log()
    k = index_at(clean, T_FAULT)
    if sensor == "acc":
        accel = writable(log.imu.accel)
        accel[k] = BAD_VALUES[value] if value == "zero" else [0.1, BAD_VALUES[value], -9.8]
        bad_log, flag = with_imu(log, accel=accel), StatusFlag.ACC_INVALID
        skipped, kept = Sensor.GRAVITY, Sensor.MAG_HEADING
    else:
        field = writable(log.mag.field)
        field[k] = BAD_VALUES[value] if value == "zero" else [0.2, 0.0, BAD_VALUES[value]]
        bad_log, flag = with_mag(log, field), StatusFlag.MAG_INVALID
        skipped, kept = Sensor.MAG_HEADING, Sensor.GRAVITY
    result = run(bad_log)
    np.testing.assert_array_equal(_steps(result, flag), [k])
    t = result.t[k]
    assert _rows_at(clean, t, skipped).size == 1
    assert _rows_at(result, t, skipped).size == 0
    assert _rows_at(result, t, kept).size == 1
    _assert_healthy(result, log, 0.5)


@pytest.mark.parametrize(("sensor", "value"), [("gyro", "nan"), ("acc", "nan"), ("acc", "zero"), ("mag", "inf"),
                                               ("mag", "zero")])
def test_invalid_sample_is_kept_out_of_the_mode1_means(sensor, value):
    """Mode 1: the flagged sample enters none of the means: the init report equals the offline means without it."""
    log = still_log()
    k = 100
    gyro, accel, field = writable(log.imu.gyro), writable(log.imu.accel), writable(log.mag.field)
    {"gyro": gyro, "acc": accel, "mag": field}[sensor][k] = BAD_VALUES[value]
    result = run(dataclasses.replace(with_imu(log, gyro=gyro, accel=accel), mag=with_mag(log, field).mag))
    flag = {"gyro": StatusFlag.GYRO_INVALID, "acc": StatusFlag.ACC_INVALID, "mag": StatusFlag.MAG_INVALID}[sensor]
    np.testing.assert_array_equal(_steps(result, flag), [k])
    init = result.init
    assert init["window_start_s"] == result.t[0] and result.events[0].t == pytest.approx(10.0)
    window = (result.t >= init["window_start_s"]) & (result.t <= init["t_end_s"])
    window[k] = False
    f_mean, m_mean = accel[window].mean(0), field[window].mean(0)
    np.testing.assert_allclose(np.radians(init["euler0_deg"]), mode1_angles(f_mean, m_mean), rtol=0, atol=1e-10)
    np.testing.assert_allclose(init["bias0"], gyro[window].mean(0), rtol=0, atol=1e-13)
    assert init["field_norm"] == pytest.approx(np.linalg.norm(m_mean), rel=1e-12)


@pytest.mark.parametrize(("sensor", "scale", "flagged"), [
    ("acc", 1.35, True), ("acc", 0.65, True), ("acc", 1.25, False), ("acc", 0.75, False),
    ("mag", 1.35, True), ("mag", 0.65, True), ("mag", 1.25, False), ("mag", 0.75, False),
])
def test_norm_gates(sensor, scale, flagged, clean):
    """Mode 2: |f| outside (1 ± acc_norm_gate) g gives ACC_DYNAMIC, |m| off by > mag_norm_gate MAG_DISTURBED."""
    log = still_log()
    k = index_at(clean, T_FAULT)
    if sensor == "acc":
        accel = writable(log.imu.accel)
        accel[k] *= scale
        bad_log, flag, update = with_imu(log, accel=accel), StatusFlag.ACC_DYNAMIC, Sensor.GRAVITY
    else:
        field = writable(log.mag.field)
        field[k] *= scale
        bad_log, flag, update = with_mag(log, field), StatusFlag.MAG_DISTURBED, Sensor.MAG_HEADING
    result = run(bad_log)
    rows = _rows_at(result, result.t[k], update)
    if flagged:
        np.testing.assert_array_equal(_steps(result, flag), [k])
        assert rows.size == 0
    else:
        assert _steps(result, flag).size == 0
        assert rows.size == 1 and rows["accepted"][0] == 1.0  # the direction is unchanged
    _assert_healthy(result, log, 0.5)


# ------------------------------------------------------------------------------------------------ time


@pytest.mark.parametrize("kind", ["repeated", "backwards"])
def test_nonmonotonic_timestamp_is_dropped(kind, clean):
    """dt ≤ 0: TIME_NONMONOTONIC, the output repeats the previous step, and the run goes on normally."""
    log = still_log()
    t = writable(log.imu.t)
    k = index_at(clean, T_FAULT)
    t[k] = t[k - 1] if kind == "repeated" else t[k - 1] - 0.013
    result = run(with_imu(log, t=t))
    np.testing.assert_array_equal(_steps(result, StatusFlag.TIME_NONMONOTONIC), [k])
    assert result.flags[k] == StatusFlag.TIME_NONMONOTONIC
    for name in ("q_wxyz", "bias", "sigma", "mode"):
        np.testing.assert_array_equal(getattr(result, name)[k], getattr(result, name)[k - 1], err_msg=name)
    assert _rows_at(result, t[k]).size == (2 if kind == "repeated" else 0)  # the rows of step k - 1 only
    assert result.flags[k + 1] == 0 and _rows_at(result, t[k + 1]).size == 2
    assert result.mode[-1] == Mode.GROUND
    _assert_healthy(result, log, 0.5)


@pytest.mark.parametrize("kind", ["repeated", "backwards"])
def test_nonmonotonic_timestamp_strict_raises(kind, clean):
    """strict=True: LogFormatError naming the index and both times."""
    log = still_log()
    t = writable(log.imu.t)
    k = index_at(clean, T_FAULT)
    t[k] = t[k - 1] if kind == "repeated" else t[k - 1] - 0.013
    with pytest.raises(LogFormatError) as caught:
        run(with_imu(log, t=t), strict=True)
    named = {int(i): float(v) for i, v in re.findall(r"t\[(\d+)\] = (-?\d+(?:\.\d+)?)", str(caught.value))}
    assert set(named) == {k, k - 1}, str(caught.value)
    assert named[k] == pytest.approx(t[k], abs=1e-6) and named[k - 1] == pytest.approx(t[k - 1], abs=1e-6)


@pytest.mark.parametrize(("gap", "flagged"), [(0.8, True), (0.48, False)])
def test_time_gap(gap, flagged, clean):
    """dt > dt_gap (0.5 s): TIME_GAP on the step after the gap, one wider-noise Heun step, state fine."""
    log = still_log()
    t_a = 15.0
    keep = ~((log.imu.t > t_a + 1e-9) & (log.imu.t < t_a + gap - 1e-9))
    result = run(keep_imu_rows(log, keep))
    k = index_at(result, t_a + gap - 1e-9)
    assert result.t[k] - result.t[k - 1] == pytest.approx(gap)
    if flagged:
        np.testing.assert_array_equal(_steps(result, StatusFlag.TIME_GAP), [k])
        assert result.sigma[k, 2] > result.sigma[k - 1, 2] + 0.1 * DEG  # σ_g = 0.1 rad/s over the gap
    else:
        assert _steps(result, StatusFlag.TIME_GAP).size == 0
    _assert_healthy(result, log, 2.0)  # the σ inflated over a gap lets the next noisy samples pull harder


# ------------------------------------------------------------------------------------------------- GPS


def _turn_run(log: FlightLog, **options) -> AttitudeResult:
    return run(log, force_modes=options.pop("force_modes", TURN_FORCE), **options)


@pytest.fixture(scope="module")
def turn_clean() -> AttitudeResult:
    return _turn_run(turn_log())


def _epoch_steps(result: AttitudeResult, epochs: np.ndarray) -> np.ndarray:
    return np.searchsorted(result.t, epochs, side="left")


def _corrupt(kind: str, gps, sel: np.ndarray) -> dict:
    lat, lon, vel, fix = writable(gps.lat_deg), writable(gps.lon_deg), writable(gps.vel_ned), writable(gps.fix)
    if kind == "lat_out_of_range":
        lat[sel] = 91.0
    elif kind == "lon_out_of_range":
        lon[sel] = -181.5
    elif kind == "lat_nan":
        lat[sel] = np.nan
    elif kind == "vel_nan":
        vel[sel, 1] = np.nan
    elif kind == "too_fast":
        vel[sel] = [150.0, 0.0, 0.0]
    elif kind == "no_fix":
        fix[sel] = 1.0
    return {"lat_deg": lat, "lon_deg": lon, "vel_ned": vel, "fix": fix}


@pytest.mark.parametrize("kind", ["lat_out_of_range", "lon_out_of_range", "lat_nan", "vel_nan", "too_fast", "no_fix"])
def test_invalid_gps_epochs_are_flagged_and_not_used(kind, turn_clean):
    """GPS_INVALID on exactly the corrupted epochs; no course or wind update there; mode 3 kept (gap < dwell)."""
    log = turn_log()
    gps = log.gps
    sel = (gps.t >= 20.0) & (gps.t <= 21.0)
    result = _turn_run(with_gps(log, **_corrupt(kind, gps, sel)))
    steps = _epoch_steps(result, gps.t[sel])
    np.testing.assert_array_equal(_steps(result, StatusFlag.GPS_INVALID), steps)
    for k in steps:
        assert _rows_at(turn_clean, result.t[k], Sensor.COURSE).size == 1
        assert _rows_at(result, result.t[k], Sensor.COURSE).size == 0
        assert _rows_at(result, result.t[k], Sensor.WIND).size == 0
    assert np.all(result.mode[index_at(result, 10.1):] == Mode.AIR_GPS)
    _assert_healthy(result, log, 1.5)


@pytest.mark.parametrize("kind", ["frozen", "placeholder_thor", "placeholder_zero"])
def test_frozen_or_placeholder_gps_is_stale(kind, turn_clean):
    """Repeated lat/lon: GPS_STALE and no course update (a placeholder's first epoch differs from the last fix, so
    only its repetitions are caught, by the frozen-receiver test of thesis Section 4.2)."""
    log = turn_log()
    gps = log.gps
    sel = (gps.t >= 20.0) & (gps.t <= 21.0)
    lat, lon = writable(gps.lat_deg), writable(gps.lon_deg)
    if kind == "frozen":
        before = np.flatnonzero(sel)[0] - 1
        lat[sel], lon[sel] = lat[before], lon[before]
        stale = sel
    else:
        lat[sel], lon[sel] = (45.0, -93.0) if kind == "placeholder_thor" else (0.0, 0.0)
        stale = sel.copy()
        stale[np.flatnonzero(sel)[0]] = False
    result = _turn_run(with_gps(log, lat_deg=lat, lon_deg=lon))
    steps = _epoch_steps(result, gps.t[stale])
    np.testing.assert_array_equal(_steps(result, StatusFlag.GPS_STALE), steps)
    assert _steps(result, StatusFlag.GPS_INVALID).size == 0
    for k in steps:
        assert _rows_at(turn_clean, result.t[k], Sensor.COURSE).size == 1
        assert _rows_at(result, result.t[k], Sensor.COURSE).size == 0
    _assert_healthy(result, log, 1.5)


@pytest.mark.parametrize(("t_b", "lost"), [(22.0, False), (30.0, True)])
def test_gps_dropout(t_b, lost):
    """Epochs missing (the receiver sends none) or all invalid: mode 3 rides a short gap out, a long one goes to 4."""
    log = turn_log()
    gps = log.gps
    t_a = 20.0
    gap = (gps.t >= t_a) & (gps.t <= t_b)
    release = [*TURN_FORCE, (10.5, 0)]  # automatic switching once in mode 3
    missing = dataclasses.replace(log, gps=dataclasses.replace(
        gps, t=gps.t[~gap], lat_deg=gps.lat_deg[~gap], lon_deg=gps.lon_deg[~gap], alt_m=gps.alt_m[~gap],
        vel_ned=gps.vel_ned[~gap], tow=gps.tow[~gap], fix=gps.fix[~gap]))
    invalid = with_gps(log, **_corrupt("lat_nan", gps, gap))
    last = gps.t[gps.t < t_a][-1]
    for bad_log in (missing, invalid):
        result = _turn_run(bad_log, force_modes=release)
        switches = [(e.from_mode, e.to_mode, e.reason) for e in result.events if e.reason != "forced"]
        if lost:
            assert switches == [(1, 2, "init_complete"), (3, 4, "gps_lost"), (4, 3, "gps_regained")]
            last_step = result.t[index_at(result, last)]
            assert result.events[-2].t == result.t[np.argmax(result.t - last_step > 3.0)]
            assert result.events[-1].t == result.t[index_at(result, gps.t[gps.t > t_b][0])]
        else:
            assert switches == [(1, 2, "init_complete")]
            assert np.all(result.mode[index_at(result, 10.1):] == Mode.AIR_GPS)
        inn = result.innovations
        in_gap = (inn["t_s"] > result.t[index_at(result, last)]) & (inn["t_s"] < t_b)
        assert not np.any(inn["sensor"][in_gap] == Sensor.COURSE)
        _assert_healthy(result, log, 2.0)


def test_gps_low_speed_in_mode_3():
    """Mode 3 standing still: the air-relative speed is below course_min_speed: GPS_LOW_SPEED, no course update."""
    log = generate_log(still(20.0), noise=QUIET_GPS, rng=np.random.default_rng(4))
    result = run(log, force_modes=[(12.0, Mode.AIR_GPS)])
    valid_epochs = log.gps.t[log.gps.t >= 12.0]
    steps = _epoch_steps(result, valid_epochs)
    np.testing.assert_array_equal(_steps(result, StatusFlag.GPS_LOW_SPEED), steps)
    assert not np.any(result.innovations["sensor"] == Sensor.COURSE)
    assert np.all(result.mode[index_at(result, 12.0):] == Mode.AIR_GPS)


# ------------------------------------------------------------------------------------------ saturation


@pytest.mark.parametrize("source", ["config", "meta"])
def test_gyro_saturation(source, clean):
    """A component ≥ 98 % of gyro_range: SATURATED_GYRO, propagated with the clipped value (and σ_g = 0.5)."""
    log = still_log()
    k = index_at(clean, T_FAULT)
    cfg = AttitudeEKFConfig(gyro_range=2.0) if source == "config" else AttitudeEKFConfig()
    base = log if source == "config" else dataclasses.replace(log, meta={**log.meta, "gyro_range": 2.0})

    def spiked(value: float) -> AttitudeResult:
        gyro = writable(log.imu.gyro)
        gyro[k, 0] = value
        return run(with_imu(base, gyro=gyro), cfg)

    over, at_limit, below = spiked(3.0), spiked(0.98 * 2.0), spiked(1.9)
    np.testing.assert_array_equal(_steps(over, StatusFlag.SATURATED_GYRO), [k])
    np.testing.assert_array_equal(_steps(at_limit, StatusFlag.SATURATED_GYRO), [k])
    assert _steps(below, StatusFlag.SATURATED_GYRO).size == 0
    np.testing.assert_allclose(over.q_wxyz[k], at_limit.q_wxyz[k], rtol=0, atol=1e-15)
    assert not np.allclose(below.q_wxyz[k], at_limit.q_wxyz[k], rtol=0, atol=1e-6)
    assert over.sigma[k, 0] > below.sigma[k, 0] + 0.2 * DEG


@pytest.mark.parametrize("source", ["config", "meta"])
def test_accelerometer_saturation(source, clean):
    """A component ≥ 98 % of accel_range: SATURATED_ACC and no gravity update on that step."""
    log = still_log()
    k = index_at(clean, T_FAULT)
    cfg = AttitudeEKFConfig(accel_range=10.5) if source == "config" else AttitudeEKFConfig()
    base = log if source == "config" else dataclasses.replace(log, meta={**log.meta, "accel_range": 10.5})

    def spiked(f_z: float) -> AttitudeResult:
        accel = writable(log.imu.accel)
        accel[k, 2] = f_z  # |f| stays within the norm gate
        return run(with_imu(base, accel=accel), cfg)

    saturated, fine = spiked(-10.35), spiked(-10.2)
    np.testing.assert_array_equal(_steps(saturated, StatusFlag.SATURATED_ACC), [k])
    assert _rows_at(saturated, saturated.t[k], Sensor.GRAVITY).size == 0
    assert _rows_at(saturated, saturated.t[k], Sensor.MAG_HEADING).size == 1
    assert _steps(fine, StatusFlag.SATURATED_ACC).size == 0
    assert _rows_at(fine, fine.t[k], Sensor.GRAVITY).size == 1
    assert not np.any(clean.flags & (StatusFlag.SATURATED_ACC | StatusFlag.SATURATED_GYRO))


# ---------------------------------------------------------------------------------- gates and lockout


def _rotate_z(vectors: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return vectors @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotate_x(vectors: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return vectors @ np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


@pytest.mark.parametrize("case", ["mag_ground_heading", "mag_ground_vector", "mag_air", "acc_ground", "course"])
def test_gate_rejection_and_lockout_recovery(case):
    """A persistent disturbance: REJECTED_* on every attempt until lockout_s has passed, then RECOVERY and an
    innovation row with recovery = 1 that is accepted."""
    cfg = AttitudeEKFConfig(mag_ground="vector" if case == "mag_ground_vector" else "heading")
    t_a, t_b = (15.0, 20.0) if case.endswith("ground") or case.startswith("mag_ground") else (20.0, 30.0)
    if case in ("mag_air", "course"):
        log, force = turn_log(), TURN_FORCE
    else:
        log, force = still_log(), None
    disturbed = (log.imu.t >= t_a) & (log.imu.t < t_b)
    if case.startswith("mag"):
        field = writable(log.mag.field)
        field[disturbed] = _rotate_z(field[disturbed], 40.0 * DEG)
        bad_log = with_mag(log, field)
        flag, lockout = StatusFlag.REJECTED_MAG, cfg.lockout_mag_s
        sensor = Sensor.MAG_HEADING if case == "mag_ground_heading" else Sensor.MAG_VECTOR
    elif case == "acc_ground":
        accel = writable(log.imu.accel)
        accel[disturbed] = _rotate_x(accel[disturbed], 20.0 * DEG)  # |f| unchanged: not ACC_DYNAMIC
        bad_log, flag, lockout = with_imu(log, accel=accel), StatusFlag.REJECTED_ACC, cfg.lockout_acc_s
        sensor = Sensor.GRAVITY
    else:
        gps = log.gps
        vel = writable(gps.vel_ned)
        sel = (gps.t >= t_a) & (gps.t < t_b)
        vel[sel] = _rotate_z(vel[sel], -30.0 * DEG)  # the course turns by +30°
        bad_log = with_gps(log, vel_ned=vel)
        flag, lockout, sensor = StatusFlag.REJECTED_COURSE, cfg.lockout_course_s, Sensor.COURSE
    result = run(bad_log, cfg, force_modes=force)

    inn = result.innovations
    attempts = inn[(inn["sensor"] == sensor) & (inn["t_s"] >= t_a) & (inn["t_s"] < t_b)]
    first_rejected = attempts["t_s"][0]
    assert attempts["accepted"][0] == 0.0 and first_rejected - t_a < 0.3, attempts[:3]
    recoveries = attempts[attempts["recovery"] == 1.0]
    assert recoveries.size >= 1
    t_recovery = recoveries["t_s"][0]
    # the first recovery comes at the first attempt at least lockout_s after the first rejection
    expected = attempts["t_s"][attempts["t_s"] - first_rejected >= lockout][0]
    assert t_recovery == expected, (t_recovery, expected)
    assert recoveries["accepted"][0] == 1.0
    before = attempts[attempts["t_s"] < t_recovery]
    assert np.all(before["accepted"] == 0.0), "an attempt passed the gate before the recovery"
    flagged = result.t[_steps(result, flag)]
    np.testing.assert_array_equal(np.intersect1d(flagged, before["t_s"]), before["t_s"])
    recovery_steps = result.t[_steps(result, StatusFlag.RECOVERY)]
    assert t_recovery in recovery_steps
    assert not np.any(result.flags[index_at(result, t_recovery)] & flag)
    assert np.all(recovery_steps >= t_a)  # no recovery without a disturbance
    k = index_at(result, result.events[0].t)
    assert np.all(np.isfinite(result.q_wxyz[k:]))


# ---------------------------------------------------------------------------------------- numeric fault


@pytest.mark.parametrize("k", [750, 763])  # 750: a covariance-hygiene step (every 25th)
def test_numeric_fault_is_reverted(k, clean):
    """A huge but finite gyro value makes the step non-finite: it is reverted, NUMERIC_FAULT, state finite."""
    log = still_log()
    gyro = writable(log.imu.gyro)
    gyro[k] = [1e200, 0.0, 0.0]
    result = run(with_imu(log, gyro=gyro))
    np.testing.assert_array_equal(_steps(result, StatusFlag.NUMERIC_FAULT), [k])
    for name in ("q_wxyz", "bias", "sigma"):
        np.testing.assert_array_equal(getattr(result, name)[k], getattr(result, name)[k - 1], err_msg=name)
    _assert_healthy(result, log, 0.5)
    np.testing.assert_allclose(result.q_wxyz[-1], clean.q_wxyz[-1], rtol=0, atol=2e-3)


# ---------------------------------------------------------------------------------- invalid arguments


@pytest.mark.parametrize(("options", "name"), [
    ({"backend": "cuda"}, "backend"),
    ({"t_start": 100.0}, "t_start"),
    ({"t_start": 12.0, "t_end": 11.0}, "t_end"),
    ({"drop_gps": [(5.0, 1.0)]}, "drop_gps"),
    ({"drop_gps": [(5.0,)]}, "drop_gps"),
    ({"drop_gps": [5.0]}, "drop_gps"),
    ({"drop_gps": [(1.0, np.nan)]}, "drop_gps"),
    ({"force_modes": [(12.0, 7)]}, "force_modes"),
    ({"force_modes": [(12.0, 1)]}, "force_modes"),
    ({"force_modes": [(12.0, 2.5)]}, "force_modes"),
    ({"force_modes": [(12.0,)]}, "force_modes"),
    ({"force_modes": [(np.inf, 3)]}, "force_modes"),
])
def test_invalid_arguments_name_the_argument(options, name):
    options = {"backend": "numpy", **options}
    with pytest.raises(InvalidValueError, match=name):
        run_attitude_ekf(still_log(), AttitudeEKFConfig(), **options)


def test_log_must_be_a_flight_log():
    with pytest.raises(InvalidValueError, match="log"):
        run_attitude_ekf({"imu": None}, AttitudeEKFConfig(), backend="numpy")  # type: ignore[arg-type]


@pytest.mark.parametrize("field", [
    {"sigma_gyro": -0.005}, {"sigma_mag_air": 0.0}, {"init_s": -1.0}, {"gate_probability": 1.5},
    {"mag_ground": "compass"}, {"no_such_option": 1.0},
])
def test_config_validation(field):
    with pytest.raises(pydantic.ValidationError, match=next(iter(field))):
        AttitudeEKFConfig(**field)


def test_backend_names_are_checked_at_the_boundary(tmp_path):
    from uavtrack.estimation.attitude import BACKENDS, check_backend
    from uavtrack.experiments.estimate.runner import run_estimate

    assert BACKENDS == ("auto", "numpy", "numba")
    assert [check_backend(name) for name in BACKENDS] == list(BACKENDS)
    for bad in ("cuda", "NUMPY", None, 1):
        with pytest.raises(InvalidValueError, match=r"backend: expected 'auto', 'numpy' or 'numba'"):
            check_backend(bad)
    with pytest.raises(InvalidValueError, match=r"^--backend: expected 'auto', 'numpy' or 'numba', found 'gpu'$"):
        run_estimate(tmp_path / "absent.csv", backend="gpu")  # checked before the log is read
