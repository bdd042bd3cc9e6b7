"""Readings with their own time stamps attached to IMU instants as they arrive (the step API's input).

:func:`~.samples.prepare_samples` attaches a whole log's streams to its IMU steps; :class:`SampleAligner` does
the same one reading at a time, for a filter that runs while the readings arrive (an autopilot, the flight
loop): a magnetometer reading goes to the first IMU instant at or after its time stamp, a GPS epoch to the
first IMU instant at or after its time stamp plus ``gps_delay_s`` (an epoch before the first IMU instant is
dropped), and air data and throttle are held (the latest at or before the instant). Where two readings land
on one instant the later one is used. A GPS epoch's validity is judged when it arrives, by the range, fix
and frozen-receiver checks of :func:`~.samples.gps_validity` against the epoch before it (thesis
Section 4.2).

Readings are given in time order per stream; feeding a log's readings in time order gives the rows of
``prepare_samples`` (tested in ``tests/estimation/attitude/test_aligner.py``).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from .samples import _GOOD_FIX, MAX_GPS_SPEED
from .step import GPS_INVALID, GPS_STALE, GPS_VALID
from .streaming import StepSample

__all__ = ["SampleAligner", "gps_code"]


def gps_code(lat_deg: float, lon_deg: float, alt_m: float, vel_ned: Any, fix: float,
             previous: tuple[float, float] | None) -> int:
    """An epoch's GPS code (1 valid, 2 invalid, 3 stale) by the checks of :func:`~.samples.gps_validity`.

    ``previous`` is the ``(lat, lon)`` of the epoch before it (None for the first).

    Examples
    --------
    >>> moving = [10.0, 0.0, 0.0]
    >>> gps_code(44.7, -93.1, 300.0, moving, 3, None), gps_code(44.7, -93.1, 300.0, moving, 3, (44.7, -93.1))
    (1, 3)
    >>> gps_code(44.7, -93.1, 300.0, [150.0, 0.0, 0.0], 3, None), gps_code(44.7, -93.1, 300.0, moving, 1, None)
    (2, 2)
    """
    vel = np.asarray(vel_ned, dtype=float)
    finite = all(math.isfinite(v) for v in (lat_deg, lon_deg, alt_m)) and bool(np.isfinite(vel).all())
    in_range = finite and abs(lat_deg) <= 90.0 and abs(lon_deg) <= 180.0 and float(np.linalg.norm(vel)) < MAX_GPS_SPEED
    good_fix = not math.isfinite(fix) or fix >= _GOOD_FIX
    if not (in_range and good_fix):
        return GPS_INVALID
    moved = previous is None or lat_deg != previous[0] or lon_deg != previous[1]
    return GPS_VALID if moved else GPS_STALE


class SampleAligner:
    """Attach readings to IMU instants as they arrive (module docstring).

    Parameters
    ----------
    gps_delay_s : float
        GPS latency, s (``AttitudeEKFConfig.gps_delay_s``): an epoch is attached that much later.

    Examples
    --------
    >>> aligner = SampleAligner()
    >>> aligner.add_mag(0.01, [0.2, 0.0, 0.4])
    >>> aligner.add_air(0.0, ias=12.0)
    >>> first = aligner.sample(0.0, [0.0, 0.0, 0.0], [0.0, 0.0, -9.81])
    >>> first.mag is None, first.ias
    (True, 12.0)
    >>> aligner.sample(0.02, [0.0, 0.0, 0.0], [0.0, 0.0, -9.81]).mag
    array([0.2, 0. , 0.4])
    """

    def __init__(self, gps_delay_s: float = 0.0) -> None:
        self.gps_delay_s = float(gps_delay_s)
        self._mag: deque[tuple[float, np.ndarray]] = deque()
        self._gps: deque[tuple[float, int, np.ndarray]] = deque()
        self._air: deque[tuple[float, float, float]] = deque()
        self._throttle: deque[tuple[float, float]] = deque()
        self._last_position: tuple[float, float] | None = None
        self._ias = self._sideslip = self._held_throttle = math.nan
        self._started = False

    def add_mag(self, t: float, field: Any) -> None:
        """A magnetometer reading taken at ``t`` (raw; the filter subtracts the hard-iron offset)."""
        self._mag.append((float(t), np.array(field, dtype=float)))

    def add_gps(self, t: float, lat_deg: float, lon_deg: float, alt_m: float, vel_ned: Any,
                fix: float = math.nan) -> None:
        """A GPS epoch time-stamped ``t``; its code is judged now, against the epoch before it."""
        code = gps_code(float(lat_deg), float(lon_deg), float(alt_m), vel_ned, float(fix), self._last_position)
        self._last_position = (float(lat_deg), float(lon_deg))
        self._gps.append((float(t) + self.gps_delay_s, code, np.array(vel_ned, dtype=float)))

    def add_air(self, t: float, ias: float, sideslip: float = math.nan) -> None:
        """Air data at ``t``: indicated airspeed (m/s) and sideslip (rad, NaN when not measured)."""
        self._air.append((float(t), float(ias), float(sideslip)))

    def add_throttle(self, t: float, value: float) -> None:
        """The throttle (0-1) from ``t`` on."""
        self._throttle.append((float(t), float(value)))

    def attach_gps(self, t: float) -> tuple[np.ndarray | None, int]:
        """The GPS epoch attached to the IMU instant ``t``: its NED velocity (None when none) and code.

        :meth:`sample` attaches it with the other readings; a loop whose magnetometer, air data and throttle are
        sampled with the IMU (the flight's on-board sensors) calls this alone. Either way the instant counts as
        sampled: later epochs time-stamped before the first instant are no longer dropped.

        Examples
        --------
        >>> aligner = SampleAligner(gps_delay_s=0.1)
        >>> aligner.add_gps(0.0, 44.7, -93.1, 300.0, [10.0, 0.0, 0.0], fix=3)
        >>> aligner.attach_gps(0.0), aligner.attach_gps(0.02)
        ((None, 1), (None, 1))
        >>> vel, code = aligner.attach_gps(0.1)
        >>> vel.tolist(), code
        ([10.0, 0.0, 0.0], 1)
        """
        gps_vel, code = None, GPS_VALID
        while self._gps and self._gps[0][0] <= t:
            epoch_t, epoch_code, vel = self._gps.popleft()
            if self._started or epoch_t >= t:  # prepare_samples drops the epochs before the first IMU instant
                gps_vel, code = vel, epoch_code
        self._started = True
        return gps_vel, code

    def sample(self, t: float, gyro: Any, accel: Any, force_mode: int = 0, *, mag: Any = None,
               ias: float | None = None, throttle: float | None = None) -> StepSample:
        """The :class:`~.streaming.StepSample` of the IMU instant ``t`` with what has arrived attached.

        ``mag``, ``ias`` and ``throttle`` are readings taken at the instant itself (a sensor sampled with the
        IMU): the same as adding them at ``t`` first, without the queue.
        """
        t = float(t)
        latest = None
        while self._mag and self._mag[0][0] <= t:
            latest = self._mag.popleft()[1]
        if mag is None:
            mag = latest
        gps_vel, code = self.attach_gps(t)
        while self._air and self._air[0][0] <= t:
            _, self._ias, self._sideslip = self._air.popleft()
        if ias is not None:
            self._ias, self._sideslip = float(ias), math.nan
        while self._throttle and self._throttle[0][0] <= t:
            self._held_throttle = self._throttle.popleft()[1]
        if throttle is not None:
            self._held_throttle = float(throttle)
        return StepSample(t, gyro, accel, mag=mag, gps_vel=gps_vel, gps_code=code, ias=self._ias,
                          throttle=self._held_throttle, sideslip=self._sideslip, force_mode=force_mode)
