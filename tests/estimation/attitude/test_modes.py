"""Mode switching of the multi-mode attitude EKF (thesis Section 4.2) on kinematic flights.

The expected switch times are derived here from the log and the rules of thesis Sections 4.2-4.3 (the first IMU step
at which the condition holds), never taken from the filter's output: the init window of ``init_s``, the
take-off condition f_x > ``takeoff_fx`` with throttle > ``takeoff_throttle`` in mode 2, the GPS dwell of
``gps_dwell_s``, the regain at the first valid epoch, and the landing at a valid epoch with a ground speed
below ``land_speed`` more than ``land_min_flight_s`` after take-off. Also: the ``force_modes`` replay, the
degraded and restarted initializations, the ref. [42] preset, and the NumPy/numba agreement.
"""

from __future__ import annotations

import numpy as np
import pytest
from flights import (
    BIAS_B,
    euler_error,
    index_at,
    mode1_angles,
    rows,
    run,
    still_log,
    thesis_log,
    thesis_run,
    with_imu,
    writable,
)

from uavtrack.conventions import DEG
from uavtrack.estimation.attitude import (
    AttitudeEKFConfig,
    AttitudeResult,
    Mode,
    Sensor,
    StatusFlag,
    run_attitude_ekf,
    run_ref42,
)
from uavtrack.estimation.logs.types import FlightLog
from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log, still, thesis_flight

CFG = AttitudeEKFConfig()


def _switches(result: AttitudeResult) -> list[tuple[int, int, str]]:
    return [(e.from_mode, e.to_mode, e.reason) for e in result.events]


def _event(result: AttitudeResult, reason: str):
    found = [e for e in result.events if e.reason == reason]
    assert len(found) == 1, f"expected one {reason!r} switch, found {result.events}"
    return found[0]


def _takeoff_condition(log: FlightLog, t: np.ndarray) -> np.ndarray:
    """The take-off condition (thesis Section 4.2) per IMU step of ``t``: f_x > 0.32 g and throttle > 0.8."""
    index = np.searchsorted(log.imu.t, t)
    assert log.throttle is not None
    throttle = np.interp(t, log.throttle.t, log.throttle.value)
    return (log.imu.accel[index, 0] > CFG.takeoff_fx) & (throttle > CFG.takeoff_throttle)


# --------------------------------------------------------------------------------------- full timeline


def test_thesis_flight_timeline():
    """1→2 after init_s, 2→3 in the take-off roll at the first f_x/throttle step, 3→5 at the first slow epoch."""
    log, result = thesis_log(), thesis_run()
    assert _switches(result) == [(1, 2, "init_complete"), (2, 3, "takeoff"), (3, 5, "landing")]
    init, takeoff, landing = result.events

    expected_init = result.t[index_at(result, result.t[0] + CFG.init_s - 1e-9)]
    assert init.t == expected_init
    assert result.init["degraded"] is False

    condition = _takeoff_condition(log, result.t) & (result.t > init.t)
    expected_takeoff = result.t[np.argmax(condition)]
    assert log.events["roll_start"] <= takeoff.t < log.events["liftoff"], takeoff
    assert takeoff.t == expected_takeoff

    gps = log.gps
    ground_speed = np.hypot(gps.vel_ned[:, 0], gps.vel_ned[:, 1])
    epoch_step = result.t[np.minimum(np.searchsorted(result.t, gps.t), result.t.size - 1)]
    slow = (epoch_step - takeoff.t > CFG.land_min_flight_s) & (ground_speed < CFG.land_speed)
    expected_landing = epoch_step[np.argmax(slow)]
    assert landing.t == expected_landing
    assert landing.t > log.events["touchdown"]
    truth = log.truth
    assert truth is not None
    true_speed = np.hypot(*truth.vel_ned[np.searchsorted(truth.t, landing.t), :2])
    assert true_speed < 0.5, f"landing switch at {landing.t} s with a true ground speed of {true_speed:.2f} m/s"

    # the reported mode follows the events
    assert np.all(result.mode[result.t < init.t] == Mode.INIT)
    assert np.all(result.mode[(result.t >= init.t) & (result.t < takeoff.t)] == Mode.GROUND)
    assert np.all(result.mode[(result.t >= takeoff.t) & (result.t < landing.t)] == Mode.AIR_GPS)
    assert np.all(result.mode[result.t >= landing.t] == Mode.LANDED)


def test_gps_loss_and_regain():
    """drop_gps: 3→4 once gps_dwell_s has passed since the last epoch, 4→3 at the first epoch after the gap."""
    log, t0, t1 = thesis_log(), 35.1, 45.1
    result = run(log, t_end=60.0, drop_gps=[(t0, t1)])
    assert _switches(result) == [
        (1, 2, "init_complete"), (2, 3, "takeoff"), (3, 4, "gps_lost"), (4, 3, "gps_regained"),
    ]
    lost, regained = result.events[2], result.events[3]

    epochs = log.gps.t
    last_step = result.t[index_at(result, epochs[epochs < t0][-1])]
    expected_lost = result.t[np.argmax(result.t - last_step > CFG.gps_dwell_s)]
    expected_regain = result.t[index_at(result, epochs[epochs > t1][0])]
    assert lost.t == expected_lost
    assert regained.t == expected_regain

    inn = result.innovations
    gap = (inn["t_s"] > last_step) & (inn["t_s"] < regained.t)
    assert not np.any(np.isin(inn["sensor"][gap], [Sensor.COURSE, Sensor.WIND])), "course or wind used in the gap"
    in_mode4 = (inn["t_s"] >= lost.t) & (inn["t_s"] < regained.t)
    steps4 = np.count_nonzero((result.t >= lost.t) & (result.t < regained.t))
    assert np.all(inn["mode"][in_mode4] == Mode.AIR_NO_GPS)
    assert np.count_nonzero(inn["sensor"][in_mode4] == Sensor.AIRSPEED_GRAVITY) == steps4
    assert np.count_nonzero(inn["sensor"][in_mode4] == Sensor.MAG_VECTOR) == steps4
    assert rows(result, Sensor.AIRSPEED_GRAVITY, (Mode.AIR_GPS,)).size == 0
    assert np.count_nonzero(inn["recovery"][in_mode4]) == 0, "a lockout recovery fired in mode 4 without rejections"

    # σ of yaw grows without GPS (no course update) and exceeds the σ of the same flight with GPS
    sigma = result.sigma[:, 2]
    i0, i1 = index_at(result, last_step), index_at(result, regained.t)
    assert np.all(np.diff(sigma[i0:i1]) > 0.0), "yaw sigma does not grow in the GPS gap"
    with_gps = thesis_run().sigma[:, 2]
    assert sigma[i1 - 1] > 1.01 * with_gps[i1 - 1], (sigma[i1 - 1] / DEG, with_gps[i1 - 1] / DEG)
    # the attitude stays good through the gap
    error = euler_error(result, log)[i0:i1 + 50]
    assert np.max(np.abs(error)) < 2.0 * DEG, np.max(np.abs(error), axis=0) / DEG


# ---------------------------------------------------------------------------------------- force_modes


def test_force_modes_replays_a_schedule():
    """The reported mode equals the forced one from each scheduled time on, with a 'forced' event."""
    schedule = [(11.0, 2), (12.0, 3), (14.0, 4), (16.0, 3), (18.0, 5)]
    result = run(thesis_log(), t_end=30.0, force_modes=schedule)
    for (t_a, mode), t_b in zip(schedule, [*[t for t, _ in schedule[1:]], np.inf], strict=True):
        segment = (result.t >= t_a) & (result.t < t_b)
        assert np.all(result.mode[segment] == mode), (t_a, mode, np.unique(result.mode[segment]))
    forced = [(e.t, e.to_mode) for e in result.events if e.reason == "forced"]
    expected = [(result.t[index_at(result, t)], m) for t, m in schedule[1:]]
    assert forced == expected
    assert _switches(result)[0] == (1, 2, "init_complete")


def test_takeoff_requires_mode_2():
    """A take-off acceleration at full throttle in mode 4 (GPS absent) does not count as a take-off."""
    log = thesis_log()
    result = run(log, t_end=40.0, force_modes=[(12.0, 4), (19.0, 0)], drop_gps=[(0.0, 30.0)])
    after_release = result.t >= 19.0
    assert np.any(_takeoff_condition(log, result.t) & after_release), "the take-off condition never held"
    assert "takeoff" not in [e.reason for e in result.events]
    assert _switches(result) == [(1, 2, "init_complete"), (2, 4, "forced"), (4, 3, "gps_regained")]
    regain = result.events[-1]
    assert regain.t == result.t[index_at(result, log.gps.t[log.gps.t > 30.0][0])]


def test_mode_5_is_final():
    """Once landed, neither the take-off condition nor the flight that follows leaves mode 5."""
    log = thesis_log()
    result = run(log, t_end=60.0, force_modes=[(12.0, 5), (13.0, 0)])
    assert np.any(_takeoff_condition(log, result.t) & (result.t > 13.0))
    assert _switches(result) == [(1, 2, "init_complete"), (2, 5, "forced")]
    assert np.all(result.mode[result.t >= 12.0] == Mode.LANDED)


# ------------------------------------------------------------------------------------- initialization


@pytest.mark.parametrize("start", ["short_still", "t_start"])
def test_degraded_init_when_takeoff_fires_in_mode_1(start):
    """Take-off during the init window: INIT_DEGRADED, straight to mode 3, prior bias, yaw bias estimated."""
    if start == "short_still":
        log = generate_log(thesis_flight(still_s=5.0), noise=SensorNoise(), rng=np.random.default_rng(2))
        result = run(log, t_end=30.0)
    else:
        log = thesis_log()
        result = run(log, t_start=15.0, t_end=35.0)
    condition = _takeoff_condition(log, result.t)
    expected = result.t[np.argmax(condition)]
    assert expected - result.t[0] < CFG.init_s
    assert _switches(result) == [(1, 3, "init_degraded")]
    event = result.events[0]
    assert event.t == expected
    k = index_at(result, event.t)
    assert result.flags[k] & StatusFlag.INIT_DEGRADED
    assert np.count_nonzero(result.flags & StatusFlag.INIT_DEGRADED) == 1
    assert result.init["degraded"] is True
    assert np.all(result.mode[k:] == Mode.AIR_GPS)
    np.testing.assert_array_equal(result.bias[k], CFG.gyro_bias_prior)
    assert np.all(result.sigma[k:, 5] > 0.0), "the yaw-rate bias is not estimated after a degraded init"
    assert np.all(np.isfinite(result.euler[k:]))


def test_init_timeout_gives_degraded_init():
    """A start that is never still: after init_timeout_s the quietest window initializes, flagged degraded."""
    prior = (0.001, -0.002, 0.003)
    cfg = AttitudeEKFConfig(init_timeout_s=5.0, gyro_bias_prior=prior)
    noise = SensorNoise(sigma_gyro=0.05, sigma_gps_pos=0.5)  # 2.5 x the stillness limit
    log = generate_log(still(20.0, (4.0 * DEG, 6.0 * DEG, -50.0 * DEG)), noise=noise, rng=np.random.default_rng(3))
    result = run(log, cfg)
    assert _switches(result) == [(1, 2, "init_degraded")]
    event = result.events[0]
    assert event.t == result.t[index_at(result, result.t[0] + cfg.init_timeout_s - 1e-9)]
    k = index_at(result, event.t)
    assert result.flags[k] & StatusFlag.INIT_DEGRADED
    assert np.any(result.flags[:k] & StatusFlag.INIT_RESTART)
    assert result.init["degraded"] is True
    np.testing.assert_allclose(result.bias[k], prior, rtol=0, atol=1e-15)
    assert np.all(result.sigma[k:, 5] > 0.0)
    # the quietest window (a short one: the window restarts every 0.5 s) still gives the attitude
    np.testing.assert_allclose(result.init["euler0_deg"], [4.0, 6.0, -50.0], rtol=0, atol=1.0)
    error = euler_error(result, log)[k:]
    assert np.max(np.abs(error)) < 2.0 * DEG, np.max(np.abs(error), axis=0) / DEG


def test_init_restart_after_a_disturbance():
    """A 0.1 rad/s gyro disturbance for 0.5 s restarts the window: INIT_RESTART, init ends init_s after it."""
    log = still_log()
    t_a, t_b = 3.0, 3.5
    gyro = writable(log.imu.gyro)
    disturbed = (log.imu.t >= t_a) & (log.imu.t < t_b)
    gyro[disturbed, 0] += 0.1
    result = run(with_imu(log, gyro=gyro))

    restarts = result.t[(result.flags & StatusFlag.INIT_RESTART) > 0]
    assert restarts.size >= 1
    assert restarts.min() >= t_a and restarts.max() <= t_b + 0.5 + 0.05, restarts
    start = result.init["window_start_s"]
    assert start >= t_b, f"the final window starts at {start} s, inside the disturbance"
    assert _switches(result) == [(1, 2, "init_complete")]
    assert result.events[0].t == result.t[index_at(result, start + CFG.init_s - 1e-9)]
    assert result.events[0].t - result.t[0] > CFG.init_s + t_b - 0.1

    window = (log.imu.t >= start) & (log.imu.t <= result.events[0].t)
    offline = mode1_angles(log.imu.accel[window].mean(0), log.mag.field[window].mean(0))
    np.testing.assert_allclose(np.radians(result.init["euler0_deg"]), offline, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.init["bias0"], gyro[window].mean(0), rtol=0, atol=1e-12)


# -------------------------------------------------------------------------------------------- ref. [42]


def test_ref42_runs_in_mode_4_and_estimates_yaw_bias():
    """run_ref42: one mode (4) from the end of init to the end of the log, acc + mag only, b_r estimated."""
    result = run_ref42(thesis_log(), t_end=60.0, backend="numpy")
    assert _switches(result) == [(1, 4, "init_complete")]
    k = index_at(result, result.events[0].t)
    assert np.all(result.mode[k:] == Mode.AIR_NO_GPS)
    assert np.all(result.mode[:k] == Mode.INIT)
    sensors = set(np.unique(result.innovations["sensor"]).astype(int))
    assert sensors == {Sensor.MAG_VECTOR, Sensor.AIRSPEED_GRAVITY}
    assert result.wind is None
    assert np.all(result.sigma[k:, 5] > 0.0)
    assert result.sigma[-1, 5] < 0.5 * result.sigma[k + 1, 5], "b_r is not being estimated"
    assert result.bias[-1, 2] != result.bias[k, 2]
    assert abs(result.bias[-1, 2] - BIAS_B[2]) < 0.003


# ---------------------------------------------------------------------------------------------- numba


def test_numba_backend_matches_numpy():
    """The compiled loop gives the NumPy loop's angles (within 1e-9 rad), modes and flags on the thesis flight."""
    pytest.importorskip("numba")
    log = thesis_log()
    compiled = run_attitude_ekf(log, CFG, backend="numba")
    reference = thesis_run()
    assert compiled.backend == "numba" and reference.backend == "numpy"
    np.testing.assert_array_equal(np.isnan(compiled.euler), np.isnan(reference.euler))
    ok = ~np.isnan(reference.euler)
    np.testing.assert_allclose(compiled.euler[ok], reference.euler[ok], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(compiled.mode, reference.mode)
    np.testing.assert_array_equal(compiled.submode, reference.submode)
    np.testing.assert_array_equal(compiled.flags, reference.flags)
    assert compiled.events == reference.events

