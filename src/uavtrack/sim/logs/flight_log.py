"""Pack a simulated flight into a :class:`~uavtrack.estimation.logs.types.FlightLog`
(docs/theory/nonlinear-flight.md, output).

:func:`sensor_log` runs the sensor models of :mod:`uavtrack.models.flight.sensors` on a
:class:`~uavtrack.models.flight.sensors.FlightTruthRecord` and returns the log structure that the real-log
readers produce (docs/theory/attitude-filters.md, flight logs), so that the estimators run identically on both:

* ``imu``, ``mag`` (gauss) and ``air`` (IAS) at the IMU rate; ``gps`` at the GPS rate, with time of week and
  fix; ``throttle`` (the normalized command, 1 = full) at the IMU times when it is given; with the sideslip
  vane on (``SensorConfig.vane``), ``air.aos``: the vane's sideslip [rad] at the IMU times;
* ``truth`` at the record rate: attitude, gyro bias, wind, NED position and velocity, true airspeed and the
  on-ground flag; ``reference``: the true attitude at the IMU times, label ``"truth"``, valid throughout;
* ``extras``: the surface and throttle commands given by the caller, each with its own time base;
* ``events``: the flight-phase times given by the caller (``liftoff``, ``touchdown``, ``stop``);
* ``meta``: ``source`` "uavtrack fly", ``reader`` "sensor_log", the case label, seed and repetition, the sensor
  configuration, the applied noise levels and bias, the GPS origin, ``declination_deg`` and ``notes``; with the
  vane, ``vane`` (its applied noise and bias in rad) and ``"vane"`` in ``noise_streams``.

The noise, bias and wind are plain flags here; the campaign's case names (``"N/NB/W"``, thesis Section 4.5)
are parsed one layer up, in :mod:`uavtrack.experiments.fly.cases`, which passes the flags and the label down.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import finite_number
from ...errors import DimensionError, InvalidValueError
from ...estimation.logs.types import (
    AirStream,
    FlightLog,
    GpsStream,
    ImuStream,
    MagStream,
    ReferenceStream,
    ThrottleStream,
    TimedChannel,
    TruthStream,
)
from ...models.flight.sensors import (
    OPTIONAL_STREAMS,
    SENSOR_STREAMS,
    FlightTruthRecord,
    SensorConfig,
    simulate_sensors,
    stream_code,
)

__all__ = ["FLY_SOURCE", "WIND_CALM_MPS", "flags_label", "sensor_log"]

FLY_SOURCE = "uavtrack fly"
"""``FlightLog.meta["source"]`` of a simulated flight."""

WIND_CALM_MPS = 1e-6
"""A record whose wind never exceeds this [m/s] is calm (the NW cases); a W case needs more somewhere."""


def _throttle(value: ArrayLike | None, record: FlightTruthRecord) -> np.ndarray | None:
    if value is None:
        return None
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"throttle must be a numeric (N,) array of commands in [0, 1]; got {value!r}") from exc
    if array.shape != (record.size,):
        raise DimensionError(
            f"throttle must be (N,) = ({record.size},), one normalized command per record sample; got shape "
            f"{array.shape}"
        )
    bad = ~np.isfinite(array) | (array < 0.0) | (array > 1.0)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InvalidValueError(
            f"throttle must be a normalized command in [0, 1] (1 = full); throttle[{k}] = {array[k]}"
        )
    return array


def _commands(value: Mapping[str, Any] | None) -> dict[str, TimedChannel]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise InvalidValueError(f"commands must be a mapping name -> TimedChannel or (t, value); got {value!r}")
    channels = {}
    for name, channel in value.items():
        if not isinstance(name, str) or not name:
            raise InvalidValueError(f"commands: every name must be a non-empty string; got {name!r}")
        if not isinstance(channel, TimedChannel):
            try:
                t, samples = channel
            except (TypeError, ValueError) as exc:
                raise InvalidValueError(
                    f"commands[{name!r}] must be a TimedChannel or a (t, value) pair; got {type(channel).__name__}"
                ) from exc
            channel = TimedChannel(np.asarray(t, dtype=float), np.asarray(samples, dtype=float))
        if not np.all(np.isfinite(channel.value)):
            raise InvalidValueError(f"commands[{name!r}].value must be finite")
        channels[name] = channel
    return channels


def _events(value: Mapping[str, Any] | None) -> dict[str, float]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise InvalidValueError(f"events must be a mapping name -> time in s; got {value!r}")
    events = {}
    for name, time in value.items():
        if not isinstance(name, str) or not name:
            raise InvalidValueError(f"events: every name must be a non-empty string; got {name!r}")
        events[name] = finite_number(f"events[{name!r}]", time, "a time in s")
    return events


def flags_label(noise: bool, bias: bool, wind: bool) -> str:
    """The default ``meta["case"]`` of :func:`sensor_log`: the three flags in words.

    Examples
    --------
    >>> flags_label(noise=True, bias=False, wind=True)
    'noise on, bias off, wind on'
    """
    stream_code(noise, bias, wind)  # checks that they are bools
    return ", ".join(f"{name} {'on' if flag else 'off'}" for name, flag in (("noise", noise), ("bias", bias),
                                                                          ("wind", wind)))


def _check_wind(wind: bool, who: str, record: FlightTruthRecord) -> float:
    """``who`` names the case ("case N/NB/W says ...") or the flags ("the flags (...) say ...")."""
    peak = float(np.max(np.linalg.norm(record.wind_ned, axis=1)))
    says = f"{who} says" if who.startswith("case ") else f"{who} say"
    if not wind and peak > WIND_CALM_MPS:
        raise InvalidValueError(
            f"{says} no wind (NW, wind=False), but record.wind_ned reaches {peak:.6g} m/s; fly it without wind or "
            "pass wind=True (a W case)"
        )
    if wind and peak <= WIND_CALM_MPS:
        raise InvalidValueError(
            f"{says} wind (W, wind=True), but record.wind_ned is calm (at most {peak:.3g} m/s); fly it with wind or "
            "pass wind=False (an NW case)"
        )
    return peak


def sensor_log(
    record: FlightTruthRecord,
    *,
    noise: bool,
    bias: bool,
    wind: bool,
    seed: int,
    label: str | None = None,
    config: SensorConfig | None = None,
    repetition: int = 0,
    throttle: ArrayLike | None = None,
    commands: Mapping[str, TimedChannel | tuple[ArrayLike, ArrayLike]] | None = None,
    events: Mapping[str, float] | None = None,
    notes: str = "",
) -> FlightLog:
    """The flight log of a simulated flight in one estimator case (docs/theory/nonlinear-flight.md, output).

    Parameters
    ----------
    record : FlightTruthRecord
        The exact state at the simulator's rate (200 Hz for JSBSim).
    noise : bool
        Sensor noise on; False (NN, thesis Sec. 4.5) keeps only the GPS position noise.
    bias : bool
        Gyro bias on; False (NB) zeroes it.
    wind : bool
        Whether the flight had wind (W / NW); must agree with the record's wind (:data:`WIND_CALM_MPS`).
    seed : int
        Root seed of the noise streams (:func:`uavtrack.models.flight.sensors.sensor_streams`).
    label : str or None
        The case name written to ``meta["case"]`` and the notes (the fly campaign passes ``"N/NB/W"`` and so
        on); None: :func:`flags_label` of the flags.
    config : SensorConfig or None
        Sensor rates, noise levels, bias (and its step time for B-late), earth field, pitot scale and GPS
        dropouts; None: the defaults of docs/theory/nonlinear-flight.md (sensors).
    repetition : int
        Repetition index within the case (the campaign's seeds 0-4).
    throttle : array_like (N,) or None
        The normalized throttle command (1 = full) held at each record sample; sampled at the IMU times into
        ``log.throttle``. None: the log has no throttle stream.
    commands : mapping or None
        Surface and throttle commands for ``log.extras``: name -> :class:`TimedChannel` or ``(t, value)``.
    events : mapping or None
        Flight-phase event times [s]: ``liftoff``, ``touchdown``, ``stop`` (any finite times are kept).
    notes : str
        Free text for ``meta["notes"]`` (after the generated description).

    Returns
    -------
    FlightLog

    Raises
    ------
    InvalidValueError, DimensionError
        A bad argument (the message names it), a wind that contradicts the case, and every error of
        :func:`uavtrack.models.flight.sensors.simulate_sensors`.
    """
    if not isinstance(record, FlightTruthRecord):
        raise InvalidValueError(f"record must be a FlightTruthRecord; got {type(record).__name__}")
    config = SensorConfig() if config is None else config
    stream_code(noise, bias, wind)  # the flags must be bools
    case_label = flags_label(noise, bias, wind) if label is None else label
    if not isinstance(case_label, str):
        raise InvalidValueError(f"label must be a string or None; got {type(case_label).__name__}")
    who = f"the flags ({case_label})" if label is None else f"case {case_label}"
    peak_wind = _check_wind(wind, who, record)
    throttle_value = _throttle(throttle, record)
    extras = _commands(commands)
    event_times = _events(events)
    if not isinstance(notes, str):
        raise InvalidValueError(f"notes must be a string; got {type(notes).__name__}")
    readings = simulate_sensors(record, config=config, noise=noise, bias=bias, wind=wind, seed=seed,
                                repetition=repetition)

    imu = readings.imu_index
    truth = TruthStream(
        t=record.t,
        q_wxyz=record.q_wxyz,
        bias=readings.bias,
        wind_ned=record.wind_ned,
        pos_ned=record.pos_ned,
        vel_ned=record.vel_ned,
        airspeed=record.airspeed,
        on_ground=record.on_ground,
    )
    applied_bias = config.bias(bias)
    description = (
        f"uavtrack fly sensors (docs/theory/nonlinear-flight.md), case {case_label}, seed {int(seed)}, repetition "
        f"{int(repetition)}: IMU, magnetometer and pitot at {config.imu_rate_hz:g} Hz, GPS at {config.gps_rate_hz:g} "
        f"Hz, truth at the record rate {record.rate_hz:.6g} Hz"
    )
    meta: dict[str, Any] = {
        "source": FLY_SOURCE,
        "reader": "sensor_log",
        "case": case_label,
        "seed": int(seed),
        "repetition": int(repetition),
        "noise_streams": list(SENSOR_STREAMS),
        "sensor_config": config.to_json(),
        "applied_sigmas": dict(readings.sigmas),
        "applied_gyro_bias": [float(x) for x in applied_bias],
        "bias_step_time": config.gyro_bias_step_s,
        "pitot_scale": config.pitot_scale,
        "gps_origin": [record.origin_lat_deg, record.origin_lon_deg, record.origin_alt_m],
        "declination_deg": config.declination_deg,
        "mag_unit": "G",
        "record_rate_hz": record.rate_hz,
        "wind_peak_mps": peak_wind,
        "notes": f"{description}. {notes}".strip() if notes else description,
    }
    if config.vane:
        sigma_vane, bias_vane = config.vane_sigma_bias(noise, bias)
        meta["noise_streams"] = [*SENSOR_STREAMS, *OPTIONAL_STREAMS]
        meta["vane"] = {"sigma_rad": sigma_vane, "bias_rad": bias_vane, "unit": "rad",
                        "model": "air.aos = beta + bias + noise, beta = asin(v_air / V_a) (true, JSBSim)"}
    return FlightLog(
        imu=ImuStream(readings.imu_t, readings.gyro, readings.accel),
        mag=MagStream(readings.imu_t, readings.mag_field, "G"),
        gps=GpsStream(
            t=readings.gps_t,
            lat_deg=readings.lat_deg,
            lon_deg=readings.lon_deg,
            alt_m=readings.alt_m,
            vel_ned=readings.gps_vel_ned,
            tow=readings.tow,
            fix=readings.fix,
        ),
        air=AirStream(readings.imu_t, readings.ias, "IAS", aos=readings.aos),
        throttle=None if throttle_value is None else ThrottleStream(readings.imu_t, throttle_value[imu]),
        reference=ReferenceStream(readings.imu_t, record.q_wxyz[imu], np.ones(imu.size, dtype=bool), "truth"),
        truth=truth,
        extras=extras,
        events=event_times,
        meta=meta,
    )
