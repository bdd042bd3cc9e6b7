"""Sensor models of the nonlinear 6-DOF flight (docs/theory/nonlinear-flight.md, sensors and environment).

The simulator samples the aircraft's exact state at its integration rate (200 Hz) into a
:class:`FlightTruthRecord`; :func:`simulate_sensors` turns that record into the measurements of the sensors
of the thesis' HIL-like test bench, in the conventions of docs/conventions.md (NED world, FRD body, Hamilton
``q_wxyz`` body to NED, SI units, the accelerometer reading the specific force, ``(0, 0, −g)`` at rest and
level). The packing of those readings into a :class:`~uavtrack.estimation.logs.types.FlightLog` lives one
layer up, in :func:`uavtrack.sim.logs.flight_log.sensor_log` (imports flow ``models -> estimation -> sim``).

Sensors (every rate a whole number of record steps):

* IMU at ``imu_rate_hz`` (50 Hz: every 4th record sample, starting with the first): gyro ``ω + b(t) + n``
  with the gyro bias ``b`` constant or stepping on at ``gyro_bias_step_s`` (the B-late case of the synthetic campaign);
  accelerometer ``f + n``, the specific force of the record at the IMU location;
* magnetometer at the IMU times: ``R_bn m_n + n`` with the constant earth field ``m_n`` of strength, dip and
  declination (default 0.54 G, 72°, 0°: Thor's in-flight values, docs/theory/attitude-filters.md);
* pitot at the IMU times: ``IAS = V_a / k_pitot + n``, clipped at 0, so that the wind filter's
  ``TAS = k·IAS`` (docs/theory/attitude-filters.md, wind EKF) estimates ``k_pitot``;
* sideslip vane at the IMU times, when ``SensorConfig.vane`` is on (off by default, so that the logs
  without it stay as they were): ``β_m = β + b_vane + n``, with ``β = asin(v_air / V_a)`` the record's
  true sideslip (:attr:`FlightTruthRecord.beta`), the bias ``vane_bias_deg`` in the B cases and the
  noise ``vane_noise_deg`` in the N cases;
* GPS at ``gps_rate_hz`` (4 Hz: every 50th record sample): NED velocity ``v + n`` and the position ``p + n``
  (NED, m) as flat-earth latitude, longitude and altitude about the runway origin
  (:func:`uavtrack.models.earth.ned_to_geodetic`), a time of week ``tow0 + t`` and fix 3; the epochs inside
  a dropout ``[start, start + duration)`` are removed.

Three flags choose what the sensors add (the estimator cases of thesis Section 4.5; their names such as
``"N/NB/W"`` are parsed one layer up, in :mod:`uavtrack.experiments.fly.cases`): ``noise=False`` (NN) sets
every noise level to zero except the GPS position, which keeps ``sigma_gps_pos_nn`` (0.01 m): a standing
receiver that repeats its position fails the frozen-receiver test of the mode transitions
(docs/theory/attitude-filters.md). ``bias=False`` (NB) sets the gyro bias to zero. ``wind`` (W / NW) says
whether the flight had wind; the wind itself is in the record (it moved the aircraft), so here the flag only
chooses the noise streams.

Randomness (docs/theory/nonlinear-flight.md, randomness): every noise stream is its own generator,

``SeedSequence(seed).spawn(8)[code].spawn(repetition + 1)[repetition].spawn(6)[k]``

with ``code = 4·noise + 2·bias + wind`` (:func:`stream_code`) and ``k`` the position of the stream in
:data:`SENSOR_STREAMS` = (gyro, accel, mag, gps_pos, gps_vel, airspeed). :func:`sensor_streams` builds
them directly from the spawn key ``(code, repetition, k)``, which is the same sequence. A new sensor
gets the next ``k``, so adding one, or changing one sensor's σ, leaves the other streams' noise unchanged.
The optional sensors of :data:`OPTIONAL_STREAMS` (the sideslip vane) follow at ``k = 6, 7, ...`` and are
drawn only when the sensor is on (:func:`vane_stream`).
Each stream draws all its samples at once (GPS: for every epoch tick, before the dropouts are removed),
so a dropout does not shift the noise of the remaining epochs either.
"""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._types import FloatArray
from ..._validation import as_vector, finite_number, readonly, whole_number
from ...conventions import rotation_body_to_ned
from ...errors import DimensionError, InvalidValueError
from ..earth import (
    FIELD_DIP_DEG,
    FIELD_STRENGTH_G,
    GPS_TOW0_S,
    MAX_ORIGIN_LATITUDE_DEG,
    earth_field_ned,
    ned_to_geodetic,
)

__all__ = [
    "CASE_BIAS_RAD_S",
    "GPS_FIX_3D",
    "OPTIONAL_STREAMS",
    "SENSOR_STREAMS",
    "FlightTruthRecord",
    "SensorConfig",
    "SensorReadings",
    "sensor_streams",
    "simulate_sensors",
    "stream_code",
    "vane_stream",
]

SENSOR_STREAMS: tuple[str, ...] = ("gyro", "accel", "mag", "gps_pos", "gps_vel", "airspeed")
"""The noise streams in spawn order (append new sensors at the end; never reorder)."""

OPTIONAL_STREAMS: tuple[str, ...] = ("vane",)
"""The noise streams of the optional sensors, spawned after :data:`SENSOR_STREAMS` (``k = 6, ...``; append,
never reorder): drawn only when the sensor is on, so that the logs without it are those of before."""

CASE_BIAS_RAD_S = (0.010, 0.008, 0.011)
"""Gyro bias (p, q, r) [rad/s] of the B cases (thesis Section 4.5)."""

GPS_FIX_3D = 3.0
"""The fix quality written for every GPS epoch (a 3-D fix in the u-blox / ArduPilot numbering)."""

_UNIT_NORM_TOL = 1e-6
_UNIFORM_STEP_RTOL = 1e-6
_WHOLE_STEPS_RTOL = 1e-6


# ------------------------------------------------------------------------------------------------ flags


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise InvalidValueError(f"{name} must be a bool; got {value!r}")
    return bool(value)


def stream_code(noise: bool, bias: bool, wind: bool) -> int:
    """``4·noise + 2·bias + wind``: the first spawn index of the noise streams (module docstring, "Randomness").

    Parameters
    ----------
    noise, bias, wind : bool
        Sensor noise on, gyro bias on, steady wind in the flight.

    Returns
    -------
    int
        A number in 0-7, one per combination of the flags.

    Raises
    ------
    InvalidValueError
        A flag that is not a bool.

    Examples
    --------
    >>> stream_code(noise=True, bias=False, wind=True)
    5
    """
    return 4 * int(_flag("noise", noise)) + 2 * int(_flag("bias", bias)) + int(_flag("wind", wind))


# ----------------------------------------------------------------------------------------- truth record


def _record_array(name: str, value: Any, columns: int | None, length: int | None, meaning: str) -> FloatArray:
    where = f"FlightTruthRecord.{name}"
    try:
        array = readonly(value, float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{where} must be a numeric array of {meaning}; got {type(value).__name__}") from exc
    rows = "N" if length is None else f"N = {length}"
    expected = f"({rows},)" if columns is None else f"({rows}, {columns})"
    if (
        array.ndim != (1 if columns is None else 2)
        or (columns is not None and array.shape[1] != columns)
        or (length is not None and array.shape[0] != length)
    ):
        raise DimensionError(f"{where} must be {expected} {meaning}; got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise InvalidValueError(f"{where} must be finite; entry {index} is {array[index]}")
    return array


@dataclass(frozen=True)
class FlightTruthRecord:
    """The exact state of a simulated flight at the integration rate (docs/theory/nonlinear-flight.md, output).

    Every array is copied to float64 (``on_ground`` to bool) and made read-only. Times are uniformly spaced
    (the simulator's fixed step, 1/200 s for JSBSim) so that the sensor rates fall on whole steps.

    Attributes
    ----------
    t : numpy.ndarray (N,)
        Time [s], strictly increasing, uniform step, ``N >= 2``.
    pos_ned : numpy.ndarray (N, 3)
        Position [m] of the IMU in NED from the runway origin.
    vel_ned : numpy.ndarray (N, 3)
        Velocity over the ground [m/s], NED.
    q_wxyz : numpy.ndarray (N, 4)
        Attitude, unit Hamilton quaternion body (FRD) to NED, scalar first (docs/conventions.md).
    omega_body : numpy.ndarray (N, 3)
        Body angular rate (p, q, r) [rad/s], FRD.
    specific_force_body : numpy.ndarray (N, 3)
        Specific force at the IMU [m/s²], FRD: ``(g sin θ, 0, −g cos θ)`` for an aircraft at rest.
    airspeed : numpy.ndarray (N,)
        True airspeed V_a [m/s], ``>= 0``.
    wind_ned : numpy.ndarray (N, 3)
        Wind [m/s], the NED vector the air moves toward (docs/conventions.md).
    on_ground : numpy.ndarray (N,) of bool
        True while a wheel touches the ground (0/1 numbers are accepted).
    origin_lat_deg, origin_lon_deg, origin_alt_m : float
        Geodetic position of the NED origin (the runway); ``|origin_lat_deg| < 89``.
    beta : numpy.ndarray (N,) or None
        True sideslip [rad], ``asin(v_air / V_a)`` of the body velocity relative to the air (JSBSim's
        ``aero/beta-rad``); needed only by the sideslip vane (``SensorConfig.vane``).
    """

    t: FloatArray
    pos_ned: FloatArray
    vel_ned: FloatArray
    q_wxyz: FloatArray
    omega_body: FloatArray
    specific_force_body: FloatArray
    airspeed: FloatArray
    wind_ned: FloatArray
    on_ground: NDArray[np.bool_]
    origin_lat_deg: float
    origin_lon_deg: float
    origin_alt_m: float
    beta: FloatArray | None = None

    def __post_init__(self) -> None:
        t = _record_array("t", self.t, None, None, "times in s")
        if t.size < 2:
            raise DimensionError(f"FlightTruthRecord.t must hold at least 2 samples; got {t.size}")
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            k = int(np.argmax(steps <= 0.0))
            raise InvalidValueError(
                f"FlightTruthRecord.t must be strictly increasing; t[{k + 1}] = {t[k + 1]} <= t[{k}] = {t[k]}"
            )
        dt = (t[-1] - t[0]) / (t.size - 1)
        if np.max(np.abs(steps - dt)) > _UNIFORM_STEP_RTOL * dt:
            raise InvalidValueError(
                f"FlightTruthRecord.t must be uniformly sampled (the simulator's fixed step, mean {dt:.6g} s); "
                f"got steps from {steps.min():.6g} to {steps.max():.6g} s"
            )
        n = t.size
        object.__setattr__(self, "t", t)
        layout = (
            ("pos_ned", 3, "NED positions in m"),
            ("vel_ned", 3, "NED velocities in m/s"),
            ("q_wxyz", 4, "unit quaternions body to NED"),
            ("omega_body", 3, "body rates in rad/s"),
            ("specific_force_body", 3, "specific forces in m/s²"),
            ("airspeed", None, "true airspeeds in m/s"),
            ("wind_ned", 3, "NED wind vectors in m/s"),
        )
        for name, columns, meaning in layout:
            object.__setattr__(self, name, _record_array(name, getattr(self, name), columns, n, meaning))
        norm_error = np.abs(np.linalg.norm(self.q_wxyz, axis=1) - 1.0)
        if np.any(norm_error > _UNIT_NORM_TOL):
            k = int(np.argmax(norm_error))
            raise InvalidValueError(
                f"FlightTruthRecord.q_wxyz must hold unit quaternions (|q| within {_UNIT_NORM_TOL:g} of 1); "
                f"row {k} has |q| = {np.linalg.norm(self.q_wxyz[k]):.9g}"
            )
        if np.any(self.airspeed < 0.0):
            k = int(np.argmax(self.airspeed < 0.0))
            raise InvalidValueError(f"FlightTruthRecord.airspeed must be >= 0 m/s; airspeed[{k}] = {self.airspeed[k]}")
        ground = _record_array("on_ground", self.on_ground, None, n, "ground-contact flags (bool)")
        if not np.all((ground == 0.0) | (ground == 1.0)):
            k = int(np.argmax((ground != 0.0) & (ground != 1.0)))
            raise InvalidValueError(f"FlightTruthRecord.on_ground must be bool (or 0/1); on_ground[{k}] = {ground[k]}")
        object.__setattr__(self, "on_ground", readonly(ground, bool))
        lat = finite_number("FlightTruthRecord.origin_lat_deg", self.origin_lat_deg, "latitude in deg")
        if abs(lat) >= MAX_ORIGIN_LATITUDE_DEG:
            raise InvalidValueError(
                f"FlightTruthRecord.origin_lat_deg must lie within ±{MAX_ORIGIN_LATITUDE_DEG:g}° (flat earth); "
                f"got {lat}"
            )
        object.__setattr__(self, "origin_lat_deg", lat)
        lon = finite_number("FlightTruthRecord.origin_lon_deg", self.origin_lon_deg, "longitude in deg")
        object.__setattr__(self, "origin_lon_deg", lon)
        alt = finite_number("FlightTruthRecord.origin_alt_m", self.origin_alt_m, "altitude in m")
        object.__setattr__(self, "origin_alt_m", alt)
        if self.beta is not None:
            object.__setattr__(self, "beta", _record_array("beta", self.beta, None, n, "sideslip angles in rad"))

    @property
    def size(self) -> int:
        """Number of samples N."""
        return int(self.t.size)

    @property
    def dt(self) -> float:
        """The record step [s] (mean over the record)."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @property
    def rate_hz(self) -> float:
        """The record rate [Hz], ``1 / dt``."""
        return 1.0 / self.dt

    @property
    def origin(self) -> tuple[float, float, float]:
        """``(origin_lat_deg, origin_lon_deg, origin_alt_m)``."""
        return (self.origin_lat_deg, self.origin_lon_deg, self.origin_alt_m)


# ---------------------------------------------------------------------------------------------- config


def _sigma(name: str, value: Any) -> float:
    number = finite_number(f"SensorConfig.{name}", value, "a standard deviation >= 0")
    if number < 0.0:
        raise InvalidValueError(f"SensorConfig.{name} must be a standard deviation >= 0; got {value!r}")
    return number


def _positive(name: str, value: Any, meaning: str) -> float:
    number = finite_number(f"SensorConfig.{name}", value, meaning)
    if number <= 0.0:
        raise InvalidValueError(f"SensorConfig.{name} must be > 0 ({meaning}); got {value!r}")
    return number


def _dropouts(value: Any) -> tuple[tuple[float, float], ...]:
    where = "SensorConfig.gps_dropouts"
    try:
        items = list(value)
    except TypeError as exc:
        raise InvalidValueError(f"{where} must be a sequence of (start_s, duration_s) pairs; got {value!r}") from exc
    windows = []
    for k, item in enumerate(items):
        try:
            start, duration = item
        except (TypeError, ValueError) as exc:
            raise InvalidValueError(f"{where}[{k}] must be a (start_s, duration_s) pair; got {item!r}") from exc
        start = finite_number(f"{where}[{k}] start", start, "time in s")
        duration = finite_number(f"{where}[{k}] duration", duration, "time in s")
        if duration <= 0.0:
            raise InvalidValueError(f"{where}[{k}] duration must be > 0 s; got {duration}")
        windows.append((start, duration))
    return tuple(windows)


@dataclass(frozen=True)
class SensorConfig:
    """Sensor rates, noise levels, biases and the earth field (docs/theory/nonlinear-flight.md, sensors).

    The default σ (white, per sample and axis) come from the quiet-ground windows of the Thor log.

    Attributes
    ----------
    imu_rate_hz : float
        IMU (gyro, accelerometer), magnetometer and pitot rate [Hz]; a whole number of record steps.
    gps_rate_hz : float
        GPS rate [Hz]; a whole number of record steps.
    sigma_gyro : float
        Gyro noise [rad/s] (0.0035).
    sigma_accel : float
        Accelerometer noise [m/s²] (0.025).
    sigma_mag : float
        Magnetometer noise [G] (0.001).
    sigma_gps_vel : float
        GPS NED velocity noise [m/s] (0.06).
    sigma_gps_pos : float
        GPS NED position noise [m] (0.3), before the conversion to latitude, longitude and altitude.
    sigma_ias : float
        Indicated airspeed noise [m/s] (0.45).
    sigma_gps_pos_nn : float
        GPS position noise [m] kept in the no-noise case NN (0.01; the frozen-receiver test).
    gyro_bias : tuple of 3 float
        Gyro bias (p, q, r) [rad/s] of the B cases; (0.010, 0.008, 0.011).
    gyro_bias_step_s : float or None
        None: the bias is on from the start. A time [s]: the bias steps from 0 to ``gyro_bias`` there
        (B-late: the take-off time, so mode 1 never sees it).
    field_strength_g : float
        Earth field magnitude [G] (0.54).
    field_dip_deg : float
        Magnetic dip [deg], positive down (72).
    declination_deg : float
        Declination [deg], positive east (0).
    pitot_scale : float
        k_pitot of ``IAS = V_a / k_pitot`` (1.0).
    gps_dropouts : tuple of (start_s, duration_s)
        GPS outages: the epochs with ``start <= t < start + duration`` are removed.
    gps_tow0_s : float
        GPS time of week [s] at t = 0.
    vane : bool
        Log a sideslip vane at the IMU times into ``AirStream.aos`` (off by default; on in the flights of a
        plan with an identification manoeuvre). Its keys enter :meth:`to_json` only when it is on.
    vane_noise_deg : float
        Vane noise [deg] (0.5, a small-UAV vane), applied in the N cases.
    vane_bias_deg : float
        Vane bias [deg] (0.5: its alignment on the airframe), applied in the B cases.
    """

    imu_rate_hz: float = 50.0
    gps_rate_hz: float = 4.0
    sigma_gyro: float = 0.0035
    sigma_accel: float = 0.025
    sigma_mag: float = 0.001
    sigma_gps_vel: float = 0.06
    sigma_gps_pos: float = 0.3
    sigma_ias: float = 0.45
    sigma_gps_pos_nn: float = 0.01
    gyro_bias: tuple[float, float, float] = CASE_BIAS_RAD_S
    gyro_bias_step_s: float | None = None
    field_strength_g: float = FIELD_STRENGTH_G
    field_dip_deg: float = FIELD_DIP_DEG
    declination_deg: float = 0.0
    pitot_scale: float = 1.0
    gps_dropouts: tuple[tuple[float, float], ...] = ()
    gps_tow0_s: float = GPS_TOW0_S
    vane: bool = False
    vane_noise_deg: float = 0.5
    vane_bias_deg: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "imu_rate_hz", _positive("imu_rate_hz", self.imu_rate_hz, "a rate in Hz"))
        object.__setattr__(self, "gps_rate_hz", _positive("gps_rate_hz", self.gps_rate_hz, "a rate in Hz"))
        for name in (
            "sigma_gyro", "sigma_accel", "sigma_mag", "sigma_gps_vel", "sigma_gps_pos", "sigma_ias", "sigma_gps_pos_nn"
        ):
            object.__setattr__(self, name, _sigma(name, getattr(self, name)))
        bias = as_vector("SensorConfig.gyro_bias", self.gyro_bias, 3, "gyro bias (p, q, r) in rad/s")
        object.__setattr__(self, "gyro_bias", tuple(float(x) for x in bias))
        if self.gyro_bias_step_s is not None:
            step = finite_number("SensorConfig.gyro_bias_step_s", self.gyro_bias_step_s, "a time in s, or None")
            object.__setattr__(self, "gyro_bias_step_s", step)
        strength = _positive("field_strength_g", self.field_strength_g, "the field magnitude in G")
        object.__setattr__(self, "field_strength_g", strength)
        dip = finite_number("SensorConfig.field_dip_deg", self.field_dip_deg, "the dip in deg")
        if abs(dip) > 90.0:
            raise InvalidValueError(f"SensorConfig.field_dip_deg must lie within [-90, 90] deg; got {dip}")
        object.__setattr__(self, "field_dip_deg", dip)
        declination = finite_number("SensorConfig.declination_deg", self.declination_deg, "the declination in deg")
        object.__setattr__(self, "declination_deg", declination)
        object.__setattr__(self, "pitot_scale", _positive("pitot_scale", self.pitot_scale, "k of TAS = k·IAS"))
        object.__setattr__(self, "gps_dropouts", _dropouts(self.gps_dropouts))
        tow0 = finite_number("SensorConfig.gps_tow0_s", self.gps_tow0_s, "a time of week in s")
        object.__setattr__(self, "gps_tow0_s", tow0)
        object.__setattr__(self, "vane", _flag("SensorConfig.vane", self.vane))
        object.__setattr__(self, "vane_noise_deg", _sigma("vane_noise_deg", self.vane_noise_deg))
        bias_deg = finite_number("SensorConfig.vane_bias_deg", self.vane_bias_deg, "a vane bias in deg")
        if abs(bias_deg) > 10.0:
            raise InvalidValueError(f"SensorConfig.vane_bias_deg must lie within [-10, 10] deg; got {bias_deg}")
        object.__setattr__(self, "vane_bias_deg", bias_deg)

    def sigmas(self, noise: bool) -> dict[str, float]:
        """The noise levels applied, keyed by :data:`SENSOR_STREAMS`; ``noise=False`` (NN): GPS position only.

        Examples
        --------
        >>> SensorConfig().sigmas(noise=False)["gps_pos"], SensorConfig().sigmas(noise=False)["gyro"]
        (0.01, 0.0)
        """
        noise = _flag("noise", noise)
        levels = {
            "gyro": self.sigma_gyro,
            "accel": self.sigma_accel,
            "mag": self.sigma_mag,
            "gps_pos": self.sigma_gps_pos,
            "gps_vel": self.sigma_gps_vel,
            "airspeed": self.sigma_ias,
        }
        if not noise:
            levels = dict.fromkeys(levels, 0.0) | {"gps_pos": self.sigma_gps_pos_nn}
        return levels

    def bias(self, bias: bool) -> FloatArray:
        """The gyro bias (3,) [rad/s] applied: ``gyro_bias`` when ``bias``, zero otherwise (NB).

        Examples
        --------
        >>> SensorConfig().bias(bias=True), SensorConfig().bias(bias=False)
        (array([0.01 , 0.008, 0.011]), array([0., 0., 0.]))
        """
        return np.array(self.gyro_bias) if _flag("bias", bias) else np.zeros(3)

    def field_ned(self) -> FloatArray:
        """The earth field [G] in NED (:func:`uavtrack.models.earth.earth_field_ned`)."""
        return earth_field_ned(self.field_strength_g, self.field_dip_deg, self.declination_deg)

    def to_json(self) -> dict[str, Any]:
        """The configuration as plain JSON types (what :func:`json.dumps` writes; tuples as lists).

        ``FlightLog.meta`` keeps it; ``SensorConfig(**config.to_json())`` rebuilds the configuration.

        Examples
        --------
        >>> import json
        >>> data = SensorConfig().to_json()
        >>> json.loads(json.dumps(data)) == data and SensorConfig(**data) == SensorConfig()
        True
        """
        values = asdict(self)
        values["gyro_bias"] = list(self.gyro_bias)
        values["gps_dropouts"] = [list(window) for window in self.gps_dropouts]
        if not self.vane:  # a log without the vane keeps the meta of before
            for name in ("vane", "vane_noise_deg", "vane_bias_deg"):
                del values[name]
        return values

    def vane_sigma_bias(self, noise: bool, bias: bool) -> tuple[float, float]:
        """The vane's noise σ and bias [rad] applied in a case: ``vane_noise_deg`` with ``noise``, ``vane_bias_deg``
        with ``bias``, else 0.

        Examples
        --------
        >>> sigma, b = SensorConfig().vane_sigma_bias(noise=True, bias=False)
        >>> round(float(np.degrees(sigma)), 6), b
        (0.5, 0.0)
        """
        sigma = np.radians(self.vane_noise_deg) if _flag("noise", noise) else 0.0
        offset = np.radians(self.vane_bias_deg) if _flag("bias", bias) else 0.0
        return float(sigma), float(offset)

    def to_dict(self) -> dict[str, Any]:
        """Deprecated name of :meth:`to_json`."""
        warnings.warn("SensorConfig.to_dict() is deprecated; use to_json()", DeprecationWarning, stacklevel=2)
        return self.to_json()


# --------------------------------------------------------------------------------------------- readings


@dataclass(frozen=True)
class SensorReadings:
    """The sensor streams of one flight and case (docs/theory/nonlinear-flight.md); arrays read-only.

    Attributes
    ----------
    imu_index : numpy.ndarray (M,) of int
        Record rows of the IMU samples (magnetometer and pitot share them).
    imu_t, gyro, accel, mag_field, ias
        IMU times [s], gyro (M, 3) [rad/s], accelerometer (M, 3) [m/s²], magnetometer (M, 3) [G] and
        indicated airspeed (M,) [m/s].
    gps_index : numpy.ndarray (K,) of int
        Record rows of the delivered GPS epochs (dropouts removed).
    gps_t, lat_deg, lon_deg, alt_m, gps_vel_ned, tow, fix
        GPS epoch times [s], position, NED velocity (K, 3) [m/s], time of week [s] and fix quality.
    bias : numpy.ndarray (N, 3)
        The true gyro bias [rad/s] at every record sample.
    field_ned : numpy.ndarray (3,)
        The earth field [G] in NED.
    sigmas : dict
        The noise levels applied, keyed by :data:`SENSOR_STREAMS`.
    aos : numpy.ndarray (M,) or None
        The sideslip vane's reading at the IMU times [rad] (``None`` without ``SensorConfig.vane``).
    """

    imu_index: NDArray[np.intp]
    imu_t: FloatArray
    gyro: FloatArray
    accel: FloatArray
    mag_field: FloatArray
    ias: FloatArray
    gps_index: NDArray[np.intp]
    gps_t: FloatArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    alt_m: FloatArray
    gps_vel_ned: FloatArray
    tow: FloatArray
    fix: FloatArray
    bias: FloatArray
    field_ned: FloatArray
    sigmas: dict[str, float]
    aos: FloatArray | None = None

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if isinstance(value, np.ndarray):
                object.__setattr__(self, item.name, readonly(value, copy=False))  # locked in place, not copied


def _decimation(config_name: str, rate: float, record_rate: float) -> int:
    ratio = record_rate / rate
    steps = round(ratio)
    if steps < 1 or abs(ratio - steps) > _WHOLE_STEPS_RTOL * ratio:
        raise InvalidValueError(
            f"SensorConfig.{config_name} = {rate:g} Hz must be the record rate {record_rate:.6g} Hz over a whole "
            f"number of steps; got {ratio:.6g} steps"
        )
    return int(steps)


def sensor_streams(
    seed: int, *, noise: bool, bias: bool, wind: bool, repetition: int = 0
) -> dict[str, np.random.Generator]:
    """One independent generator per noise stream of :data:`SENSOR_STREAMS` (module docstring, "Randomness").

    Parameters
    ----------
    seed : int
        Root entropy of :class:`numpy.random.SeedSequence`, ``>= 0``.
    noise, bias, wind : bool
        The flags of the flight; :func:`stream_code` of them is the first spawn index.
    repetition : int
        Repetition (Monte Carlo seed index) within the case, ``>= 0``.

    Returns
    -------
    dict of str to numpy.random.Generator
        Stream ``SENSOR_STREAMS[k]`` comes from the spawn key ``(code, repetition, k)``, which equals
        ``SeedSequence(seed).spawn(8)[code].spawn(repetition + 1)[repetition].spawn(6)[k]``.

    Examples
    --------
    >>> streams = sensor_streams(7, noise=True, bias=False, wind=True)
    >>> list(streams) == list(SENSOR_STREAMS)
    True
    """
    code = stream_code(noise, bias, wind)
    root = whole_number("seed", seed)
    rep = whole_number("repetition", repetition)
    return {
        name: np.random.default_rng(np.random.SeedSequence(root, spawn_key=(code, rep, k)))
        for k, name in enumerate(SENSOR_STREAMS)
    }


def vane_stream(seed: int, *, noise: bool, bias: bool, wind: bool, repetition: int = 0) -> np.random.Generator:
    """The sideslip vane's noise generator: spawn key ``(code, repetition, 6)``, the first of :data:`OPTIONAL_STREAMS`
    after the six :data:`SENSOR_STREAMS` (module docstring, "Randomness"), independent of them.

    Examples
    --------
    >>> first = vane_stream(3, noise=True, bias=True, wind=False).standard_normal(2)
    >>> bool(np.array_equal(first, vane_stream(3, noise=True, bias=True, wind=False).standard_normal(2)))
    True
    """
    code = stream_code(noise, bias, wind)
    root = whole_number("seed", seed)
    rep = whole_number("repetition", repetition)
    k = len(SENSOR_STREAMS) + OPTIONAL_STREAMS.index("vane")
    return np.random.default_rng(np.random.SeedSequence(root, spawn_key=(code, rep, k)))


def _vane(record: FlightTruthRecord, imu: NDArray[np.intp], config: SensorConfig, *, noise: bool, bias: bool,
          wind: bool, seed: int, repetition: int) -> FloatArray | None:
    """The vane's sideslip at the IMU rows [rad], or ``None`` with the vane off."""
    if not config.vane:
        return None
    if record.beta is None:
        raise InvalidValueError("SensorConfig.vane needs the true sideslip FlightTruthRecord.beta; the record has none")
    sigma, offset = config.vane_sigma_bias(noise, bias)
    rng = vane_stream(seed, noise=noise, bias=bias, wind=wind, repetition=repetition)
    return record.beta[imu] + offset + _draw(rng, sigma, (imu.size,))


def _draw(rng: np.random.Generator, sigma: float, shape: tuple[int, ...]) -> FloatArray:
    """White noise of ``sigma``; the draw is made even for sigma 0 so the stream's use does not depend on it."""
    return sigma * rng.standard_normal(shape)


def simulate_sensors(
    record: FlightTruthRecord,
    *,
    config: SensorConfig | None = None,
    noise: bool,
    bias: bool,
    wind: bool,
    seed: int,
    repetition: int = 0,
) -> SensorReadings:
    """Sensor readings of a simulated flight in one estimator case (docs/theory/nonlinear-flight.md, sensors).

    Parameters
    ----------
    record : FlightTruthRecord
        The exact state at the simulator's rate.
    config : SensorConfig or None
        Rates, noise levels, biases, field, pitot scale, GPS dropouts; None: the defaults.
    noise : bool
        Sensor noise on; False (NN) keeps only the GPS position noise (``sigma_gps_pos_nn``).
    bias : bool
        Gyro bias on; False (NB) zeroes it.
    wind : bool
        Whether the flight had wind (W / NW). The wind is the record's; the flag only chooses the noise
        streams here.
    seed : int
        Root seed of the noise streams (:func:`sensor_streams`).
    repetition : int
        Repetition index within the case (the campaign's seeds).

    Returns
    -------
    SensorReadings

    Raises
    ------
    InvalidValueError
        A record that is not a :class:`FlightTruthRecord`, a config that is not a :class:`SensorConfig`, a
        rate that is not a whole number of record steps, a flag that is not a bool, a bad seed or repetition,
        or the vane on (``config.vane``) with a record without its true sideslip ``beta``.
    """
    if not isinstance(record, FlightTruthRecord):
        raise InvalidValueError(f"record must be a FlightTruthRecord; got {type(record).__name__}")
    if config is None:
        config = SensorConfig()
    if not isinstance(config, SensorConfig):
        raise InvalidValueError(f"config must be a SensorConfig or None; got {type(config).__name__}")
    streams = sensor_streams(seed, noise=noise, bias=bias, wind=wind, repetition=repetition)
    imu_step = _decimation("imu_rate_hz", config.imu_rate_hz, record.rate_hz)
    gps_step = _decimation("gps_rate_hz", config.gps_rate_hz, record.rate_hz)
    sigma = config.sigmas(noise)

    bias_value = config.bias(bias)
    on = np.ones(record.size, dtype=bool) if config.gyro_bias_step_s is None else record.t >= config.gyro_bias_step_s
    bias_truth = np.where(on[:, None], bias_value, 0.0)

    imu = np.arange(0, record.size, imu_step)
    m = imu.size
    field_n = config.field_ned()
    r_nb = rotation_body_to_ned(record.q_wxyz[imu])
    gyro = record.omega_body[imu] + bias_truth[imu] + _draw(streams["gyro"], sigma["gyro"], (m, 3))
    accel = record.specific_force_body[imu] + _draw(streams["accel"], sigma["accel"], (m, 3))
    mag = np.einsum("nji,j->ni", r_nb, field_n) + _draw(streams["mag"], sigma["mag"], (m, 3))
    ias_noise = _draw(streams["airspeed"], sigma["airspeed"], (m,))
    ias = np.maximum(record.airspeed[imu] / config.pitot_scale + ias_noise, 0.0)

    ticks = np.arange(0, record.size, gps_step)
    pos = record.pos_ned[ticks] + _draw(streams["gps_pos"], sigma["gps_pos"], (ticks.size, 3))
    vel = record.vel_ned[ticks] + _draw(streams["gps_vel"], sigma["gps_vel"], (ticks.size, 3))
    gps_t = record.t[ticks]
    keep = np.ones(ticks.size, dtype=bool)
    for start, duration in config.gps_dropouts:
        keep &= ~((gps_t >= start) & (gps_t < start + duration))
    lat, lon, alt = ned_to_geodetic(pos[keep], record.origin)
    return SensorReadings(
        imu_index=imu,
        imu_t=record.t[imu],
        gyro=gyro,
        accel=accel,
        mag_field=mag,
        ias=ias,
        gps_index=ticks[keep],
        gps_t=gps_t[keep],
        lat_deg=lat,
        lon_deg=lon,
        alt_m=alt,
        gps_vel_ned=vel[keep],
        tow=config.gps_tow0_s + gps_t[keep],
        fix=np.full(int(keep.sum()), GPS_FIX_3D),
        bias=bias_truth,
        field_ned=field_n,
        sigmas=sigma,
        aos=_vane(record, imu, config, noise=noise, bias=bias, wind=wind, seed=seed, repetition=repetition),
    )
