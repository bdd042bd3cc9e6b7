"""The step API of the attitude filter (docs/theory/attitude-filters.md, the step API).

The step replayed sample by sample through :class:`AttitudeFilter` must give the whole-log run's result
exactly (the same compiled step, the same attachment), the functional :func:`step` must leave its input
alone and agree with the object, every bad-input rule of the whole-log filter must hold when the sample
arrives through the step, and the step's jobs are checked one by one against what the thesis says they do.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from flights import QUIET_GPS, TURN_FORCE, still_log, thesis_log, turn_log, with_gps, with_imu, writable
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.conventions import DEG, quaternion_to_euler
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.attitude import (
    AttitudeEKFConfig,
    AttitudeFilter,
    Calibration,
    FilterState,
    Mode,
    StatusFlag,
    StepSample,
    filter_parameters,
    init_state,
    prepare_samples,
    run_attitude_ekf,
    run_streaming,
    step,
)
from uavtrack.estimation.attitude import state as st
from uavtrack.estimation.attitude.runner import available_backends, select_filter
from uavtrack.estimation.attitude.step import GPS_INVALID, GPS_STALE, GPS_VALID
from uavtrack.estimation.logs import prepare_thor, read_log, read_umn_thor
from uavtrack.estimation.logs.npz import save_flight_log
from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log, still

THOR = "flightlogs/umn_thor_flt75/thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
SWISS = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"
JOBS = select_filter("numpy", 0)[0].stepping
G = 9.80665


def _assert_same_result(streamed, whole) -> None:
    for name in ("t", "q_wxyz", "euler", "bias", "sigma", "mode", "submode", "flags"):
        np.testing.assert_array_equal(getattr(streamed, name), getattr(whole, name), err_msg=name)
    assert streamed.innovations.tobytes() == whole.innovations.tobytes()
    assert streamed.events == whole.events
    assert json.dumps(streamed.init, sort_keys=True) == json.dumps(whole.init, sort_keys=True)  # NaN-safe
    if whole.wind is None:
        assert streamed.wind is None
    else:
        for name in ("speed", "direction_to", "scale", "sigma", "ready"):
            np.testing.assert_array_equal(getattr(streamed.wind, name), getattr(whole.wind, name), err_msg=name)


# ------------------------------------------------------------------------------ replay equals whole log


@pytest.mark.parametrize("name", [THOR, SWISS])
def test_streaming_replay_equals_the_whole_log_run_on_real_logs(data_dir: Path, name: str) -> None:
    log = prepare_thor(read_umn_thor(data_dir / name)) if name == THOR else read_log(data_dir / name)
    _assert_same_result(run_streaming(log, backend="numpy"), run_attitude_ekf(log, backend="numpy"))


@pytest.mark.parametrize("options", [
    {"cfg": AttitudeEKFConfig(variant="mekf"), "drop_gps": [(60.0, 80.0)]},
    {"cfg": AttitudeEKFConfig(preset="ref42")},
    {"cfg": AttitudeEKFConfig(yaw_bias="estimate", air_gravity=True), "t_start": 2.0, "t_end": 150.0},
], ids=["mekf-gps-drop", "ref42", "air-gravity-window"])
def test_streaming_replay_equals_the_whole_log_run_for_each_variant(options) -> None:
    log = thesis_log()
    cfg = options.pop("cfg")
    _assert_same_result(run_streaming(log, cfg, backend="numpy", **options),
                        run_attitude_ekf(log, cfg, backend="numpy", **options))


def test_streaming_replay_with_forced_modes_and_progress() -> None:
    calls = []
    streamed = run_streaming(turn_log(), force_modes=TURN_FORCE, backend="numpy",
                             progress=lambda done, total: calls.append((done, total)))
    _assert_same_result(streamed, run_attitude_ekf(turn_log(), force_modes=TURN_FORCE, backend="numpy"))
    assert calls == [(streamed.t.size, streamed.t.size)]  # 2,000 samples: only the final call


def test_calibration_offset_is_subtracted_from_every_reading() -> None:
    """A hard-iron offset added to every reading and given as the calibration changes nothing."""
    log = still_log()
    offset = np.array([0.05, -0.02, 0.03])
    shifted = dataclasses.replace(log, mag=dataclasses.replace(log.mag, field=log.mag.field + offset))
    plain = run_streaming(log, backend="numpy")
    corrected = run_streaming(shifted, calibration=Calibration(tuple(offset)), backend="numpy")
    np.testing.assert_allclose(corrected.q_wxyz[~np.isnan(plain.q_wxyz[:, 0])],
                               plain.q_wxyz[~np.isnan(plain.q_wxyz[:, 0])], atol=1e-9)
    uncorrected = run_streaming(shifted, backend="numpy")
    assert np.nanmax(np.abs(uncorrected.euler[:, 2] - plain.euler[:, 2])) > 1e-3


def test_calibration_declination_turns_the_initial_heading() -> None:
    log = still_log()
    east = run_streaming(log, calibration=Calibration(declination_deg=10.0), backend="numpy")
    plain = run_streaming(log, backend="numpy")
    assert east.init["euler0_deg"][2] - plain.init["euler0_deg"][2] == pytest.approx(10.0, abs=1e-9)


# -------------------------------------------------------------------------------- functional form


def _samples(n: int = 601, dt: float = 0.02, mag_every: int = 2):
    for k in range(n):
        yield StepSample(t=dt * k, gyro=[0.001, -0.002, 0.0005], accel=[0.3, -0.2, -G],
                         mag=[0.2, 0.05, 0.4] if k % mag_every == 0 else None)


def test_functional_step_matches_the_object_and_leaves_its_input_unchanged() -> None:
    state = init_state()
    ekf = AttitudeFilter(backend="numpy")
    for sample in _samples():
        before = state.buffer.copy()
        new_state, output = step(state, sample)
        np.testing.assert_array_equal(state.buffer, before)
        state = new_state
        np.testing.assert_array_equal(output.raw, ekf.update(sample).raw, err_msg=f"t = {sample.t}")
    np.testing.assert_array_equal(state.buffer, ekf.state.buffer)
    assert state.initialized and state.mode == Mode.GROUND
    assert output.attitude_valid and output.event is None
    # level ground attitude from the mean specific force (thesis eq. 4.4): roll atan2(-f_y, -f_z)
    assert output.euler[0] == pytest.approx(math.atan2(0.2, G), abs=1e-6)
    assert output.euler[1] == pytest.approx(math.atan2(0.3, math.hypot(0.2, G)), abs=1e-6)
    np.testing.assert_allclose(output.bias, [0.001, -0.002, 0.0005], atol=1e-9)


def test_step_output_during_mode_1_reports_no_attitude() -> None:
    state, output = step(init_state(), StepSample(0.0, [0.0, 0.0, 0.0], [0.0, 0.0, -G], [0.2, 0.0, 0.4]))
    assert output.mode == Mode.INIT and not output.attitude_valid
    assert np.isnan(output.q_wxyz).all() and np.isnan(output.sigma).all()
    assert state.steps == 1 and np.isfinite(state.q_wxyz).all()


def test_state_record_is_read_only_and_checked() -> None:
    state = init_state(AttitudeEKFConfig(variant="mekf"))
    assert state.covariance.shape == (6, 6) and state.wind_covariance.shape == (3, 3)
    with pytest.raises(ValueError, match="read-only"):
        state.buffer[0] = 2.0
    with pytest.raises(InvalidValueError, match=r"buffer: expected shape \(\d+,\), found \(3,\)"):
        FilterState(np.zeros(3))
    with pytest.raises(InvalidValueError, match="state: made for the mekf variant, config is additive"):
        step(state, StepSample(0.0, [0, 0, 0], [0, 0, -G]))


def test_object_records_mode_events_as_they_happen() -> None:
    ekf = AttitudeFilter(backend="numpy")
    events = [out.event for out in (ekf.update(s) for s in _samples()) if out.event is not None]
    assert [(e.from_mode, e.to_mode, e.reason) for e in events] == [(1, 2, "init_complete")]
    assert ekf.events == events


# ---------------------------------------------------------------------------------- bad input, step


def _initialized_filter() -> tuple[AttitudeFilter, float]:
    ekf = AttitudeFilter(backend="numpy")
    for sample in _samples():
        ekf.update(sample)
    return ekf, 600 * 0.02


def _assert_finite(ekf: AttitudeFilter) -> None:
    """The estimate, its covariance, the wind state and the mode-1 sums hold no NaN or inf."""
    state = ekf.state
    for name in ("x", "covariance", "wind", "wind_covariance", "last_gyro", "field_ned", "mean_gyro", "mean_acc"):
        assert np.isfinite(state.slot(name)).all(), name


def _still(t: float, **fields) -> StepSample:
    values = {"gyro": [0.001, -0.002, 0.0005], "accel": [0.3, -0.2, -G], "mag": [0.2, 0.05, 0.4], **fields}
    return StepSample(t=t, **values)


@pytest.mark.parametrize(("field", "value", "flag"), [
    ("gyro", [np.nan, 0.0, 0.0], StatusFlag.GYRO_INVALID),
    ("gyro", [0.0, np.inf, 0.0], StatusFlag.GYRO_INVALID),
    ("accel", [np.inf, 0.0, -G], StatusFlag.ACC_INVALID),
    ("accel", [0.0, 0.0, 0.0], StatusFlag.ACC_INVALID),
    ("mag", [np.nan, 0.0, 0.4], StatusFlag.MAG_INVALID),
    ("mag", [0.4, 0.1, 0.8], StatusFlag.MAG_DISTURBED),
])
def test_bad_sample_through_step_is_flagged_and_the_filter_keeps_running(field, value, flag) -> None:
    ekf, t = _initialized_filter()
    before = ekf.state.q_wxyz.copy()
    output = ekf.update(_still(t + 0.02, **{field: value}))
    assert output.flags & flag and output.attitude_valid
    skipped = {"mag": [1, 2], "accel": [3], "gyro": []}[field]  # the sensor rows that must be missing
    assert not np.isin(output.innovations["sensor"], skipped).any()
    _assert_finite(ekf)
    np.testing.assert_allclose(ekf.state.q_wxyz, before, atol=1e-3)
    after = ekf.update(_still(t + 0.04))
    assert not after.flags & flag and after.attitude_valid


@pytest.mark.parametrize("dt", [0.0, -0.5])
def test_non_increasing_time_through_step_is_skipped(dt) -> None:
    ekf, t = _initialized_filter()
    state = ekf.state
    output = ekf.update(_still(t + dt))
    assert output.flags == StatusFlag.TIME_NONMONOTONIC and output.submode == 0
    after, before = ekf.state.buffer, state.buffer
    changed = np.flatnonzero(~((after == before) | (np.isnan(after) & np.isnan(before))))
    assert changed.tolist() == [st.STEP]
    np.testing.assert_array_equal(output.q_wxyz, state.q_wxyz)


@pytest.mark.parametrize(("code", "speed", "flag"), [
    (GPS_STALE, 20.0, StatusFlag.GPS_STALE),
    (GPS_INVALID, 20.0, StatusFlag.GPS_INVALID),
    (GPS_VALID, 150.0, StatusFlag.GPS_INVALID),
    (GPS_VALID, np.nan, StatusFlag.GPS_INVALID),
])
def test_bad_gps_epoch_through_step_is_flagged_and_not_used(code, speed, flag) -> None:
    ekf = AttitudeFilter({"init_s": 1.0}, backend="numpy")
    for k in range(60):
        ekf.update(StepSample(0.02 * k, [0.0, 0.0, 0.0], [0.0, 0.0, -G], [0.2, 0.0, 0.4], force_mode=3 * (k > 55)))
    assert ekf.state.mode == Mode.AIR_GPS
    output = ekf.update(StepSample(1.22, [0.0, 0.0, 0.0], [0.0, 0.0, -G], gps_vel=[speed, 0.0, 0.0], gps_code=code,
                                   ias=20.0))
    assert output.flags & flag
    assert output.innovations.size == 0  # neither the course nor the wind update ran
    _assert_finite(ekf)


def test_numeric_fault_through_step_is_reverted() -> None:
    ekf, t = _initialized_filter()
    state = ekf.state
    output = ekf.update(_still(t + 0.02, gyro=[1e308, 1e308, 1e308]))
    assert output.flags & StatusFlag.NUMERIC_FAULT
    np.testing.assert_array_equal(ekf.state.q_wxyz, state.q_wxyz)
    np.testing.assert_array_equal(ekf.state.covariance, state.covariance)
    _assert_finite(ekf)
    assert ekf.update(_still(t + 0.04)).attitude_valid


def test_bad_log_through_streaming_equals_the_whole_log_run() -> None:
    """NaN and saturated gyro rows, a repeated time stamp and frozen GPS: both forms flag the same steps."""
    log = turn_log()
    t, gyro = writable(log.imu.t), writable(log.imu.gyro)
    gyro[700:760] = np.nan
    gyro[900, 0] = 50.0
    t[1200] = t[1199]
    lat, lon = writable(log.gps.lat_deg), writable(log.gps.lon_deg)
    lat[120:130], lon[120:130] = lat[119], lon[119]
    damaged = with_gps(with_imu(log, t=t, gyro=gyro), lat_deg=lat, lon_deg=lon)
    cfg = AttitudeEKFConfig(gyro_range=20.0)
    whole = run_attitude_ekf(damaged, cfg, force_modes=TURN_FORCE, backend="numpy")
    streamed = run_streaming(damaged, cfg, force_modes=TURN_FORCE, backend="numpy")
    _assert_same_result(streamed, whole)
    for flag in (StatusFlag.GYRO_INVALID, StatusFlag.SATURATED_GYRO, StatusFlag.TIME_NONMONOTONIC,
                 StatusFlag.GPS_STALE):
        assert np.any(streamed.flags & flag), flag.name
    assert np.isfinite(streamed.q_wxyz[streamed.mode != Mode.INIT]).all()


def test_cli_estimate_streaming_writes_the_whole_log_files(tmp_path: Path) -> None:
    log = generate_log(still(15.0, np.radians([2.0, -3.0, 30.0])), noise=QUIET_GPS, rng=np.random.default_rng(3))
    gyro = writable(log.imu.gyro)
    gyro[600:605] = np.nan
    path = save_flight_log(with_imu(log, gyro=gyro), tmp_path / "still.npz")
    runner = CliRunner()
    for name, extra in (("whole", []), ("streamed", ["--streaming"])):
        result = runner.invoke(app, ["estimate", str(path), "--backend", "numpy", "--no-figures", "--quiet",
                                     "--out", str(tmp_path / name), *extra])
        assert result.exit_code in (0, 1), result.output
    for name in ("attitude.csv", "innovations.csv", "wind.csv"):
        assert (tmp_path / "streamed" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
    # the noiseless still log's innovations hold constant stretches: their summary must not raise
    assert json.loads((tmp_path / "streamed" / "meta.json").read_text())["config"]["streaming"] is True
    assert json.loads((tmp_path / "whole" / "meta.json").read_text())["config"]["streaming"] is False


# ------------------------------------------------------------------------------------ config errors


@pytest.mark.parametrize(("config", "message"), [
    ({"sigma_gyro": -1.0}, "config.sigma_gyro: expected 0 < value, found -1.0"),
    ({"variant": "ukf"}, "config.variant: expected one of additive, mekf, found 'ukf'"),
    ({"sigma_gyr": 0.1}, "config: unknown key 'sigma_gyr'"),
    ("thesis", "config: expected an AttitudeEKFConfig or a mapping of its fields, found str"),
])
def test_config_errors_on_the_step_api_name_the_field(config, message) -> None:
    for build in (lambda: AttitudeFilter(config), lambda: init_state(config)):
        with pytest.raises(InvalidValueError) as caught:
            build()
        assert str(caught.value) == message


@pytest.mark.parametrize(("sample", "message"), [
    (StepSample(0.0, [0.0, 0.0], [0.0, 0.0, -G]), r"sample.gyro: expected shape \(3,\), found \(2,\)"),
    (StepSample(0.0, [0.0, 0.0, 0.0], "up"), "sample.accel: expected 3 numbers, found 'up'"),
    (StepSample("now", [0.0, 0.0, 0.0], [0.0, 0.0, -G]), "sample.t: expected a number, found 'now'"),
    (StepSample(0.0, [0, 0, 0], [0, 0, -G], gps_vel=[1, 0, 0], gps_code=7), "sample.gps_code: expected 1"),
    (StepSample(0.0, [0, 0, 0], [0, 0, -G], force_mode=1), "sample.force_mode: expected 0"),
    ((0.0, [0, 0, 0], [0, 0, -G]), "sample: expected a StepSample, found tuple"),
])
def test_malformed_sample_is_refused_naming_the_field(sample, message) -> None:
    with pytest.raises(InvalidValueError, match=message):
        AttitudeFilter(backend="numpy").update(sample)


@pytest.mark.parametrize(("options", "message"), [
    ({"hard_iron_offset": (0.0, 0.1)}, "hard_iron_offset: expected 3 finite numbers"),
    ({"hard_iron_offset": (0.0, np.nan, 0.0)}, "hard_iron_offset: expected 3 finite numbers"),
    ({"declination_deg": 200.0}, r"declination_deg: expected a number in \[-180, 180\] deg, found 200.0"),
])
def test_bad_calibration_is_refused(options, message) -> None:
    with pytest.raises(InvalidValueError, match=message):
        Calibration(**options)


def test_wrong_calibration_type_is_refused() -> None:
    with pytest.raises(InvalidValueError, match="calibration: expected a Calibration, found dict"):
        init_state(calibration={"declination_deg": 3.0})


# ------------------------------------------------------------------------------------ the step's jobs


def _buffer(cfg: AttitudeEKFConfig | None = None) -> tuple[np.ndarray, object]:
    par = filter_parameters(cfg or AttitudeEKFConfig())
    return st.new_state_buffer(estimate_yaw_bias=par.estimate_yaw_bias), par


def test_screen_sensors_holds_the_last_gyro_and_clips_at_the_range() -> None:
    s, par = _buffer(AttitudeEKFConfig(gyro_range=2.0))
    s[st.LAST_GYRO:st.LAST_GYRO + 3] = [0.1, 0.2, 0.3]
    s[st.HAVE_GYRO] = 1.0
    nan = np.full(3, np.nan)
    w, sigma_g, flags, gyro_ok, *_ = JOBS.screen_sensors(s, par, 1.0, 0.02, nan, np.array([0, 0, -G]), nan, False)
    assert w.tolist() == [0.1, 0.2, 0.3] and not gyro_ok and flags == StatusFlag.GYRO_INVALID and sigma_g == 0.1
    w, sigma_g, flags, *_ = JOBS.screen_sensors(s, par, 2.0, 0.02, nan, np.array([0, 0, -G]), nan, False)
    assert flags == StatusFlag.GYRO_INVALID | StatusFlag.DEGRADED  # invalid for 1 s
    w, sigma_g, flags, gyro_ok, *_ = JOBS.screen_sensors(s, par, 2.02, 0.02, np.array([3.0, -0.5, 0.0]),
                                                         np.array([0, 0, -G]), nan, False)
    assert w.tolist() == [1.96, -0.5, 0.0] and gyro_ok and flags == StatusFlag.SATURATED_GYRO and sigma_g == 0.5


def test_filter_airspeed_is_a_first_order_low_pass() -> None:
    s, par = _buffer()
    acc = np.array([0.0, 0.0, -G])
    JOBS.filter_airspeed(s, par, 0.0, 10.0, math.nan, acc, True)
    for _ in range(10):  # one time constant (0.2 s) of 20 m/s from 10 m/s: 10 + 10 (1 - e^-1)
        JOBS.filter_airspeed(s, par, 0.02, 20.0, math.nan, acc, True)
    assert s[st.IAS_F] == pytest.approx(10.0 + 10.0 * (1.0 - math.exp(-1.0)), rel=1e-12)
    assert JOBS.filter_airspeed(s, par, 0.02, 20.0, 1.0, np.array([4.0, 0.0, -G]), True)  # thrust and throttle
    assert not JOBS.filter_airspeed(s, par, 0.02, 20.0, 0.5, np.array([4.0, 0.0, -G]), True)


def test_initialise_averages_a_still_window() -> None:
    s, par = _buffer(AttitudeEKFConfig(init_s=1.0))
    event = np.full(4, np.nan)
    rng = np.random.default_rng(11)
    f_true, m_true, w_true = np.array([0.5, -0.3, -9.78]), np.array([0.21, -0.04, 0.43]), np.array([0.01, 0, 0.02])
    gyros, accs = [], []
    for k in range(52):
        w = w_true + 0.001 * rng.normal(size=3)
        f = f_true + 0.01 * rng.normal(size=3)
        s[st.STEP] = k
        if k == 0:
            s[st.T_FIRST] = 0.0
        JOBS.initialise(s, par, 0.02 * k, w, f, float(np.linalg.norm(f)), m_true, float(np.linalg.norm(m_true)),
                        True, True, True, False, 0, event)
        gyros.append(w)
        accs.append(f)
        if not np.isnan(event[0]):
            break
    assert event[1:].tolist() == [1, 2, 1]  # mode 1 -> 2, complete
    np.testing.assert_allclose(s[st.X + 4:st.X + 7], np.mean(gyros, axis=0), rtol=1e-12)
    mean_f = np.mean(accs, axis=0)
    euler = quaternion_to_euler(s[st.X:st.X + 4])
    assert euler[0] == pytest.approx(math.atan2(-mean_f[1], -mean_f[2]), abs=1e-12)
    assert euler[1] == pytest.approx(math.atan2(mean_f[0], math.hypot(mean_f[1], mean_f[2])), abs=1e-12)


def test_propagate_integrates_a_constant_rate() -> None:
    s, par = _buffer()
    s[st.MODE] = int(Mode.GROUND)
    s[st.P:st.P + 49] = np.eye(7).ravel() * 1e-4
    w = np.array([0.0, 0.0, 0.5])
    s[st.LAST_GYRO:st.LAST_GYRO + 3] = w
    for k in range(1, 101):
        JOBS.propagate(s, par, w, 0.01, par.sigma_gyro, k)
    q = s[st.X:st.X + 4]
    assert quaternion_to_euler(q)[2] == pytest.approx(0.5, abs=1e-6)  # 1 s at 0.5 rad/s
    covariance = s[st.P:st.P + 49].reshape(7, 7)
    np.testing.assert_array_equal(covariance, covariance.T)
    assert np.abs(covariance[:4, :4] @ q).max() < 1e-12  # projected onto the tangent of the unit sphere
    assert covariance[0:4, 0:4].trace() > 3e-4  # the projected 1e-4 I (trace 3e-4), grown by the gyro noise


@pytest.mark.parametrize(("mode", "gps", "t", "expected", "reason"), [
    (Mode.GROUND, None, 20.0, Mode.AIR_GPS, 3),        # take-off
    (Mode.AIR_GPS, None, 24.0, Mode.AIR_NO_GPS, 4),    # no GPS for more than gps_dwell_s = 3 s
    (Mode.AIR_GPS, 0.1, 40.0, Mode.LANDED, 6),         # valid epoch below land_speed after 12 s airborne
    (Mode.AIR_NO_GPS, 15.0, 30.0, Mode.AIR_GPS, 5),    # one valid epoch regains
])
def test_switch_mode_follows_the_thesis_mode_machine(mode, gps, t, expected, reason) -> None:
    s, par = _buffer()
    s[st.MODE] = int(mode)
    s[st.T_TAKEOFF] = 20.0
    s[st.T_LAST_GPS] = 20.5
    s[st.REJECT_MAG] = 19.0
    event = np.full(4, np.nan)
    code = GPS_VALID if gps is not None else 0
    new = JOBS.switch_mode(s, par, t, code, gps or 0.0, mode == Mode.GROUND, 0, event)
    assert new == expected and event.tolist() == [t, int(mode), int(expected), reason]
    assert math.isnan(s[st.REJECT_MAG])  # a switch resets the lockout timers


def test_wind_update_converges_to_the_wind_triangle() -> None:
    """Circling at 18 m/s airspeed in a 5 m/s wind toward east, pitot reading 10 % low: the filter finds all three."""
    s, par = _buffer()
    s[st.IAS_F] = 18.0 / 1.1
    wind = np.array([0.0, 5.0])
    innov = np.full((4, 15), np.nan)
    for k in range(600):
        heading = 0.05 * k
        ground = 18.0 * np.array([math.cos(heading), math.sin(heading)]) + wind
        JOBS.wind_predict(s, par, 0.25 * k)
        JOBS.wind_update(s, par, 0.25 * k, int(Mode.AIR_GPS), 1, np.array([*ground, 0.0]), innov, 0)
    assert s[st.XW] == pytest.approx(5.0, abs=0.05)
    assert s[st.XW + 1] == pytest.approx(math.pi / 2, abs=0.01)
    assert s[st.XW + 2] == pytest.approx(1.1, abs=0.005)
    assert s[st.WIND_READY] == 1.0 and innov[0, 1] == 6  # the WIND sensor row


def _air_state(roll_deg: float, yaw_deg: float) -> tuple[np.ndarray, object]:
    """Level and heading north in truth; the estimate off by the given roll and yaw."""
    from uavtrack.estimation.attitude.kernels import quaternion_of_euler

    s, par = _buffer()
    s[st.MODE] = int(Mode.GROUND)
    s[st.X:st.X + 4] = quaternion_of_euler(roll_deg * DEG, 0.0, yaw_deg * DEG)
    s[st.P:st.P + 49] = (np.eye(7) * 1e-3).ravel()
    s[st.H_N:st.H_N + 3] = [0.44, 0.0, 0.9] / np.linalg.norm([0.44, 0.0, 0.9])
    return s, par


def test_gravity_update_pulls_the_roll_toward_the_measured_vertical() -> None:
    s, par = _air_state(3.0, 0.0)
    innov = np.full((4, 15), np.nan)
    flags, row = JOBS.gravity_update(s, par, 1.0, int(Mode.GROUND), 0, np.zeros(3), np.array([0, 0, -G]), G, innov, 0)
    assert flags == 0 and row == 1 and innov[0, 13] == 1.0
    assert abs(quaternion_to_euler(s[st.X:st.X + 4])[0]) < 3.0 * DEG * 0.5


def test_magnetometer_update_pulls_the_heading_toward_the_field() -> None:
    from uavtrack.estimation.attitude.kernels import h_yaw

    s, par = _air_state(0.0, 3.0)
    _, H = h_yaw(s[st.X:st.X + 4])
    prior = H @ s[st.P:st.P + 49].reshape(7, 7)[:4, :4] @ H
    r = (par.sigma_mag_ground / 0.44 * np.linalg.norm([0.44, 0.0, 0.9])) ** 2
    prior_fraction = r / (prior + r)
    innov = np.full((4, 15), np.nan)
    field = np.array([0.44, 0.0, 0.9])
    flags, row = JOBS.magnetometer_update(s, par, 1.0, int(Mode.GROUND), 0, field, float(np.linalg.norm(field)),
                                          innov, 0)
    assert flags == 0 and row == 1 and innov[0, 1] == 2  # ground: the heading form
    # a scalar Kalman update of the yaw: the error shrinks by R / (H P Hᵀ + R), H P Hᵀ from the prior
    assert quaternion_to_euler(s[st.X:st.X + 4])[2] == pytest.approx(3.0 * DEG * prior_fraction, rel=0.02)


def test_course_update_below_the_minimum_speed_is_skipped() -> None:
    s, par = _air_state(0.0, 3.0)
    innov = np.full((4, 15), np.nan)
    flags, row, submode = JOBS.course_update(s, par, 1.0, int(Mode.AIR_GPS), 2, 1.0, 0.5, math.nan, innov, 0)
    assert flags == StatusFlag.GPS_LOW_SPEED and row == 0 and submode == 2
    flags, row, submode = JOBS.course_update(s, par, 1.0, int(Mode.AIR_GPS), 2, 15.0, 0.0, math.nan, innov, 0)
    assert flags == 0 and row == 1 and submode == 1
    assert abs(quaternion_to_euler(s[st.X:st.X + 4])[2]) < 3.0 * DEG


def test_numba_step_equals_numpy_step_on_a_short_log() -> None:
    pytest.importorskip("numba")
    log = generate_log(still(12.0), noise=SensorNoise(), rng=np.random.default_rng(5))
    fast, plain = AttitudeFilter(backend="numba"), AttitudeFilter(backend="numpy")
    for k in range(log.imu.t.size):
        sample = StepSample(float(log.imu.t[k]), log.imu.gyro[k], log.imu.accel[k],
                            log.mag.field[k // 2] if k % 2 == 0 and k // 2 < log.mag.t.size else None)
        np.testing.assert_allclose(fast.update(sample).raw, plain.update(sample).raw, rtol=1e-12, atol=1e-15)
    assert fast.state.initialized


@pytest.mark.parametrize("backend", ["numpy"] + (["numba"] if available_backends()["numba"] is None else []))
def test_update_raw_gives_the_output_vector_of_update(backend) -> None:
    """The flight loop's entry: the same step, the vector in the filter's own buffer, the events kept."""
    log = still_log()
    samples = prepare_samples(log)
    objects, raw_entry = AttitudeFilter(backend=backend), AttitudeFilter(backend=backend)
    first = None
    for k in range(700):  # mode 1 ends at 10 s (500 samples)
        arguments = (float(samples.t[k]), np.array(samples.gyro[k]), np.array(samples.accel[k]),
                     np.array(samples.mag[k]), bool(samples.mag_new[k]), float(samples.ias[k]),
                     float(samples.throttle[k]), float(samples.sideslip[k]), int(samples.gps_code[k]),
                     np.array(samples.gps_vel[k]), 0)
        expected = objects.update_arrays(*arguments).raw
        raw = raw_entry.update_raw(*arguments)
        first = raw if first is None else first
        np.testing.assert_array_equal(raw, expected)
    assert raw is first  # one buffer, overwritten
    assert raw_entry.events == objects.events and [e.reason for e in objects.events] == ["init_complete"]
