"""Kinematic flight generator: exact sensor streams of a prescribed flight, no JSBSim
(docs/theory/attitude-filters.md, kinematic generator).

:func:`generate_log` turns a :class:`~uavtrack.sim.logs.kinematic_profiles.KinematicProfile` into a
:class:`~uavtrack.estimation.logs.types.FlightLog` in the conventions of docs/conventions.md (NED, FRD,
Hamilton ``q_wxyz`` body to NED, specific force ``(0, 0, −g)`` at rest and level), with the exact truth.

Truth. The profile's Euler angles and forward speed are interpolated by a not-a-knot cubic spline through
the profile samples; that spline *is* the truth, so the attitude, the body rates (the Euler-rate
kinematics of the spline's analytic derivative) and the accelerations agree exactly, on any time stamps.
The velocity is ``v_n = s u + λ w`` (module :mod:`~uavtrack.sim.logs.kinematic_profiles`: flight path along the
body x-axis in the air, horizontal along the heading on the ground, air fraction λ), its derivative is
analytic, and the position integrates it with the fourth-order Hermite rule ``Δp = h (v0 + v1) / 2 +
h² (a0 − a1) / 12`` on the union of the profile, IMU and GPS times.

Sensors. Gyro ``ω + b + n``; accelerometer ``R_bn (a_n − g_n) + n`` with ``g_n = (0, 0, g)``;
magnetometer ``R_bn m_n + n`` in gauss; pitot ``IAS = TAS / k + n`` (so that TAS = k·IAS, the airspeed scale
of the wind EKF) with ``TAS = |v_n − w|``, clipped at 0 (the wind blows on the ground too, so a parked aircraft
in wind reads ``|w| / k``); GPS at ``gps_rate_hz`` on the ticks ``j / gps_rate_hz`` with flat-earth latitude
and longitude about ``gps_origin`` (sphere of radius :data:`EARTH_RADIUS_M`), a time of week and fix 3. All
IMU-rate streams share the IMU time stamps.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline

from ..._types import FloatArray
from ..._validation import as_vector, positive_scalar
from ...conventions import DEG, STANDARD_GRAVITY, euler_to_quaternion, rotation_body_to_ned
from ...errors import DimensionError, InvalidValueError
from ...estimation.logs.types import (
    AirStream,
    FlightLog,
    GpsStream,
    ImuStream,
    MagStream,
    ReferenceStream,
    ThrottleStream,
    TruthStream,
)
from ...models.earth import DEFAULT_FIELD_NED, EARTH_RADIUS_M, GPS_ORIGIN, GPS_TOW0_S, ned_to_geodetic
from .kinematic_profiles import (
    AIR_BLEND_S,
    KinematicProfile,
    coordinated_turn,
    ground_rotation_test,
    still,
    thesis_flight,
)

__all__ = [
    "AIR_BLEND_S",
    "DEFAULT_FIELD_NED",
    "EARTH_RADIUS_M",
    "GPS_ORIGIN",
    "GPS_TOW0_S",
    "KinematicProfile",
    "SensorNoise",
    "coordinated_turn",
    "generate_log",
    "ground_rotation_test",
    "still",
    "thesis_flight",
]

@dataclass(frozen=True)
class SensorNoise:
    """White-noise standard deviations per sample and axis (the levels of docs/theory/nonlinear-flight.md, sensors).

    Attributes
    ----------
    sigma_gyro : float
        Gyro [rad/s].
    sigma_accel : float
        Accelerometer [m/s²].
    sigma_mag : float
        Magnetometer [G].
    sigma_gps_vel : float
        GPS NED velocity [m/s].
    sigma_gps_pos : float
        GPS NED position [m] (before the conversion to latitude, longitude, altitude).
    sigma_airspeed : float
        Indicated airspeed [m/s].
    """

    sigma_gyro: float = 0.005
    sigma_accel: float = 0.05
    sigma_mag: float = 0.005
    sigma_gps_vel: float = 0.1
    sigma_gps_pos: float = 1.0
    sigma_airspeed: float = 0.5

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            try:
                number = float(value)
            except (TypeError, ValueError) as exc:
                raise InvalidValueError(f"{name} must be a number >= 0; got {value!r}") from exc
            if not np.isfinite(number) or number < 0.0:
                raise InvalidValueError(f"{name} must be a finite number >= 0; got {value!r}")
            object.__setattr__(self, name, number)


def _spline(profile: KinematicProfile) -> Any:
    return CubicSpline(profile.t, np.column_stack([profile.euler, profile.speed]), axis=0)


def _kinematics(profile: KinematicProfile, spline: Any, times: FloatArray, wind: FloatArray) -> dict[str, FloatArray]:
    """Euler angles, body rates, velocity and acceleration of the kinematic model at ``times``."""
    y, yd = spline(times), spline(times, 1)
    phi, theta, psi, speed = y.T
    phi_d, theta_d, psi_d, speed_d = yd.T
    lam, lam_d = profile.air_fraction(times)
    gamma, gamma_d = lam * theta, lam_d * theta + lam * theta_d
    cg, sg, cp, sp = np.cos(gamma), np.sin(gamma), np.cos(psi), np.sin(psi)
    u = np.column_stack([cg * cp, cg * sp, -sg])
    u_d = gamma_d[:, None] * np.column_stack([-sg * cp, -sg * sp, -cg]) + psi_d[:, None] * np.column_stack(
        [-cg * sp, cg * cp, np.zeros_like(cg)]
    )
    velocity = speed[:, None] * u + lam[:, None] * wind
    accel = speed_d[:, None] * u + speed[:, None] * u_d + lam_d[:, None] * wind
    sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    omega = np.column_stack([phi_d - psi_d * st, theta_d * cf + psi_d * sf * ct, -theta_d * sf + psi_d * cf * ct])
    return {"euler": np.column_stack([phi, theta, psi]), "omega": omega, "vel": velocity, "acc": accel}


def _positions(profile: KinematicProfile, spline: Any, wind: FloatArray, queries: FloatArray) -> FloatArray:
    """NED positions at ``queries`` by the Hermite rule on the union of the profile and query times."""
    grid = np.union1d(profile.t[profile.t <= queries.max()], queries)
    state = _kinematics(profile, spline, grid, wind)
    v, a = state["vel"], state["acc"]
    h = np.diff(grid)[:, None]
    steps = 0.5 * h * (v[1:] + v[:-1]) + h * h * (a[:-1] - a[1:]) / 12.0
    pos = profile.pos0_ned + np.vstack([np.zeros((1, 3)), np.cumsum(steps, axis=0)])
    return np.asarray(pos[np.searchsorted(grid, queries)])


def _imu_times(profile: KinematicProfile, imu_times: ArrayLike | None) -> FloatArray:
    if imu_times is None:
        return np.array(profile.t)
    times = as_vector("imu_times", imu_times)
    if times.size < 2:
        raise DimensionError(f"imu_times must hold at least 2 time stamps; got {times.size}")
    if np.any(np.diff(times) <= 0.0):
        k = int(np.argmax(np.diff(times) <= 0.0))
        raise InvalidValueError(
            f"imu_times must be strictly increasing; imu_times[{k + 1}] = {times[k + 1]} <= imu_times[{k}] = {times[k]}"
        )
    t0, t1 = float(profile.t[0]), float(profile.t[-1])
    if times[0] < t0 or times[-1] > t1:
        raise InvalidValueError(
            f"imu_times must lie within the profile's [{t0:.6g}, {t1:.6g}] s; found [{times[0]:.6g}, {times[-1]:.6g}] s"
        )
    return times


def _bias(gyro_bias: FloatArray, step_time: float | None, times: FloatArray) -> FloatArray:
    if step_time is None:
        return np.tile(gyro_bias, (times.size, 1))
    return np.where((times >= step_time)[:, None], gyro_bias, 0.0)


def _step_time(value: float | None) -> float | None:
    if value is None:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"bias_step_time must be a time in s or None; got {value!r}") from exc
    if not np.isfinite(number):
        raise InvalidValueError(f"bias_step_time must be a finite time in s or None; got {value!r}")
    return number


def _draw(rng: np.random.Generator | None, sigma: float, shape: tuple[int, ...]) -> FloatArray:
    if rng is None or sigma == 0.0:
        return np.zeros(shape)
    return sigma * rng.standard_normal(shape)


def _events(profile: KinematicProfile, t0: float, t1: float) -> dict[str, float]:
    events = {name: time for name, time in profile.phases.items() if t0 <= time <= t1}
    liftoffs = [x for x in profile.liftoff_times if t0 <= x <= t1]
    if liftoffs:
        events["liftoff"] = liftoffs[0]
        touchdowns = [x for x in profile.touchdown_times if liftoffs[0] < x <= t1]
        if touchdowns:
            events["touchdown"] = touchdowns[0]
    return events


def generate_log(
    profile: KinematicProfile,
    *,
    wind_ned: ArrayLike = (0.0, 0.0, 0.0),
    gyro_bias: ArrayLike = (0.0, 0.0, 0.0),
    bias_step_time: float | None = None,
    noise: SensorNoise | None = None,
    rng: np.random.Generator | None = None,
    gps_rate_hz: float = 4.0,
    imu_times: ArrayLike | None = None,
    pitot_scale: float = 1.0,
    field_ned: ArrayLike | None = None,
    gps_origin: ArrayLike = GPS_ORIGIN,
) -> FlightLog:
    """Ideal (or noisy) sensor streams and the exact truth of a prescribed flight (docs/theory/attitude-filters.md:
    kinematic generator, flight logs).

    Parameters
    ----------
    profile : KinematicProfile
        The attitude, speed, ground-contact and throttle history.
    wind_ned : array_like (3,)
        Steady wind [m/s], the NED vector the air moves toward (docs/conventions.md). It carries the aircraft
        only in the air (after the :data:`AIR_BLEND_S` blend) and enters the airspeed everywhere.
    gyro_bias : array_like (3,)
        Gyro bias [rad/s], constant, or from ``bias_step_time`` on (the "B-late" case, docs/theory/attitude-filters.md).
    bias_step_time : float or None
        Time [s] at which the bias steps from 0 to ``gyro_bias``; None: biased throughout.
    noise : SensorNoise or None
        White noise levels; None: noiseless. A noiseless GPS repeats its position while the aircraft
        stands, which the frozen-receiver test of the mode switching rejects: give ``SensorNoise`` with only
        ``sigma_gps_pos`` (for example 0.01 m) to avoid that.
    rng : numpy.random.Generator or None
        The only source of randomness; required when ``noise`` is given. The draws are, in order: gyro,
        accelerometer, magnetometer, GPS position, GPS velocity, airspeed (zero sigmas draw nothing).
    gps_rate_hz : float
        GPS rate [Hz]; epochs at ``j / gps_rate_hz`` within the IMU record.
    imu_times : array_like (N,) or None
        IMU time stamps [s], strictly increasing and within the profile (for irregular logs); None: the
        profile's times.
    pitot_scale : float
        k of TAS = k·IAS (wind and airspeed-scale EKF): the pitot reads ``IAS = TAS / k``.
    field_ned : array_like (3,) or None
        Earth magnetic field [G] in NED; None: :data:`DEFAULT_FIELD_NED`. Its azimuth is the declination.
    gps_origin : array_like (3,)
        Latitude [deg], longitude [deg] and altitude [m] of the NED origin.

    Returns
    -------
    FlightLog
        ``imu``, ``mag``, ``air`` (IAS), ``throttle``, ``reference`` (the truth, label ``"truth"``) and
        ``truth`` on the IMU times; ``gps``; ``events``: the profile's phases plus ``liftoff`` and
        ``touchdown`` from the ground contact; ``meta["reader"] = "kinematic"``.

    Raises
    ------
    InvalidValueError, DimensionError
        For a bad argument; the message names it.
    """
    if not isinstance(profile, KinematicProfile):
        raise InvalidValueError(f"profile must be a KinematicProfile; got {type(profile).__name__}")
    wind = as_vector("wind_ned", wind_ned, 3, "(3,) NED wind in m/s")
    bias = as_vector("gyro_bias", gyro_bias, 3, "(3,) gyro bias in rad/s")
    step_time = _step_time(bias_step_time)
    if noise is not None and not isinstance(noise, SensorNoise):
        raise InvalidValueError(f"noise must be a SensorNoise or None; got {type(noise).__name__}")
    if noise is not None and not isinstance(rng, np.random.Generator):
        raise InvalidValueError(f"rng must be a numpy.random.Generator when noise is given; got {type(rng).__name__}")
    rate = positive_scalar("gps_rate_hz", gps_rate_hz)
    scale = positive_scalar("pitot_scale", pitot_scale)
    field_n = as_vector("field_ned", DEFAULT_FIELD_NED if field_ned is None else field_ned, 3, "(3,) field in G")
    if not np.linalg.norm(field_n) > 0.0:
        raise InvalidValueError("field_ned must be a non-zero vector; got (0, 0, 0)")
    origin = as_vector("gps_origin", gps_origin, 3, "(3,) latitude deg, longitude deg, altitude m")
    if abs(origin[0]) >= 89.0:
        raise InvalidValueError(f"gps_origin latitude must lie within ±89° (flat earth); got {origin[0]}")
    times = _imu_times(profile, imu_times)
    noise_levels = SensorNoise(0.0, 0.0, 0.0, 0.0, 0.0, 0.0) if noise is None else noise
    draw_rng = None if noise is None else rng
    n = times.size

    spline = _spline(profile)
    state = _kinematics(profile, spline, times, wind)
    q = euler_to_quaternion(state["euler"][:, 0], state["euler"][:, 1], state["euler"][:, 2])
    r_nb = rotation_body_to_ned(q)
    specific_force = np.einsum("nji,nj->ni", r_nb, state["acc"] - np.array([0.0, 0.0, STANDARD_GRAVITY]))
    field_b = np.einsum("nji,j->ni", r_nb, field_n)
    bias_t = _bias(bias, step_time, times)
    tas = np.linalg.norm(state["vel"] - wind, axis=1)

    k_first = int(np.ceil(times[0] * rate - 1e-9))
    k_last = int(np.floor(times[-1] * rate + 1e-9))
    gps_t = np.clip(np.arange(k_first, k_last + 1) / rate, times[0], times[-1])
    all_t = np.union1d(times, gps_t)
    pos_all = _positions(profile, spline, wind, all_t)
    pos = pos_all[np.searchsorted(all_t, times)]
    gps_pos = pos_all[np.searchsorted(all_t, gps_t)]
    gps_vel = _kinematics(profile, spline, gps_t, wind)["vel"]

    gyro = state["omega"] + bias_t + _draw(draw_rng, noise_levels.sigma_gyro, (n, 3))
    accel = specific_force + _draw(draw_rng, noise_levels.sigma_accel, (n, 3))
    mag = field_b + _draw(draw_rng, noise_levels.sigma_mag, (n, 3))
    gps_pos = gps_pos + _draw(draw_rng, noise_levels.sigma_gps_pos, gps_pos.shape)
    gps_vel = gps_vel + _draw(draw_rng, noise_levels.sigma_gps_vel, gps_vel.shape)
    ias = np.maximum(tas / scale + _draw(draw_rng, noise_levels.sigma_airspeed, (n,)), 0.0)

    lat_deg, lon_deg, alt_m = ned_to_geodetic(gps_pos, origin)
    gps = GpsStream(
        t=gps_t,
        lat_deg=lat_deg,
        lon_deg=lon_deg,
        alt_m=alt_m,
        vel_ned=gps_vel,
        tow=GPS_TOW0_S + gps_t,
        fix=np.full(gps_t.size, 3.0),
    )
    truth = TruthStream(
        t=times,
        q_wxyz=q,
        bias=bias_t,
        wind_ned=np.tile(wind, (n, 1)),
        pos_ned=pos,
        vel_ned=state["vel"],
        airspeed=tas,
        on_ground=profile.ground_at(times),
    )
    meta: dict[str, Any] = {
        "reader": "kinematic",
        "source": "uavtrack.sim.kinematic_flight",  # a label stored in every log: kept unchanged by the move
        "declination_deg": float(np.arctan2(field_n[1], field_n[0]) / DEG),
        "pitot_scale": scale,
        "gps_origin": [float(x) for x in origin],
        "gyro_bias": [float(x) for x in bias],
        "bias_step_time": step_time,
        "noise": None if noise is None else asdict(noise),
        "notes": (
            "kinematic generator (docs/theory/attitude-filters.md): flight path along the body x-axis in the air, "
            "along the heading on the ground, wind blended in over the first seconds after liftoff; exact truth"
        ),
    }
    return FlightLog(
        imu=ImuStream(times, gyro, accel),
        mag=MagStream(times, mag, "G"),
        gps=gps,
        air=AirStream(times, ias, "IAS"),
        throttle=ThrottleStream(times, np.interp(times, profile.t, profile.throttle)),
        reference=ReferenceStream(times, q, np.ones(n, dtype=bool), "truth"),
        truth=truth,
        events=_events(profile, float(times[0]), float(times[-1])),
        meta=meta,
    )
