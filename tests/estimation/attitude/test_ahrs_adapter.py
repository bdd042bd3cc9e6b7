"""The ``ahrs`` EKF adapter (docs/theory/attitude-filters.md) on a synthetic still-then-yaw log with exact sensors."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from uavtrack.conventions import DEG, STANDARD_GRAVITY, euler_to_quaternion, rotation_body_to_ned, wrap_angle
from uavtrack.errors import InvalidValueError, MissingDependencyError, UavtrackError
from uavtrack.estimation.attitude.ahrs_adapter import (
    AHRS_GRID,
    AhrsMissingError,
    ahrs_missing_reason,
    run_ahrs_ekf,
)
from uavtrack.estimation.attitude.loop import INNOVATION_COLUMNS
from uavtrack.estimation.attitude.result import AttitudeResult, innovation_array
from uavtrack.estimation.attitude.runner import run_attitude_ekf
from uavtrack.estimation.logs.types import FlightLog, GpsStream, ImuStream, MagStream

DT = 0.02
STILL_S = 12.0
DURATION_S = 30.0
YAW_RATE = 10.0 * DEG
PHI0, THETA0, PSI0 = 3.0 * DEG, 5.0 * DEG, 30.0 * DEG
BIAS = np.array([0.010, -0.005, 0.008])
FIELD_NED = 0.54 * np.array([np.cos(72.0 * DEG), 0.0, np.sin(72.0 * DEG)])
T_END = 10.0
TUNED = (0.005, 0.5, 0.1)


@pytest.fixture
def ahrs_package():
    return pytest.importorskip("ahrs")


def _truth(t: np.ndarray) -> np.ndarray:
    """True ZYX Euler angles: still, then yaw at a constant rate with roll and pitch held."""
    psi = PSI0 + YAW_RATE * np.clip(t - STILL_S, 0.0, None)
    return np.stack([np.full_like(t, PHI0), np.full_like(t, THETA0), psi], axis=-1)


def _log(t: np.ndarray | None = None, *, mag_every: int = 1) -> FlightLog:
    """Exact sensors from the known attitude: rates of the ZYX kinematics plus a gyro bias, f = R_bn (0, 0, −g)."""
    if t is None:
        t = np.arange(int(round(DURATION_S / DT)) + 1) * DT
    euler = _truth(t)
    psi_dot = np.where(t > STILL_S, YAW_RATE, 0.0)
    phi, theta = euler[:, 0], euler[:, 1]
    rates = np.stack([-np.sin(theta) * psi_dot, np.sin(phi) * np.cos(theta) * psi_dot,
                      np.cos(phi) * np.cos(theta) * psi_dot], axis=-1)
    R_bn = np.swapaxes(rotation_body_to_ned(euler_to_quaternion(*euler.T)), -1, -2)
    accel = R_bn @ np.array([0.0, 0.0, -STANDARD_GRAVITY])
    mag = R_bn @ FIELD_NED
    empty = np.zeros(0)
    return FlightLog(
        imu=ImuStream(t, rates + BIAS, accel),
        mag=MagStream(t[::mag_every], mag[::mag_every]),
        gps=GpsStream(empty, empty, empty, empty, np.zeros((0, 3))),
    )


def _reference(
    log: FlightLog,
    t_end: float = T_END,
    euler0_deg: tuple[float, float, float] = (PHI0 / DEG, THETA0 / DEG, PSI0 / DEG),
) -> AttitudeResult:
    """A stand-in for our run: only ``t`` and the mode-1 report (exact values) are used by the adapter."""
    t = log.imu.t
    n = t.size
    nan = np.full((n, 4), np.nan)
    zeros = np.zeros(n, dtype=np.int64)
    return AttitudeResult(
        label="uavtrack", t=t, q_wxyz=nan, euler=nan[:, :3], bias=nan[:, :3], sigma=np.full((n, 6), np.nan),
        mode=zeros, submode=zeros, flags=zeros, wind=None, events=(),
        innovations=innovation_array(np.zeros((0, len(INNOVATION_COLUMNS)))),
        init={"t_end_s": t_end, "euler0_deg": list(euler0_deg), "bias0": list(BIAS),
              "field_ned": list(FIELD_NED / np.linalg.norm(FIELD_NED))},
    )


def _errors_deg(result: AttitudeResult) -> np.ndarray:
    return np.degrees(np.abs(wrap_angle(result.euler - _truth(result.t))))


@pytest.mark.usefixtures("ahrs_package")
def test_follows_true_attitude_with_regular_steps():
    log = _log()
    result = run_ahrs_ekf(log, _reference(log), noises=TUNED)
    start = int(np.searchsorted(log.imu.t, T_END))
    assert result.config == {"noises": list(TUNED), "raw_gyro": False, "method": "batch", "dropped_samples": 0}
    assert np.isnan(result.q_wxyz[:start]).all() and np.isnan(result.bias[:start]).all()
    assert np.isfinite(result.q_wxyz[start:]).all()
    np.testing.assert_allclose(result.bias[start:], np.broadcast_to(BIAS, (log.imu.t.size - start, 3)))
    assert float(_errors_deg(result)[start:].max()) < 2.0
    assert result.label == "ahrs" and result.backend == "ahrs" and result.init == {"t_end_s": log.imu.t[start]}
    assert (result.mode == 0).all() and (result.submode == 0).all() and (result.flags == 0).all()
    assert np.isnan(result.sigma).all() and result.wind is None and result.events == ()
    assert result.innovations.size == 0
    assert result.innovations.dtype == innovation_array(np.zeros((0, len(INNOVATION_COLUMNS)))).dtype


@pytest.mark.usefixtures("ahrs_package")
def test_default_noises_and_raw_gyro():
    log = _log()
    result = run_ahrs_ekf(log, _reference(log), raw_gyro=True, label="ahrs raw")
    start = int(np.searchsorted(log.imu.t, T_END))
    assert result.label == "ahrs raw" and result.config["noises"] is None and result.config["raw_gyro"] is True
    np.testing.assert_array_equal(result.bias[start:], 0.0)
    # exact acc/mag keep the attitude close even with the 0.01 rad/s bias left in and the ahrs defaults
    assert float(_errors_deg(result)[start:].max()) < 5.0


@pytest.mark.usefixtures("ahrs_package")
def test_follows_true_attitude_after_our_mode_1():
    log = _log()
    ours = run_attitude_ekf(log, backend="numpy")
    assert np.isfinite(ours.init["t_end_s"])
    result = run_ahrs_ekf(log, ours, noises=TUNED)
    start = int(np.searchsorted(log.imu.t, ours.init["t_end_s"]))
    assert result.init["t_end_s"] == pytest.approx(ours.init["t_end_s"])
    np.testing.assert_allclose(result.euler[start], ours.euler[start], atol=1e-9)
    assert float(_errors_deg(result)[start:].max()) < 3.0


@pytest.mark.usefixtures("ahrs_package")
def test_irregular_steps_use_update_with_their_own_dt():
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.005, 0.018, size=3000))
    t = t[t <= DURATION_S]
    log = _log(t)
    result = run_ahrs_ekf(log, _reference(log), noises=TUNED)
    start = int(np.searchsorted(t, T_END))
    assert result.config["method"] == "update"
    assert float(_errors_deg(result)[start:].max()) < 2.0


@pytest.mark.usefixtures("ahrs_package")
def test_held_magnetometer_at_a_lower_rate():
    log = _log(mag_every=5)
    result = run_ahrs_ekf(log, _reference(log), noises=TUNED)
    start = int(np.searchsorted(log.imu.t, T_END))
    assert result.config["dropped_samples"] == 0 and result.config["method"] == "batch"
    assert float(_errors_deg(result)[start:].max()) < 2.0


@pytest.mark.usefixtures("ahrs_package")
def test_specific_force_sign_matters():
    """ahrs models +gravity: fed +f (the log's accelerometer negated) the estimate turns upside down.

    Both runs start 10° off in roll and 5° in pitch, with the ahrs default noises: −f converges to the
    truth, +f settles near 160° of roll (162° was measured on Thor's ground roll).
    """
    log = _log()
    flipped = FlightLog(imu=ImuStream(log.imu.t, log.imu.gyro, -log.imu.accel), mag=log.mag, gps=log.gps)
    reference = _reference(log, euler0_deg=(PHI0 / DEG + 10.0, THETA0 / DEG + 5.0, PSI0 / DEG))
    good = run_ahrs_ekf(log, reference)
    bad = run_ahrs_ekf(flipped, reference)
    late = log.imu.t >= 20.0
    assert float(_errors_deg(good)[late].max()) < 1.0
    assert float(np.degrees(np.abs(bad.euler[late, 0])).min()) > 150.0


@pytest.mark.usefixtures("ahrs_package")
def test_zero_and_non_finite_samples_are_dropped():
    log = _log()
    gyro, accel, mag = log.imu.gyro.copy(), log.imu.accel.copy(), log.mag.field.copy()
    t = log.imu.t
    bad = {int(np.searchsorted(t, s)): kind for s, kind in [
        (14.0, "acc0"), (15.0, "accnan"), (16.0, "mag0"), (17.0, "magnan"), (18.0, "gyronan"), (19.0, "accinf"),
    ]}
    for i, kind in bad.items():
        if kind == "acc0":
            accel[i] = 0.0
        elif kind == "accnan":
            accel[i, 1] = np.nan
        elif kind == "mag0":
            mag[i] = 0.0
        elif kind == "magnan":
            mag[i, 2] = np.nan
        elif kind == "gyronan":
            gyro[i, 0] = np.nan
        else:
            accel[i, 2] = np.inf
    accel[0] = 0.0  # like Thor's all-zero first sample, before the start
    damaged = FlightLog(imu=ImuStream(t, gyro, accel), mag=MagStream(t, mag), gps=log.gps)
    result = run_ahrs_ekf(damaged, _reference(damaged), noises=TUNED)
    start = int(np.searchsorted(t, T_END))
    assert result.config["dropped_samples"] == len(bad)
    assert result.config["method"] == "update"  # a dropped step doubles one dt
    dropped = np.zeros(t.size, dtype=bool)
    dropped[list(bad)] = True
    assert np.isnan(result.q_wxyz[dropped]).all()
    assert np.isfinite(result.q_wxyz[start:][~dropped[start:]]).all()
    assert float(np.nanmax(_errors_deg(result)[start:])) < 2.0


@pytest.mark.usefixtures("ahrs_package")
def test_reference_without_a_completed_mode_1_is_rejected():
    log = _log()
    reference = _reference(log, t_end=float("nan"))
    with pytest.raises(InvalidValueError, match="t_end_s"):
        run_ahrs_ekf(log, reference)
    with pytest.raises(InvalidValueError, match="noises"):
        run_ahrs_ekf(log, _reference(log), noises=(0.1, -1.0, 0.1))


def test_missing_package_raises_with_the_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "ahrs", None)  # makes ``import ahrs`` raise ImportError
    monkeypatch.setitem(sys.modules, "ahrs.filters", None)
    log = _log()
    with pytest.raises(ImportError, match=r"pip install 'uavtrack\[compare\]'") as caught:
        run_ahrs_ekf(log, _reference(log))
    assert isinstance(caught.value, AhrsMissingError)
    assert isinstance(caught.value, MissingDependencyError) and isinstance(caught.value, UavtrackError)
    with pytest.raises(MissingDependencyError, match=r"pip install 'uavtrack\[compare\]'"):
        run_ahrs_ekf(log, _reference(log))
    reason = ahrs_missing_reason()
    assert reason is not None and "uavtrack[compare]" in reason


def test_grid_of_section_7_2():
    assert len(AHRS_GRID) == 18 and len(set(AHRS_GRID)) == 18
    assert {g for g, _, _ in AHRS_GRID} == {0.005, 0.02}
    assert {a for _, a, _ in AHRS_GRID} == {0.05, 0.2, 0.5}
    assert {m for _, _, m in AHRS_GRID} == {0.03, 0.1, 0.3}
    assert (0.005, 0.5, 0.1) in AHRS_GRID
