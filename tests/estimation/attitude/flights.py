"""Shared synthetic flights and helpers of the attitude-EKF behaviour tests (docs/theory/attitude-filters.md).

The logs come from the kinematic generator (:mod:`uavtrack.sim.logs.kinematic_flight`), so the truth is exact.
Expensive logs and runs are cached per process (every array of a log and of a result is read-only), so
the test modules can share them. Every run uses the NumPy backend.
"""

from __future__ import annotations

import dataclasses
import math
from functools import cache
from typing import Any

import numpy as np

from uavtrack.conventions import DEG, quaternion_to_euler, wrap_angle
from uavtrack.estimation.attitude import AttitudeEKFConfig, AttitudeResult, Sensor, run_attitude_ekf
from uavtrack.estimation.logs.types import FlightLog, GpsStream, ImuStream, MagStream
from uavtrack.sim.logs.kinematic_flight import SensorNoise, coordinated_turn, generate_log, still, thesis_flight

G0 = 9.80665
BIAS_B = (0.010, 0.008, 0.011)
"""The thesis' case-B gyro bias (thesis Section 4.4.1), rad/s."""

QUIET_GPS = SensorNoise(0.0, 0.0, 0.0, 0.0, 0.01, 0.0)
"""Noiseless sensors except a 1 cm GPS position jitter, so that a standing receiver is not judged frozen."""

THESIS_SEED = 20240517


def run(log: FlightLog, cfg: AttitudeEKFConfig | None = None, **options: Any) -> AttitudeResult:
    """``run_attitude_ekf`` with the NumPy backend."""
    return run_attitude_ekf(log, cfg or AttitudeEKFConfig(), backend="numpy", **options)


# ----------------------------------------------------------------------------------------- shared logs


@cache
def thesis_log() -> FlightLog:
    """The thesis flight (Section 4.5) with the default sensor noise and the case-B gyro bias (N/B/NW)."""
    return generate_log(
        thesis_flight(), noise=SensorNoise(), gyro_bias=BIAS_B, rng=np.random.default_rng(THESIS_SEED)
    )


@cache
def thesis_run() -> AttitudeResult:
    """The default filter over :func:`thesis_log`."""
    return run(thesis_log())


@cache
def still_log(duration: float = 25.0, seed: int = 7) -> FlightLog:
    """Standing still at (2°, −3°, 30°) with the default sensor noise: mode 1 for 10 s, then mode 2."""
    return generate_log(
        still(duration, (2.0 * DEG, -3.0 * DEG, 30.0 * DEG)), noise=SensorNoise(), rng=np.random.default_rng(seed)
    )


TURN_FORCE = ((10.0, 3),)
"""force_modes of :func:`turn_log`: airborne from the start, so mode 3 is forced at the end of mode 1."""


@cache
def turn_log(seed: int = 9) -> FlightLog:
    """40 s of flight: 15 s straight and level (mode 1 takes its first 10 s), then a 30° coordinated turn."""
    return generate_log(
        coordinated_turn(bank_deg=30.0, duration=40.0), noise=SensorNoise(), rng=np.random.default_rng(seed)
    )


# ---------------------------------------------------------------------------------------- log surgery


def with_imu(
    log: FlightLog, *, t: np.ndarray | None = None, gyro: np.ndarray | None = None, accel: np.ndarray | None = None
) -> FlightLog:
    """``log`` with new IMU arrays (the other streams keep their own time stamps)."""
    imu = ImuStream(
        log.imu.t if t is None else t,
        log.imu.gyro if gyro is None else gyro,
        log.imu.accel if accel is None else accel,
    )
    return dataclasses.replace(log, imu=imu)


def keep_imu_rows(log: FlightLog, keep: np.ndarray) -> FlightLog:
    """``log`` with only the IMU and magnetometer samples where ``keep`` (generated logs share their times)."""
    imu, mag = log.imu, log.mag
    assert np.array_equal(imu.t, mag.t)
    return dataclasses.replace(
        log, imu=ImuStream(imu.t[keep], imu.gyro[keep], imu.accel[keep]),
        mag=MagStream(mag.t[keep], mag.field[keep], mag.unit),
    )


def with_mag(log: FlightLog, field: np.ndarray) -> FlightLog:
    """``log`` with a new magnetometer field on the same times."""
    return dataclasses.replace(log, mag=MagStream(log.mag.t, field, log.mag.unit))


def with_gps(log: FlightLog, **fields: np.ndarray) -> FlightLog:
    """``log`` with some GPS fields replaced (``lat_deg``, ``lon_deg``, ``vel_ned``, ``fix``, ...)."""
    gps = log.gps
    values = {name: getattr(gps, name) for name in ("t", "lat_deg", "lon_deg", "alt_m", "vel_ned", "tow", "fix")}
    values.update(fields)
    return dataclasses.replace(log, gps=GpsStream(**values))


def writable(array: np.ndarray) -> np.ndarray:
    """A writable copy of a (read-only) log array."""
    return np.array(array, copy=True)


# -------------------------------------------------------------------------------------------- offline


def index_at(result: AttitudeResult, time: float) -> int:
    """Index of the first IMU step at or after ``time`` (where the runner attaches a sample)."""
    return int(np.searchsorted(result.t, time, side="left"))


def mode1_angles(f_mean: np.ndarray, m_mean: np.ndarray, declination: float = 0.0) -> np.ndarray:
    """The mode-1 formulas (thesis eqs. 4.4-4.5; roll, pitch, yaw in rad) from mean specific force and field."""
    fx, fy, fz = f_mean
    phi = math.atan2(-fy, -fz)
    theta = math.atan2(fx, math.hypot(fy, fz))
    mx, my, mz = m_mean
    m_lx = mx * math.cos(theta) + my * math.sin(phi) * math.sin(theta) + mz * math.cos(phi) * math.sin(theta)
    m_ly = my * math.cos(phi) - mz * math.sin(phi)
    psi = float(wrap_angle(math.atan2(-m_ly, m_lx) + declination))
    return np.array([phi, theta, psi])


def euler_error(result: AttitudeResult, log: FlightLog) -> np.ndarray:
    """Wrapped ``estimate − truth`` of ``(φ, θ, ψ)`` per step (rad; NaN before the end of mode 1)."""
    truth = log.truth
    assert truth is not None
    index = np.searchsorted(truth.t, result.t)
    return np.asarray(wrap_angle(result.euler - quaternion_to_euler(truth.q_wxyz[index])))


def airborne(result: AttitudeResult, log: FlightLog) -> np.ndarray:
    """Steps where the truth is off the ground."""
    truth = log.truth
    assert truth is not None
    return ~np.asarray(truth.on_ground, dtype=bool)[np.searchsorted(truth.t, result.t)]


def rows(result: AttitudeResult, sensor: Sensor, modes: tuple[int, ...] | None = None) -> np.ndarray:
    """The innovation rows of one sensor (optionally restricted to some modes)."""
    inn = result.innovations
    sel = inn["sensor"] == int(sensor)
    if modes is not None:
        sel &= np.isin(inn["mode"], modes)
    return inn[sel]


def rms_deg(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))) / DEG)
