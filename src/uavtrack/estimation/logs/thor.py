"""Reader of the UMN "Thor" flight logs and their preparation recipe (docs/theory/attitude-filters.md, Thor).

:func:`read_umn_thor` translates the file into uavtrack conventions (raw gyro and accelerometer,
magnetometer in FRD, GPS epochs, mode-selected throttle, onboard reference); :func:`prepare_thor`
applies the choices of that recipe that depend on the flight (hard-iron fit window, start time, the
in-air window of the reference). ``read_log(path, "thor")`` returns both applied.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path
from typing import Any, ClassVar, Protocol, TypeVar

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.conventions import euler_to_quaternion
from uavtrack.errors import LogFormatError

from .types import (
    AirStream,
    FlightLog,
    GpsStream,
    ImuStream,
    MagStream,
    ReferenceStream,
    ThrottleStream,
    TimedChannel,
)
from .utils import (
    HardIronFitWarning,
    as_channel,
    as_time,
    check_accel_units,
    check_gyro_units,
    fit_hard_iron,
    get_channel,
    gps_epochs,
    hard_iron_fit_problem,
    load_mat,
    require_file,
    sha256_of,
    zero_rows_to_nan,
)

__all__ = ["THOR_FIT_WINDOW", "THOR_REFERENCE_WINDOW", "THOR_T_START", "prepare_thor", "read_umn_thor"]

THOR_FIT_WINDOW = (213.0, 380.0)
"""Hard-iron fit window in s, take-off to mid-flight (Thor preparation step 2)."""

THOR_REFERENCE_WINDOW = (215.0, 579.0)
"""Where the onboard attitude is a reference: in the air, after GPS/INS yaw converged (preparation step 7)."""

THOR_T_START = 1.0
"""First sample time kept by :func:`prepare_thor`, so that the init window is 1-11 s (preparation step 6)."""

THOR_EVENTS = {"liftoff": 213.0, "touchdown": 579.5}
"""Flight-phase times from the data README's timeline (lift-off ≈ 213 s, touchdown ≈ 579-580 s)."""

_SURFACES = ("de", "da_l", "da_r", "dr")
_MIN_FIT_SAMPLES = 4
"""Fewest magnetometer samples a sphere fit (four unknowns) needs."""


class _Stream(Protocol):
    """What the stream dataclasses share: a dataclass with a time vector ``t``."""

    __dataclass_fields__: ClassVar[dict[str, Any]]

    @property
    def t(self) -> FloatArray: ...


_S = TypeVar("_S", bound=_Stream)


def _fields(path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    mat = load_mat(path, "UMN Thor", struct_as_record=False, squeeze_me=True)
    data = get_channel(mat, "flight_data", str(path))
    if not hasattr(data, "_fieldnames"):
        raise LogFormatError(f"{path}: expected 'flight_data' to be a struct, found {type(data).__name__}")
    channels = {name: getattr(data, name) for name in data._fieldnames}
    info_struct = mat.get("flight_info")
    info: dict[str, Any] = {}
    if info_struct is not None and hasattr(info_struct, "_fieldnames"):
        info = {name: _plain(getattr(info_struct, name)) for name in info_struct._fieldnames}
    return channels, info


def _plain(value: Any) -> Any:
    """A JSON-serializable copy of a ``flight_info`` entry."""
    if isinstance(value, np.generic):
        return value.item()
    return value if isinstance(value, str | int | float) else str(value)


def read_umn_thor(path: str | Path, *, add_onboard_bias: bool = True) -> FlightLog:
    """Read a UMN UAV Lab flight log (Thor flight 75 layout) into a :class:`FlightLog`.

    Loads with ``scipy.io.loadmat(..., struct_as_record=False, squeeze_me=True)`` and applies:

    * gyro = (p, q, r) + (p_bias, q_bias, r_bias) and accelerometer = (ax, ay, az) + the accelerometer
      biases when ``add_onboard_bias`` (the logged channels have the onboard estimate removed, which
      only starts at 24.8 s; preparation step 1);
    * magnetometer in body FRD = (hx, −hy, −hz), in gauss, *without* hard-iron correction (that is
      :func:`prepare_thor`);
    * all-zero accelerometer and magnetometer rows (sample 0) become NaN, so the filter flags them
      (``ACC_INVALID``, ``MAG_INVALID``);
    * GPS epochs where ``GPS_TOW`` changes (the first change is the first fix, at about 22 s); rows are
      kept as read, placeholders included, with ``tow``; validity is the filter's job (thesis Section 4.2);
    * throttle = ``dthr_in`` where ``mode`` = 1 (manual) and ``dthr`` otherwise (take-off test, thesis Section 4.2);
    * air: ``ias`` of kind IAS with ``aoa``/``aos``;
    * reference: the onboard ``phi theta psi``, valid where ``navValid`` = 0;
    * extras: ``gyro_bias_onboard`` and ``accel_bias_onboard`` (N, 3), ``aoa``, ``aos``,
      ``autopilot_mode``, and the surface commands ``de da_l da_r dr`` selected by mode like the
      throttle (pilot ``*_in`` in mode 1, computer output otherwise; signs as logged).

    Parameters
    ----------
    path
        The ``.mat`` file.
    add_onboard_bias
        Add the onboard bias estimates back to the logged gyro and accelerometer (the raw sensors).

    Returns
    -------
    FlightLog
        Every stream on the 50 Hz ``time`` base except GPS (one row per epoch).

    Raises
    ------
    LogFormatError
        A missing file or channel, or a malformed channel (malformed-log checks, docs/theory/attitude-filters.md).
    """
    source = require_file(path)
    channels, info = _fields(source)
    t = as_time("flight_data.time", get_channel(channels, "time", "flight_data"))
    n = t.size

    def channel(name: str) -> FloatArray:
        return as_channel(f"flight_data.{name}", get_channel(channels, name, "flight_data"), n)

    def triple(names: tuple[str, str, str]) -> FloatArray:
        return np.column_stack([channel(name) for name in names])

    gyro_bias = triple(("p_bias", "q_bias", "r_bias"))
    accel_bias = triple(("ax_bias", "ay_bias", "az_bias"))
    gyro = triple(("p", "q", "r"))
    accel = triple(("ax", "ay", "az"))
    if add_onboard_bias:
        gyro = gyro + gyro_bias
        accel = accel + accel_bias
    accel = zero_rows_to_nan(accel)
    check_accel_units("flight_data.ax/ay/az", accel)
    check_gyro_units("flight_data.p/q/r", gyro, accel)
    hx, hy, hz = channel("hx"), channel("hy"), channel("hz")
    mag = zero_rows_to_nan(np.column_stack([hx, -hy, -hz]))

    tow = channel("GPS_TOW")
    lat, lon, alt = channel("lat"), channel("lon"), channel("alt")
    vel = triple(("vn", "ve", "vd"))
    epochs = gps_epochs(t, tow, lat, lon, alt, vel, include_first=False)
    gps = GpsStream(
        t=t[epochs], lat_deg=lat[epochs], lon_deg=lon[epochs], alt_m=alt[epochs], vel_ned=vel[epochs], tow=tow[epochs]
    )

    mode = channel("mode")
    manual = mode == 1
    throttle = ThrottleStream(t=t, value=np.where(manual, channel("dthr_in"), channel("dthr")))
    aoa, aos = channel("aoa"), channel("aos")
    air = AirStream(t=t, speed=channel("ias"), kind="IAS", aoa=aoa, aos=aos)
    q_ref = euler_to_quaternion(channel("phi"), channel("theta"), channel("psi"))
    reference = ReferenceStream(t=t, q_wxyz=q_ref, valid=channel("navValid") == 0, label="onboard")

    extras = {
        "gyro_bias_onboard": TimedChannel(t=t, value=gyro_bias),
        "accel_bias_onboard": TimedChannel(t=t, value=accel_bias),
        "aoa": TimedChannel(t=t, value=aoa),
        "aos": TimedChannel(t=t, value=aos),
        "autopilot_mode": TimedChannel(t=t, value=mode),
    }
    for surface in _SURFACES:
        extras[surface] = TimedChannel(t=t, value=np.where(manual, channel(f"{surface}_in"), channel(surface)))

    meta: dict[str, Any] = {
        "source": str(source),
        "sha256": sha256_of(source),
        "reader": "read_umn_thor",
        "format": "thor",
        "declination_deg": 0.0,
        "gyro_range": None,
        "accel_range": None,
        "mag_unit": "G",
        "add_onboard_bias": add_onboard_bias,
        "flight_info": info,
        "notes": [
            "gyro/accel = logged + onboard bias" if add_onboard_bias else "gyro/accel as logged (onboard bias removed)",
            "mag FRD = (hx, -hy, -hz), no hard-iron correction",
            "GPS epochs where GPS_TOW changes; rows before the first fix carry placeholders",
            "throttle and surface commands: *_in where mode == 1, computer output otherwise",
            "reference valid where navValid == 0",
        ],
    }
    return FlightLog(
        imu=ImuStream(t=t, gyro=gyro, accel=accel),
        mag=MagStream(t=t, field=mag, unit="G"),
        gps=gps,
        air=air,
        throttle=throttle,
        reference=reference,
        extras=extras,
        meta=meta,
    )


def _from(stream: _S, t0: float) -> _S:
    """The samples of a stream dataclass at ``t >= t0`` (every array with one row per sample is cut)."""
    t = np.asarray(stream.t)
    keep = t >= t0
    changes: dict[str, Any] = {}
    for item in dataclasses.fields(stream):
        value = getattr(stream, item.name)
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == t.size:
            changes[item.name] = value[keep]
    return dataclasses.replace(stream, **changes)


def prepare_thor(
    log: FlightLog,
    *,
    fit_window: tuple[float, float] = THOR_FIT_WINDOW,
    t_start: float = THOR_T_START,
    reference_window: tuple[float, float] = THOR_REFERENCE_WINDOW,
) -> FlightLog:
    """Apply the Thor preparation (docs/theory/attitude-filters.md) to a log from :func:`read_umn_thor`.

    1. Hard iron: fit a sphere (:func:`~uavtrack.estimation.logs.utils.fit_hard_iron`) to the
       magnetometer samples in ``fit_window`` and subtract its centre from every sample (preparation step 2;
       the swapped fit of that step is ``fit_window=(380.0, 579.0)``).
    2. Start: drop every sample before ``t_start`` in every stream, so the init window is 1-11 s (step 6).
    3. Reference: valid only where ``navValid`` = 0 *and* inside ``reference_window`` (step 7).
    4. Events ``liftoff`` and ``touchdown`` from the data README's timeline.

    Parameters
    ----------
    log
        The output of :func:`read_umn_thor` (not yet prepared).
    fit_window
        Hard-iron fit window in s, inclusive.
    t_start
        First time kept, in s.
    reference_window
        Times in s, inclusive, where the onboard attitude counts as a reference.

    Returns
    -------
    FlightLog
        The prepared log; ``meta`` gains ``hard_iron_offset`` (G), ``hard_iron_radius``,
        ``hard_iron_residual``, ``hard_iron_samples``, ``hard_iron_problem`` (None, or why the fit does not
        look like the Earth's field), ``fit_window``, ``t_start`` and ``reference_window``.

    Raises
    ------
    LogFormatError
        If the log was already prepared, or the fit window holds too few samples (the message names the
        window and the span of the log's magnetometer).

    Warns
    -----
    HardIronFitWarning
        The fitted radius is not an Earth field magnitude or the residual is large
        (:func:`~uavtrack.estimation.logs.utils.hard_iron_fit_problem`).
    """
    if "hard_iron_offset" in log.meta:
        raise LogFormatError("prepare_thor: expected an unprepared log, found meta['hard_iron_offset'] already set")
    lo, hi = (float(v) for v in fit_window)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise LogFormatError(f"hard-iron fit window: expected T0 < T1 in s, found {lo:g}-{hi:g}")
    in_window = (log.mag.t >= lo) & (log.mag.t <= hi)
    usable = int(np.count_nonzero(in_window & np.all(np.isfinite(log.mag.field), axis=1)))
    if usable < _MIN_FIT_SAMPLES:
        span = f"{log.mag.t[0]:.6g}-{log.mag.t[-1]:.6g} s" if log.mag.t.size else "no samples"
        raise LogFormatError(
            f"hard-iron fit window {lo:g}-{hi:g} s: expected at least {_MIN_FIT_SAMPLES} finite magnetometer "
            f"samples in it, found {usable}; the log's magnetometer spans {span}: choose a window inside it"
        )
    offset, radius, residual = fit_hard_iron(log.mag.field, in_window)
    problem = hard_iron_fit_problem(radius, residual, log.mag.unit)
    if problem is not None:
        warnings.warn(
            f"hard-iron fit on {lo:g}-{hi:g} s ({usable} samples): {problem}: the magnetometer is disturbed in "
            "the fit window (a spike, a nearby current), so headings will be off; fit on another window",
            HardIronFitWarning,
            stacklevel=2,
        )
    mag = dataclasses.replace(log.mag, field=log.mag.field - offset)

    reference = log.reference
    if reference is not None:
        r0, r1 = (float(v) for v in reference_window)
        valid = reference.valid & (reference.t >= r0) & (reference.t <= r1)
        reference = _from(dataclasses.replace(reference, valid=valid), t_start)

    meta = dict(log.meta)
    meta.update(
        {
            "hard_iron_offset": [float(v) for v in offset],
            "hard_iron_radius": radius,
            "hard_iron_residual": residual,
            "hard_iron_samples": usable,
            "hard_iron_problem": problem,
            "fit_window": [lo, hi],
            "t_start": float(t_start),
            "reference_window": [float(v) for v in reference_window],
            "notes": [
                *log.meta.get("notes", []),
                f"hard-iron offset from a sphere fit on {lo:g}-{hi:g} s subtracted from every mag sample",
                f"samples before {t_start:g} s dropped",
                f"reference valid only on {reference_window[0]:g}-{reference_window[1]:g} s",
            ],
        }
    )
    return FlightLog(
        imu=_from(log.imu, t_start),
        mag=_from(mag, t_start),
        gps=_from(log.gps, t_start),
        air=None if log.air is None else _from(log.air, t_start),
        throttle=None if log.throttle is None else _from(log.throttle, t_start),
        reference=reference,
        truth=None if log.truth is None else _from(log.truth, t_start),
        extras={name: _from(channel, t_start) for name, channel in log.extras.items()},
        events={**THOR_EVENTS, **log.events},
        meta=meta,
    )
