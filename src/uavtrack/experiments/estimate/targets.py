"""The target tables of ``uavtrack estimate``: T1-T10 on UMN Thor, S1-S4 on SwissLog1, T9 elsewhere.

Each check is a :class:`Target` ``{id, value, threshold, passed}``; ``threshold`` is an upper bound, a
``[low, high]`` pair, or ``True`` for a yes/no check. The windows and figures below are those of the
target tables of docs/theory/attitude-filters.md (Thor flight 75: wind 6.4 m/s from 276°, taken from an
independent batch wind-triangle fit).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...analysis.attitude_scores import (
    accelerometer_tilt_blocks,
    angle_errors,
    block_means,
    gyro_only_departure,
    mag_heading,
    reference_at,
    vector_wind_mean,
)
from ...conventions import DEG, RAD_TO_DEG, wrap_angle
from ...estimation.attitude.flags import EventReason, Mode, Sensor, StatusFlag
from ...estimation.attitude.result import AttitudeResult
from ...estimation.logs.types import FlightLog

__all__ = ["SWISSLOG1_SHA256", "Target", "generic_targets", "is_swisslog1", "swisslog_targets", "thor_targets"]

AXES = ("roll", "pitch", "yaw")
THOR_AIR = (215.0, 579.0)
THOR_HELD_OUT = (380.0, 579.0)
"""Air window not used by the hard-iron fit of the default preparation (213-380 s)."""
THOR_SWAPPED_FIT = (380.0, 579.0)
THOR_SWAPPED_SCORE = (215.0, 380.0)
"""The swapped check of the Thor preparation (step 2): fit the magnetometer on 380-579 s, score on 215-380 s."""
THOR_BIAS_WINDOW = (300.0, 579.0)
THOR_QUIET_WINDOWS = [(15.0, 20.0), (110.0, 120.0), (130.0, 175.0), (640.0, 650.0), (675.0, 685.0)]
THOR_WIND_WINDOW = (240.0, 530.0)
THOR_WIND_SPEED, THOR_WIND_FROM_DEG = 6.4, 276.0
SWISSLOG_LAUNCH_S = 17.4
SWISSLOG1_SHA256 = "c2a2fa79e92d87165dc3f0f476bb42e79d03f1e3e165cffa5d6fead0dd20226a"
"""SHA-256 of ``SwissLog1.mat`` as published in priseborough/InertialNav (the data README)."""
SWISSLOG1_HARNESS = {"startTime": 1.0, "alignTime": 11.0, "endTime": 90.0, "EAS2TAS": 1.0}
SWISSLOG1_DELAYS_MS = {"msecVelDelay": 230.0, "msecPosDelay": 210.0, "msecHgtDelay": 350.0, "msecMagDelay": 30.0,
                       "msecTasDelay": 210.0}
SWISSLOG1_SITE_DEG = (47.389, 8.034)
"""Where SwissLog1 was flown (latitude, longitude): with the harness settings, its signature."""
_SITE_TOLERANCE_DEG = 0.02


@dataclass(frozen=True)
class Target:
    """One check of a target table; ``info`` carries context numbers (means, stds, times)."""

    id: str
    value: float | bool | None
    threshold: float | list[float] | bool
    passed: bool
    info: dict[str, Any] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        """``{id, value, threshold, passed}`` plus ``info`` when it has entries."""
        value = self.value
        if isinstance(value, float) and not np.isfinite(value):
            value = None
        out: dict[str, Any] = {"id": self.id, "value": value, "threshold": self.threshold, "passed": self.passed}
        if self.info:
            out["info"] = self.info
        return out


def _upper(id_: str, value: float, bound: float, **info: Any) -> Target:
    return Target(id_, float(value), bound, bool(np.isfinite(value) and value <= bound), dict(info))


def _within(id_: str, value: float, low: float, high: float, **info: Any) -> Target:
    return Target(id_, float(value), [low, high], bool(np.isfinite(value) and low <= value <= high), dict(info))


def _rms_targets(prefix: str, result: AttitudeResult, log: FlightLog, window: tuple[float, float],
                 bounds: tuple[float, float, float]) -> list[Target]:
    reference = reference_at(result.t, log.reference)
    errors = angle_errors(result.euler, reference, (result.t >= window[0]) & (result.t <= window[1]))
    return [
        _upper(f"{prefix}.{axis}", errors.rms[i] * RAD_TO_DEG, bounds[i],
               mean_deg=float(errors.mean[i] * RAD_TO_DEG), std_deg=float(errors.std[i] * RAD_TO_DEG),
               samples=errors.samples)
        for i, axis in enumerate(AXES)
    ]


def _nis_targets(result: AttitudeResult) -> list[Target]:
    targets = []
    for row in result.innovation_summary(airborne=True):
        if row["mode"] != int(Mode.AIR_GPS) or row["sensor"] not in (Sensor.MAG_VECTOR.name, Sensor.COURSE.name):
            continue
        name = "mag" if row["sensor"] == Sensor.MAG_VECTOR.name else "course"
        targets.append(_within(f"T9.{name}_nis", row["nis_mean_per_dof"], 0.3, 3.0, attempts=row["attempts"],
                               lag1_autocorrelation=row["lag1_autocorrelation"]))
        targets.append(_upper(f"T9.{name}_rejected", row["rejected_fraction"], 0.10))
    return targets


def _event_times(result: AttitudeResult, reason: EventReason) -> list[float]:
    return [e.t for e in result.events if e.reason == reason.name.lower()]


def _mode_timeline(result: AttitudeResult) -> list[Target]:
    init = _event_times(result, EventReason.INIT_COMPLETE)
    takeoff = _event_times(result, EventReason.TAKEOFF)
    landing = _event_times(result, EventReason.LANDING)
    first = lambda times: times[0] if times else float("nan")  # noqa: E731
    others = [e for e in result.events if e.reason not in ("init_complete", "takeoff", "landing")]
    extra = len(init) + len(takeoff) + len(landing) - 3 + len(others)
    return [
        _within("T5.init", first(init), 10.9, 11.1),
        _within("T5.takeoff", first(takeoff), 207.0, 213.0),
        _within("T5.landing", first(landing), 579.5, 610.0),
        Target("T5.no_other_switch", extra == 0, True, extra == 0,
               {"events": [f"{e.t:.2f} s {e.from_mode}->{e.to_mode} {e.reason}" for e in result.events]}),
    ]


def _ground_targets(result: AttitudeResult, log: FlightLog) -> list[Target]:
    tilt = accelerometer_tilt_blocks(log, THOR_QUIET_WINDOWS)
    est = block_means(result.t, result.euler, tilt[:, 0])
    tilt_err = wrap_angle(est[:, :2] - tilt[:, 1:])
    rms = np.sqrt(np.nanmean(tilt_err**2, axis=0)) * RAD_TO_DEG
    heading_means, yaw_stds = [], []
    declination = float(log.meta.get("declination_deg", 0.0)) * DEG
    for t0, t1 in THOR_QUIET_WINDOWS:
        sel_blocks = (tilt[:, 0] >= t0) & (tilt[:, 0] <= t1)
        sel_steps = (result.t >= t0) & (result.t < t1)
        mag_sel = (log.mag.t >= t0) & (log.mag.t < t1)
        if not sel_blocks.any() or not sel_steps.any() or not mag_sel.any():
            continue
        phi, theta = np.mean(tilt[sel_blocks, 1]), np.mean(tilt[sel_blocks, 2])
        field_mean = np.nanmean(log.mag.field[mag_sel], axis=0)
        psi_mag = mag_heading(field_mean[None, :], np.array([phi]), np.array([theta]), declination)[0]
        yaw = result.euler[sel_steps, 2]
        offset = wrap_angle(yaw - psi_mag)
        heading_means.append(float(np.mean(offset)) * RAD_TO_DEG)
        yaw_stds.append(float(np.std(wrap_angle(yaw - yaw[0]))) * RAD_TO_DEG)
    worst_mean = max(heading_means, key=abs) if heading_means else float("nan")
    return [
        _upper("T3.roll", rms[0], 1.0, blocks=int(tilt.shape[0])),
        _upper("T3.pitch", rms[1], 1.0, blocks=int(tilt.shape[0])),
        Target("T4.mean", worst_mean, [-2.0, 2.0], bool(abs(worst_mean) <= 2.0), {"per_window_deg": heading_means}),
        _upper("T4.std", max(yaw_stds) if yaw_stds else float("nan"), 0.5, per_window_deg=yaw_stds),
    ]


def _bias_targets(result: AttitudeResult, log: FlightLog) -> list[Target]:
    onboard = log.extras.get("gyro_bias_onboard")
    if onboard is None:
        return []
    sel = (result.t >= THOR_BIAS_WINDOW[0]) & (result.t <= THOR_BIAS_WINDOW[1])
    index = np.clip(np.searchsorted(onboard.t, result.t[sel]), 0, onboard.t.size - 1)
    diff = np.abs(result.bias[sel] - onboard.value[index])
    return [_upper(f"T2.{axis}", float(np.nanmean(diff[:, i])), 0.005) for i, axis in enumerate(("p", "q"))]


def _switch_targets(result: AttitudeResult, log: FlightLog) -> list[Target]:
    targets = []
    for name, reason in (("takeoff", EventReason.TAKEOFF), ("landing", EventReason.LANDING)):
        for t_switch in _event_times(result, reason)[:1]:
            one, ten = gyro_only_departure(result, log, t_switch, (1.0, 10.0))
            targets.append(_upper(f"T6.{name}_1s", one * RAD_TO_DEG, 3.0, t_switch=t_switch))
            targets.append(_upper(f"T6.{name}_10s", ten * RAD_TO_DEG, 10.0, t_switch=t_switch))
    return targets


def _wind_targets(result: AttitudeResult) -> list[Target]:
    speed, direction_from, scale = vector_wind_mean(result, *THOR_WIND_WINDOW)
    direction_deg = direction_from * RAD_TO_DEG
    direction_error = float(wrap_angle((direction_deg - THOR_WIND_FROM_DEG) * DEG)) * RAD_TO_DEG
    return [
        _within("T7.speed", speed, THOR_WIND_SPEED - 1.0, THOR_WIND_SPEED + 1.0),
        Target("T7.direction", direction_deg, [THOR_WIND_FROM_DEG - 10.0, THOR_WIND_FROM_DEG + 10.0],
               bool(abs(direction_error) <= 10.0)),
        _within("T7.scale", scale, 1.00, 1.06),
    ]


def _gps_drop_targets(result: AttitudeResult, log: FlightLog, drop: tuple[float, float]) -> list[Target]:
    before = log.gps.t[log.gps.t < drop[0]]
    after = log.gps.t[log.gps.t > drop[1]]
    lost = [t for t in _event_times(result, EventReason.GPS_LOST) if t >= drop[0] - 5.0]
    regained = [t for t in _event_times(result, EventReason.GPS_REGAINED) if t >= drop[0]]
    last_epoch = float(before[-1]) if before.size else float("nan")
    first_after = float(after[0]) if after.size else float("nan")
    lost_delay = (lost[0] - last_epoch) if lost else float("nan")
    regain_delay = (regained[0] - first_after) if regained else float("nan")
    targets = [
        _within("T8.gps_lost_delay", lost_delay, 3.0, 3.0 + 0.05, t_switch=lost[0] if lost else None),
        _within("T8.gps_regained_delay", regain_delay, 0.0, 0.05, t_switch=regained[0] if regained else None),
    ]
    return targets + _rms_targets("T8", result, log, THOR_AIR, (2.5, 2.5, 5.0))


def _comparison_targets(result: AttitudeResult, log: FlightLog, compared: dict[str, AttitudeResult]) -> list[Target]:
    reference = reference_at(result.t, log.reference)
    window = (result.t >= THOR_AIR[0]) & (result.t <= THOR_AIR[1])
    ours = angle_errors(result.euler, reference, window).rms * RAD_TO_DEG
    targets = []
    for name, other in compared.items():
        theirs = angle_errors(other.euler, reference_at(other.t, log.reference),
                              (other.t >= THOR_AIR[0]) & (other.t <= THOR_AIR[1])).rms * RAD_TO_DEG
        for i, axis in enumerate(AXES):
            margin = float(ours[i] - theirs[i])
            passed = margin < 0.0 if axis == "yaw" else margin <= 0.0
            targets.append(Target(f"T10.{name}.{axis}", margin, 0.0, bool(passed),
                                  {"ours_rms_deg": float(ours[i]), "theirs_rms_deg": float(theirs[i])}))
    return targets


def thor_targets(result: AttitudeResult, log: FlightLog, *, drop_gps: list[tuple[float, float]] | None = None,
                 compared: dict[str, AttitudeResult] | None = None,
                 swapped: tuple[AttitudeResult, FlightLog] | None = None) -> list[Target]:
    """T1-T10 (Thor targets, docs/theory/attitude-filters.md) on the prepared Thor log (T10 only with ``compared``).

    T1 is also scored on the air window the magnetometer fit did not see (``T1.held_out``) and, with
    ``swapped`` (the run on the log prepared with the fit on 380-579 s), on 215-380 s (``T1.swapped_fit``).

    With ``drop_gps`` the run is the T8 experiment, scored by T5 (without the no-other-switch check) and T8.
    """
    if drop_gps:
        # the run with GPS removed is the T8 experiment: its mode timeline has the GPS switches by design
        timeline = [t for t in _mode_timeline(result) if t.id != "T5.no_other_switch"]
        targets = timeline + _gps_drop_targets(result, log, drop_gps[0])
    else:
        targets = _rms_targets("T1", result, log, THOR_AIR, (2.0, 2.0, 5.0))
        targets += _rms_targets("T1.held_out", result, log, THOR_HELD_OUT, (2.0, 2.0, 5.0))
        if swapped is not None:
            targets += _rms_targets("T1.swapped_fit", swapped[0], swapped[1], THOR_SWAPPED_SCORE, (2.0, 2.0, 5.0))
        targets += _bias_targets(result, log)
        targets += _ground_targets(result, log) + _mode_timeline(result) + _switch_targets(result, log)
        targets += _wind_targets(result) + _nis_targets(result)
    if compared:
        targets += _comparison_targets(result, log, compared)
    return targets


def _matches(found: Any, expected: dict[str, float], tolerance: float = 0.01) -> bool:
    if not isinstance(found, dict) or set(found) != set(expected):
        return False
    return all(isinstance(found[k], int | float) and abs(found[k] - v) <= tolerance for k, v in expected.items())


def is_swisslog1(log: FlightLog) -> bool:
    """Whether ``log`` is the SwissLog1 flight, by content rather than file name (its targets S1-S4 are in the README).

    True when the file's SHA-256 is the published one, or when an InertialNav log carries SwissLog1's harness
    settings and sensor delays and its first GPS fix lies at its site (a copy whose bytes changed).
    """
    if log.meta.get("sha256") == SWISSLOG1_SHA256:
        return True
    if log.meta.get("format") != "inertialnav":
        return False
    if not (_matches(log.meta.get("harness"), SWISSLOG1_HARNESS)
            and _matches(log.meta.get("delays_ms"), SWISSLOG1_DELAYS_MS)):
        return False
    fixes = np.isfinite(log.gps.lat_deg) & np.isfinite(log.gps.lon_deg) & (np.abs(log.gps.lat_deg) > 1e-6)
    if not fixes.any():
        return False
    first = int(np.flatnonzero(fixes)[0])
    return bool(abs(log.gps.lat_deg[first] - SWISSLOG1_SITE_DEG[0]) < _SITE_TOLERANCE_DEG
                and abs(log.gps.lon_deg[first] - SWISSLOG1_SITE_DEG[1]) < _SITE_TOLERANCE_DEG)


def swisslog_targets(result: AttitudeResult) -> list[Target]:
    """S1-S4 of the SwissLog1 log (docs/theory/attitude-filters.md; irregular dt, degraded start, airspeed take-off)."""
    initialized = result.mode != int(Mode.INIT)
    finite = bool(np.isfinite(result.q_wxyz[initialized]).all() and np.isfinite(result.bias[initialized]).all())
    degraded = bool(np.any(result.flags & int(StatusFlag.INIT_DEGRADED)))
    takeoff = [e.t for e in result.events if e.to_mode == int(Mode.AIR_GPS) and e.from_mode in (1, 2)]
    takeoff_t = takeoff[0] if takeoff else float("nan")
    final_mode = int(result.mode[-1])
    return [
        Target("S1.finite", finite, True, finite, {"steps": int(result.t.size)}),
        Target("S2.init_degraded", degraded, True, degraded),
        _within("S3.takeoff", takeoff_t, SWISSLOG_LAUNCH_S - 1.0, SWISSLOG_LAUNCH_S + 1.0),
        Target("S4.final_mode", final_mode, [3, 3], final_mode == int(Mode.AIR_GPS)),
    ]


def generic_targets(result: AttitudeResult) -> list[Target]:
    """The reference-free T9 checks for any other log."""
    return _nis_targets(result)
