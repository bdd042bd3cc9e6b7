"""Alignment of a flight log to the IMU steps that the filter loop consumes (thesis Sections 4.2-4.3).

Each non-IMU sample is attached to the first IMU step at or after its time stamp (GPS shifted by
``gps_delay_s``). Air data and throttle are held (the latest sample at or before the step). GPS validity
is judged once per epoch: the range check and the frozen-receiver check of thesis
Section 4.2 (MODE 3 to MODE 4 switching).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.errors import InvalidValueError, LogFormatError
from uavtrack.estimation.logs.types import FlightLog

from .step import GPS_INVALID, GPS_NONE, GPS_STALE, GPS_VALID

__all__ = ["MAX_GPS_SPEED", "PreparedSamples", "check_imu_time", "gps_validity", "prepare_samples", "usable_imu_steps"]

MAX_GPS_SPEED = 100.0
"""GPS epochs at or above this ground speed (m/s) are judged invalid (implausible)."""
_GOOD_FIX = 3


@dataclass(frozen=True)
class PreparedSamples:
    """Per-IMU-step arrays of one log (NaN where a step has no such sample)."""

    t: FloatArray
    gyro: FloatArray
    accel: FloatArray
    mag: FloatArray
    mag_new: np.ndarray
    ias: FloatArray
    throttle: FloatArray
    sideslip: FloatArray
    gps_code: np.ndarray
    gps_vel: FloatArray
    force_mode: np.ndarray
    gps_epoch_times: FloatArray


def gps_validity(log: FlightLog) -> np.ndarray:
    """Per-epoch GPS code: valid, invalid (range or fix check) or stale (position frozen) (thesis Section 4.2)."""
    gps = log.gps
    n = gps.t.size
    finite = (
        np.isfinite(gps.lat_deg) & np.isfinite(gps.lon_deg) & np.isfinite(gps.alt_m) & np.isfinite(gps.vel_ned).all(1)
    )
    with np.errstate(invalid="ignore"):
        in_range = (np.abs(gps.lat_deg) <= 90.0) & (np.abs(gps.lon_deg) <= 180.0)
        in_range &= np.linalg.norm(np.nan_to_num(gps.vel_ned, nan=np.inf), axis=1) < MAX_GPS_SPEED
    fix = gps.fix if gps.fix is not None else np.full(n, np.nan)
    good_fix = ~np.isfinite(fix) | (fix >= _GOOD_FIX)
    moved = np.ones(n, dtype=bool)
    if n > 1:
        moved[1:] = (gps.lat_deg[1:] != gps.lat_deg[:-1]) | (gps.lon_deg[1:] != gps.lon_deg[:-1])
    code = np.full(n, GPS_INVALID, dtype=np.int64)
    ok = finite & in_range & good_fix
    code[ok & moved] = GPS_VALID
    code[ok & ~moved] = GPS_STALE
    return code


def usable_imu_steps(t: FloatArray) -> np.ndarray:
    """Which IMU time stamps the filter loop uses: each one later than every earlier one.

    The loop skips a step whose time does not increase on the last step it used (``TIME_NONMONOTONIC``);
    this mask is that rule applied to the whole vector.

    Parameters
    ----------
    t : FloatArray
        IMU time stamps (N,) in s.

    Returns
    -------
    numpy.ndarray
        Boolean (N,), True for the steps the loop runs.

    Examples
    --------
    >>> usable_imu_steps(np.array([0.0, 0.1, 0.1, 0.05, 0.2])).tolist()
    [True, True, False, False, True]
    """
    times = np.asarray(t, dtype=float)
    out = np.zeros(times.size, dtype=bool)
    if times.size:
        out[0] = True
        out[1:] = times[1:] > np.maximum.accumulate(times)[:-1]
    return out


def check_imu_time(t: FloatArray, *, init_s: float, channel: str = "imu.t") -> None:
    """Raise unless the IMU time stamps give the filter at least the ``init_s`` seconds mode 1 averages over.

    A reversed or constant time vector leaves the filter one usable step, so it would estimate
    nothing: mode 1 (standing before take-off, thesis Chapter 4) never ends.

    Parameters
    ----------
    t : FloatArray
        IMU time stamps (N,) in s.
    init_s : float
        The mode-1 averaging window of the configuration, in s.
    channel : str
        The time channel's name for the message (``"IMUtime"``, ``"imu.t"``...).

    Raises
    ------
    LogFormatError
        Fewer than two usable steps, or usable steps spanning less than ``init_s``; the message names
        ``channel``, how many stamps are usable and what is wrong with the others.
    """
    times = np.asarray(t, dtype=float)
    usable = usable_imu_steps(times)
    kept = times[usable]
    span = float(kept[-1] - kept[0]) if kept.size else 0.0
    if kept.size >= 2 and span >= init_s:
        return
    steps = np.diff(times)
    need = f"the initialization needs increasing time stamps over at least init_s = {init_s:g} s"
    if times.size < 2:
        found = f"found {times.size} time stamp{'' if times.size == 1 else 's'}"
    elif np.all(steps == 0.0):
        found = f"found {times.size} equal time stamps ({times[0]:.6g} s: constant)"
    elif np.all(steps <= 0.0):
        found = f"found {times.size} time stamps decreasing from {times[0]:.6g} to {times[-1]:.6g} s (reversed?)"
    else:
        skipped = int(np.count_nonzero(~usable))
        found = (f"found {int(usable.sum())} of {times.size} stamps usable, spanning {span:.6g} s"
                 + (f" ({skipped} do not increase on the one before)" if skipped else ""))
    head = "no usable IMU samples" if kept.size < 2 else "too few IMU samples for the initialization"
    raise LogFormatError(f"{channel}: {head}: {need}; {found}")


def _attach(t_imu: FloatArray, t_other: FloatArray) -> np.ndarray:
    """Index of the first IMU step at or after each time (``t_imu.size`` when after the last)."""
    return np.searchsorted(t_imu, t_other, side="left")


def _held(t_imu: FloatArray, t_other: FloatArray, values: FloatArray) -> FloatArray:
    """The latest value at or before each IMU step (NaN before the first)."""
    index = np.searchsorted(t_other, t_imu, side="right") - 1
    out = np.full(t_imu.size, np.nan)
    have = index >= 0
    out[have] = values[index[have]]
    return out


def _pair(name: str, entry: Any, expected: str) -> tuple[float, float]:
    """One ``(a, b)`` entry of ``name`` as two floats; a malformed entry raises :class:`InvalidValueError`."""
    try:
        first, second = entry
        return float(first), float(second)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name}: expected {expected}, found {entry!r}") from exc


def _check_intervals(name: str, intervals: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    expected = "(t0, t1) pairs in s with t0 < t1"
    checked = []
    for pair in intervals:
        t0, t1 = _pair(name, pair, expected)
        if not (np.isfinite(t0) and np.isfinite(t1)) or t1 <= t0:
            raise InvalidValueError(f"{name}: expected {expected}, found {pair!r}")
        checked.append((t0, t1))
    return checked


def _forced_modes(t: FloatArray, force_modes: Sequence[tuple[float, int]] | None) -> np.ndarray:
    out = np.zeros(t.size, dtype=np.int64)
    if not force_modes:
        return out
    expected = "(t_s, mode) pairs with mode in 2..5 (0 = automatic)"
    schedule = []
    for entry in force_modes:
        t0, mode = _pair("force_modes", entry, expected)
        if not np.isfinite(t0) or mode not in (0.0, 2.0, 3.0, 4.0, 5.0):
            raise InvalidValueError(f"force_modes: expected {expected}, found {entry!r}")
        schedule.append((t0, int(mode)))
    for t0, mode in sorted(schedule):
        out[t >= t0] = mode
    return out


def prepare_samples(
    log: FlightLog,
    *,
    gps_delay_s: float = 0.0,
    t_start: float | None = None,
    t_end: float | None = None,
    drop_gps: Sequence[tuple[float, float]] | None = None,
    force_modes: Sequence[tuple[float, int]] | None = None,
    strict: bool = False,
) -> PreparedSamples:
    """Attach every stream of ``log`` to its IMU steps (docs/theory/attitude-filters.md, whole-log runner).

    Parameters
    ----------
    log : FlightLog
        The log; IMU ``t`` (N,), ``gyro`` and ``accel`` (N, 3), and the other streams on their own time bases.
    gps_delay_s : float, default 0.0
        Shift of the GPS time stamps, s (``AttitudeEKFConfig.gps_delay_s``).
    t_start, t_end : float, optional
        Window of IMU time stamps to keep, s.
    drop_gps : sequence of (float, float) pairs, optional
        ``(t0, t1)`` intervals whose GPS epochs are removed (target T8).
    force_modes : sequence of (float, int) pairs, optional
        ``(t_s, mode)`` pairs: from ``t_s`` on, the mode is forced (0 returns to automatic switching).
    strict : bool, default False
        Raise :class:`LogFormatError` at the first IMU time stamp that does not increase.

    Returns
    -------
    PreparedSamples
        One row per kept IMU step (N'): ``gyro``, ``accel``, ``mag`` (N', 3), the held air data and throttle
        (N',), and the GPS code and velocity at the steps where an epoch is attached.

    Examples
    --------
    A noiseless standing log: the 4 Hz GPS epochs land on every 12th or 13th 50 Hz step, and since the
    receiver repeats its position, every epoch after the first is judged stale (code 3; 1 is valid).

    >>> import numpy as np
    >>> from uavtrack.estimation.attitude import prepare_samples
    >>> from uavtrack.sim.logs.kinematic_flight import generate_log
    >>> from uavtrack.sim.logs.kinematic_profiles import still
    >>> samples = prepare_samples(generate_log(still(1.0)))
    >>> samples.gyro.shape
    (51, 3)
    >>> steps = np.flatnonzero(samples.gps_code)
    >>> steps.tolist(), samples.gps_code[steps].tolist()
    ([0, 13, 25, 38, 50], [1, 3, 3, 3, 3])
    """
    imu = log.imu
    keep = np.ones(imu.t.size, dtype=bool)
    if t_start is not None:
        keep &= imu.t >= t_start
    if t_end is not None:
        keep &= imu.t <= t_end
    if not keep.any():
        raise InvalidValueError(
            f"t_start/t_end: expected a window that holds IMU samples ({imu.t[0]:.3f}..{imu.t[-1]:.3f} s), "
            f"found {t_start}..{t_end}"
        )
    t = imu.t[keep]
    if strict:
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise LogFormatError(
                f"imu.t: expected increasing time stamps, found t[{i}] = {t[i]:.6f} s "
                f"after t[{i - 1}] = {t[i - 1]:.6f} s"
            )
    n = t.size

    mag = np.full((n, 3), np.nan)
    mag_new = np.zeros(n, dtype=bool)
    index = _attach(t, log.mag.t)
    inside = index < n
    mag[index[inside]] = log.mag.field[inside]
    mag_new[index[inside]] = True

    gps_code = np.full(n, GPS_NONE, dtype=np.int64)
    gps_vel = np.full((n, 3), np.nan)
    codes = gps_validity(log)
    epoch_t = log.gps.t + gps_delay_s
    selected = np.ones(epoch_t.size, dtype=bool)
    for t0, t1 in _check_intervals("drop_gps", drop_gps or ()):
        selected &= ~((log.gps.t >= t0) & (log.gps.t <= t1))
    index = _attach(t, epoch_t)
    use = selected & (index < n) & (index >= 0) & (epoch_t >= t[0])
    gps_code[index[use]] = codes[use]
    gps_vel[index[use]] = log.gps.vel_ned[use]

    if log.air is not None:
        ias = _held(t, log.air.t, log.air.speed)
        sideslip = _held(t, log.air.t, log.air.aos) if log.air.aos is not None else np.full(n, np.nan)
    else:
        ias = np.full(n, np.nan)
        sideslip = np.full(n, np.nan)
    throttle = _held(t, log.throttle.t, log.throttle.value) if log.throttle is not None else np.full(n, np.nan)

    return PreparedSamples(
        t=np.ascontiguousarray(t),
        gyro=np.ascontiguousarray(imu.gyro[keep]),
        accel=np.ascontiguousarray(imu.accel[keep]),
        mag=mag,
        mag_new=mag_new,
        ias=ias,
        throttle=throttle,
        sideslip=sideslip,
        gps_code=gps_code,
        gps_vel=gps_vel,
        force_mode=_forced_modes(t, force_modes),
        gps_epoch_times=np.ascontiguousarray(log.gps.t[use]),
    )
