"""A simulated lateral flight with known derivatives, as channels and as a flight log with surface channels."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.linalg import expm

from uavtrack.conventions import euler_to_quaternion
from uavtrack.estimation.identification import ActuatorSpec, LateralChannels, LateralStructure
from uavtrack.estimation.logs.types import (
    AirStream,
    FlightLog,
    GpsStream,
    ImuStream,
    MagStream,
    ReferenceStream,
    TimedChannel,
)

DT = 0.02
AIRSPEED = 17.0
THETA = 0.05
ALPHA = 0.05
ACTUATOR = ActuatorSpec(order=2, natural_frequency=2 * np.pi * 4.0, damping=0.7)
TRUTH = {"Yv": -0.9, "Yda": 0.0, "Ydr": 5.3, "Lv": -2.8, "Lp": -16.0, "Lr": 3.4, "Lda": 156.0, "Ldr": -5.0,
         "Nv": 1.7, "Np": 0.5, "Nr": -2.8, "Nda": -11.5, "Ndr": -82.0}
"""Derivatives of the simulated aircraft (the UMN Ultrastick's at 17 m/s, rounded)."""
STRUCTURE = LateralStructure(sideslip=True, airspeed=AIRSPEED, alpha=ALPHA, theta=THETA)


def simulate(duration_s: float, *, seed: int, delay_samples: int = 2, noise: float = 1.0,
             rudder: bool = True, aileron: bool = True) -> LateralChannels:
    """A flight of ``duration_s`` with random 0.5 s surface steps (both on by default), seeded."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / DT))
    hold = 25
    steps = rng.normal(size=(n // hold + 1, 2)) * np.array([0.05 if aileron else 0.0, 0.03 if rudder else 0.0])
    commands = np.repeat(steps, hold, axis=0)[:n] + np.array([0.01, -0.004])
    A, B = STRUCTURE.matrices(TRUTH)
    # the airframe with its two 4 Hz servos, states [x, position_a, rate_a, position_r, rate_r], driven by the
    # delayed commands held over each sample: sampled exactly (matrix exponential of the continuous system)
    w, zeta = ACTUATOR.natural_frequency, ACTUATOR.damping
    servo = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])
    full = np.zeros((8 + 2 + 3, 8 + 2 + 3))
    full[:4, :4] = A
    full[:4, 4] = B[:, 0]
    full[:4, 6] = B[:, 1]
    full[4:6, 4:6] = servo
    full[6:8, 6:8] = servo
    full[5, 8] = w * w
    full[7, 9] = w * w
    full[:3, 10:13] = np.eye(3)
    step = expm(full * DT)
    Ad, Bd, Kd = step[:8, :8], step[:8, 8:10], step[:8, 10:13]
    delayed = np.concatenate([np.repeat(commands[:1], delay_samples, axis=0), commands[:n - delay_samples]])
    x = np.zeros(8)
    x[[4, 6]] = delayed[0]  # servos at rest on the first command
    states = np.zeros((n, 8))
    trim = np.array([0.02, -0.3, 0.05])  # constant forcing of v', p', r' (trim offsets)
    for k in range(n):
        states[k] = x
        x = Ad @ x + Bd @ delayed[k] + Kd @ (trim - B[:3] @ np.array([0.01, -0.004]))
    t = np.arange(n) * DT

    def noisy(scale: float) -> np.ndarray:
        return rng.normal(scale=scale * noise, size=n)

    return LateralChannels(
        t=t, dt=DT, p=states[:, 1] + 0.01 + noisy(0.004), r=states[:, 2] - 0.005 + noisy(0.004),
        phi=states[:, 3] + noisy(0.003), theta=np.full(n, THETA), airspeed=np.full(n, AIRSPEED),
        beta=states[:, 0] / AIRSPEED + 0.01 + noisy(0.004), alpha=np.full(n, ALPHA),
        delta_a=commands[:, 0], delta_r=commands[:, 1], surface_rule="synthetic")


def as_log(channels: LateralChannels, *, surfaces: bool = True) -> FlightLog:
    """The channels as a flight log (IMU, air data, reference attitude, ``delta_a``/``delta_r`` extras)."""
    t = channels.t
    n = t.size
    gyro = np.column_stack([channels.p, np.zeros(n), channels.r])
    accel = np.tile([0.0, 0.0, -9.81], (n, 1))
    q = euler_to_quaternion(channels.phi, channels.theta, np.zeros(n))
    extras = ({"delta_a": TimedChannel(t=t, value=channels.delta_a),
               "delta_r": TimedChannel(t=t, value=channels.delta_r)} if surfaces else {})
    return FlightLog(
        imu=ImuStream(t=t, gyro=gyro, accel=accel), mag=MagStream(t=t, field=np.tile([0.2, 0.0, 0.4], (n, 1))),
        gps=GpsStream(t=np.zeros(0), lat_deg=np.zeros(0), lon_deg=np.zeros(0), alt_m=np.zeros(0),
                      vel_ned=np.zeros((0, 3))),
        air=AirStream(t=t, speed=channels.airspeed, kind="TAS", aoa=channels.alpha, aos=channels.beta),
        reference=ReferenceStream(t=t, q_wxyz=q, valid=np.ones(n, bool), label="truth"), extras=extras,
        meta={"source": "synthetic", "reader": "test"})


def with_nan(channels: LateralChannels, t0: float, t1: float) -> LateralChannels:
    """``channels`` with the roll rate NaN on ``[t0, t1]``."""
    p = channels.p.copy()
    p[(channels.t >= t0) & (channels.t <= t1)] = np.nan
    return replace(channels, p=p)
