"""The flight's sensors sampled inside the flight loop, one integration step at a time.

:func:`~uavtrack.models.flight.sensors.simulate_sensors` samples the sensors after the flight from the whole
record; :class:`OnboardSensors` produces the same readings during the flight, from the state at each
integration step, so that an estimator in the loop sees at each instant only what it would have on board
(docs/theory/nonlinear-flight.md, the estimator in the loop).

The two are the same model with the same noise (and the same arithmetic, :func:`_field_in_body`): each
stream is the generator of :func:`~uavtrack.models.flight.sensors.sensor_streams`, and a NumPy generator's
normal draws are one sequence however they are split (``standard_normal((n, 3))`` equals ``n`` draws of
3), so drawing in blocks during the flight gives the numbers the post-flight sampling draws all at once.
A flight record turned into sensors afterwards with the same seed and flags therefore holds
exactly the readings the estimator had in flight (tested in ``tests/models/flight/test_sensor_stream.py``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..._types import FloatArray
from ..._validation import finite_number
from ...errors import InvalidValueError
from ..earth import ned_to_geodetic
from .sensors import GPS_FIX_3D, SensorConfig, _decimation, sensor_streams

__all__ = ["GpsEpoch", "ImuReading", "OnboardSensors"]

_BLOCK = 512
"""Samples drawn at once per noise stream (any size gives the same numbers)."""


class ImuReading(NamedTuple):
    """The IMU, magnetometer and pitot readings of one IMU instant (units of :class:`SensorConfig`)."""

    t: float
    gyro: FloatArray
    """Body rates with bias and noise, rad/s, ``(3,)``."""
    accel: FloatArray
    """Specific force with noise, m/s², ``(3,)``."""
    mag: FloatArray
    """Earth field in body axes with noise, G, ``(3,)``."""
    ias: float
    """Indicated airspeed, m/s (``V_a / k_pitot`` with noise, clipped at 0)."""
    bias: FloatArray
    """The true gyro bias at this instant, rad/s, ``(3,)``."""


class GpsEpoch(NamedTuple):
    """One delivered GPS epoch: flat-earth position about the origin, NED velocity, time of week and fix."""

    t: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned: FloatArray
    tow: float
    fix: float


def _field_in_body(q_wxyz: Any, field_n: tuple[float, float, float]) -> tuple[float, float, float]:
    """``R_nbᵀ m_n`` of one unit quaternion: :func:`~uavtrack.conventions.rotation_body_to_ned`'s entries and
    the post-flight sampling's sum over them, in the same order of floating-point operations (so the
    reading is the same to the last bit), without its array machinery, which costs more than the rest of
    the sample."""
    q0, q1, q2, q3 = q_wxyz
    m0, m1, m2 = field_n
    r00 = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    r01 = 2 * (q1 * q2 - q0 * q3)
    r02 = 2 * (q1 * q3 + q0 * q2)
    r10 = 2 * (q1 * q2 + q0 * q3)
    r11 = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    r12 = 2 * (q2 * q3 - q0 * q1)
    r20 = 2 * (q1 * q3 - q0 * q2)
    r21 = 2 * (q2 * q3 + q0 * q1)
    r22 = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    return (r00 * m0 + r10 * m1 + r20 * m2, r01 * m0 + r11 * m1 + r21 * m2, r02 * m0 + r12 * m1 + r22 * m2)


class _Noise:
    """One noise stream, ``sigma`` times the generator's standard normals, drawn in blocks (rows as lists of
    floats: the sums with them are then float operations, the same as NumPy's element by element)."""

    def __init__(self, rng: np.random.Generator, sigma: float, columns: int) -> None:
        self._rng, self._sigma, self._columns = rng, sigma, columns
        self._block: list[list[float]] = []
        self._next = 0

    def next_block(self) -> list[list[float]]:
        """The stream's next ``_BLOCK`` rows (for a caller that keeps the rows itself, not mixed with :meth:`draw`)."""
        return (self._sigma * self._rng.standard_normal((_BLOCK, self._columns))).tolist()

    def draw(self) -> list[float]:
        if self._next == len(self._block):
            self._block = self.next_block()
            self._next = 0
        row = self._block[self._next]
        self._next += 1
        return row


class _ImuNoise:
    """The four streams drawn once per IMU sample (gyro, accelerometer, magnetometer, pitot), their blocks drawn
    together: one call per sample instead of four (each stream's numbers are those of its own :class:`_Noise`)."""

    def __init__(self, *streams: _Noise) -> None:
        self._streams = streams
        self._rows: list[tuple[list[float], ...]] = []
        self._next = 0

    def draw(self) -> tuple[list[float], ...]:
        if self._next == len(self._rows):
            self._rows = list(zip(*(stream.next_block() for stream in self._streams), strict=True))
            self._next = 0
        row = self._rows[self._next]
        self._next += 1
        return row


class OnboardSensors:
    """The sensors of :func:`~uavtrack.models.flight.sensors.simulate_sensors`, read at each integration step.

    Parameters
    ----------
    record_dt : float
        The integration step, s (1/200 for JSBSim); the sensor rates must be whole numbers of it.
    config : SensorConfig or None
        Rates, noise levels, bias, field, pitot scale, dropouts (defaults when None).
    noise, bias, wind : bool
        The estimator case's flags (thesis Section 4.5), as for ``simulate_sensors``.
    seed, repetition : int
        The noise streams' seed and repetition (:func:`~uavtrack.models.flight.sensors.sensor_streams`).
    origin : (float, float, float)
        Latitude, longitude (deg) and altitude (m) of the NED origin, for the GPS position.

    Examples
    --------
    Standing level and still: the gyro reads the bias (no noise in the NN case), the GPS delivers every
    50th step.

    >>> import numpy as np
    >>> sensors = OnboardSensors(0.005, noise=False, bias=True, wind=False, seed=0)
    >>> imu, gps = sensors.read(0, 0.0, [1.0, 0, 0, 0], np.zeros(3), [0, 0, -9.81], 0.0, np.zeros(3), np.zeros(3))
    >>> imu.gyro.tolist(), gps.fix
    ([0.01, 0.008, 0.011], 3.0)
    >>> sensors.read(1, 0.005, [1.0, 0, 0, 0], np.zeros(3), [0, 0, -9.81], 0.0, np.zeros(3), np.zeros(3))
    (None, None)
    """

    def __init__(self, record_dt: float, *, config: SensorConfig | None = None, noise: bool, bias: bool,
                 wind: bool, seed: int, repetition: int = 0,
                 origin: tuple[float, float, float] = (44.7260, -93.0750, 0.0)) -> None:
        config = SensorConfig() if config is None else config
        if not isinstance(config, SensorConfig):
            raise InvalidValueError(f"config: expected a SensorConfig or None, found {type(config).__name__}")
        dt = finite_number("record_dt", record_dt, "the integration step in s")
        if dt <= 0.0:
            raise InvalidValueError(f"record_dt: expected the integration step > 0 s, found {record_dt!r}")
        self.config = config
        self.imu_step = _decimation("imu_rate_hz", config.imu_rate_hz, 1.0 / dt)
        self.gps_step = _decimation("gps_rate_hz", config.gps_rate_hz, 1.0 / dt)
        streams = sensor_streams(seed, noise=noise, bias=bias, wind=wind, repetition=repetition)
        sigma = config.sigmas(noise)
        self._noise = {name: _Noise(streams[name], sigma[name], 1 if name == "airspeed" else 3) for name in streams}
        self._imu_noise = _ImuNoise(*(self._noise[name] for name in ("gyro", "accel", "mag", "airspeed")))
        self._bias = config.bias(bias)
        self._bias_step = config.gyro_bias_step_s
        self._bias_floats = (float(self._bias[0]), float(self._bias[1]), float(self._bias[2]))
        self._zero_bias = np.zeros(3)
        field = config.field_ned()
        self._field_n = (float(field[0]), float(field[1]), float(field[2]))
        self._origin = tuple(float(v) for v in origin)

    def bias_at(self, t: float) -> FloatArray:
        """The true gyro bias at time ``t`` (zero before ``gyro_bias_step_s``), rad/s ``(3,)``."""
        step = self._bias_step
        return self._bias if step is None or t >= step else self._zero_bias

    def read(self, k: int, t: float, q_wxyz: Any, omega_body: Any, specific_force_body: Any, airspeed: float,
             pos_ned: Any, vel_ned: Any) -> tuple[ImuReading | None, GpsEpoch | None]:
        """The readings of integration step ``k`` (time ``t``) from the true state at that step.

        Returns the IMU reading when ``k`` is an IMU step and the GPS epoch when it is a GPS tick outside a
        dropout (None otherwise). Every step must be read once, in order, for the noise to follow the
        post-flight sampling.
        """
        imu = gps = None
        if k % self.imu_step == 0:
            bias = self.bias_at(t)
            # the post-flight sampling's arithmetic, element by element (float64 either way): (omega + bias)
            # + noise, f + noise, R_bn m_n + noise
            b0, b1, b2 = self._bias_floats if bias is self._bias else (0.0, 0.0, 0.0)
            gyro_noise, accel_noise, mag_noise, ias_noise = self._imu_noise.draw()
            o0, o1, o2 = omega_body
            n0, n1, n2 = gyro_noise
            gyro = np.array(((o0 + b0) + n0, (o1 + b1) + n1, (o2 + b2) + n2))
            f0, f1, f2 = specific_force_body
            n0, n1, n2 = accel_noise
            accel = np.array((f0 + n0, f1 + n1, f2 + n2))
            m0, m1, m2 = _field_in_body(q_wxyz, self._field_n)
            n0, n1, n2 = mag_noise
            mag = np.array((m0 + n0, m1 + n1, m2 + n2))
            ias = max(float(airspeed) / self.config.pitot_scale + ias_noise[0], 0.0)
            imu = ImuReading(float(t), gyro, accel, mag, ias, bias)
        if k % self.gps_step == 0:
            noise = self._noise
            pos = np.array(pos_ned, dtype=float) + noise["gps_pos"].draw()
            vel = np.array(vel_ned, dtype=float) + noise["gps_vel"].draw()
            if not any(start <= t < start + duration for start, duration in self.config.gps_dropouts):
                lat, lon, alt = ned_to_geodetic(pos[None, :], self._origin)
                gps = GpsEpoch(float(t), float(lat[0]), float(lon[0]), float(alt[0]), vel,
                               self.config.gps_tow0_s + float(t), GPS_FIX_3D)
        return imu, gps
