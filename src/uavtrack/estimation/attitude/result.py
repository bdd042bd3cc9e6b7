"""Frozen result of a whole-log attitude-EKF run (docs/theory/attitude-filters.md, whole-log runner)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavtrack._types import FloatArray
from uavtrack._validation import readonly

from .flags import EventReason, Mode, Sensor, StatusFlag
from .updates import INNOVATION_COLUMNS

__all__ = ["AttitudeResult", "ModeEvent", "WindTrack"]

_CHI2_95 = {1: 3.841458820694124, 2: 5.991464547107979}


@dataclass(frozen=True)
class ModeEvent:
    """A mode switch: time, modes before and after, and why."""

    t: float
    from_mode: int
    to_mode: int
    reason: str


@dataclass(frozen=True)
class WindTrack:
    """Wind-filter outputs per IMU step (NaN before the first update; thesis Section 4.5.1).

    ``direction_to`` is the direction the air moves toward (rad); ``direction_from`` adds π.
    """

    speed: FloatArray
    direction_to: FloatArray
    scale: FloatArray
    sigma: FloatArray
    ready: np.ndarray

    @property
    def direction_from(self) -> FloatArray:
        """Meteorological "from" direction in ``[0, 2π)``."""
        return np.mod(self.direction_to + np.pi, 2 * np.pi)


@dataclass(frozen=True)
class AttitudeResult:
    """Time series, events, innovations and summaries of one estimator run (whole-log runner).

    Attributes
    ----------
    t : (N,) IMU step times in s.
    q_wxyz, euler, bias : the estimate per step (NaN until mode 1 ends); ``euler`` is ZYX ``(φ, θ, ψ)``.
    sigma : (N, 6) attitude σ in body axes (rad) and gyro-bias σ (rad/s).
    mode, submode, flags : mode 1-5, 3A/3B submode, the :class:`StatusFlag` word.
    wind : the wind filter's track, or None for estimators without one.
    events : mode switches.
    innovations : structured array, one row per update attempt, fields ``INNOVATION_COLUMNS``.
    init : the mode-1 report (window, angles, biases, field reference, degraded flag).
    label, backend, config : who produced it and with which settings.
    """

    label: str
    t: FloatArray
    q_wxyz: FloatArray
    euler: FloatArray
    bias: FloatArray
    sigma: FloatArray
    mode: np.ndarray
    submode: np.ndarray
    flags: np.ndarray
    wind: WindTrack | None
    events: tuple[ModeEvent, ...]
    innovations: np.ndarray
    init: dict[str, Any] = field(default_factory=dict)
    backend: str = "numpy"
    config: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("t", "q_wxyz", "euler", "bias", "sigma", "mode", "submode", "flags", "innovations"):
            object.__setattr__(self, name, readonly(getattr(self, name)))

    def flag_counts(self) -> dict[str, int]:
        """Number of steps that carry each status flag."""
        counts = {}
        for flag in StatusFlag:
            if flag.value == 0 or flag.name is None:
                continue
            counts[flag.name] = int(np.count_nonzero(self.flags & flag.value))
        return counts

    def innovation_summary(self, airborne: bool | None = None) -> list[dict[str, Any]]:
        """NIS statistics and rejection rate per sensor and mode (docs/theory/attitude-filters.md, consistency checks).

        Each row: sensor, mode, attempts, accepted fraction, mean NIS/dof of the accepted updates, the
        fraction above the 95 % χ² bound and the lag-1 autocorrelation of the normalized innovations.
        ``airborne`` keeps only modes 3-4 (True) or 2/5 (False).
        """
        rows = []
        inn = self.innovations
        for sensor in Sensor:
            for mode in Mode:
                if airborne is True and mode not in (Mode.AIR_GPS, Mode.AIR_NO_GPS):
                    continue
                if airborne is False and mode not in (Mode.GROUND, Mode.LANDED):
                    continue
                sel = (inn["sensor"] == sensor.value) & (inn["mode"] == mode.value)
                if not sel.any():
                    continue
                rows.append(_nis_row(inn[sel], sensor.name, int(mode)))
        return rows

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: events, init report, flag counts and NIS statistics."""
        return {
            "label": self.label,
            "backend": self.backend,
            "samples": int(self.t.size),
            "events": [vars(e) for e in self.events],
            "init": self.init,
            "flag_counts": self.flag_counts(),
            "innovations": self.innovation_summary(),
        }


def _nis_row(rows: np.ndarray, sensor: str, mode: int) -> dict[str, Any]:
    dof = int(rows["dof"][0])
    accepted = rows["accepted"] > 0.5
    nis = rows["nis"][accepted]
    normalized = rows["nu_0"][accepted] / np.sqrt(rows["s_0"][accepted])
    lag1 = float("nan")
    if normalized.size > 3:
        # a constant stretch (a noiseless log) has no correlation: NaN, not NumPy's divide-by-zero warning
        with np.errstate(invalid="ignore", divide="ignore"):
            value = np.corrcoef(normalized[:-1], normalized[1:])[0, 1]
        lag1 = float(value) if np.isfinite(value) else lag1
    return {
        "sensor": sensor,
        "mode": mode,
        "dof": dof,
        "attempts": int(rows.size),
        "accepted_fraction": float(accepted.mean()),
        "rejected_fraction": float(1.0 - accepted.mean()),
        "nis_mean_per_dof": float(nis.mean() / dof) if nis.size else float("nan"),
        "above_95_fraction": float(np.mean(nis > _CHI2_95[dof])) if nis.size else float("nan"),
        "lag1_autocorrelation": lag1,
    }


def innovation_array(raw: FloatArray) -> np.ndarray:
    """Structured innovation log from the loop's float matrix."""
    dtype = np.dtype([(name, np.float64) for name in INNOVATION_COLUMNS])
    out = np.zeros(raw.shape[0], dtype=dtype)
    for j, name in enumerate(INNOVATION_COLUMNS):
        out[name] = raw[:, j]
    return out


def event_tuple(raw: FloatArray) -> tuple[ModeEvent, ...]:
    """Mode events from the loop's ``(t, from, to, reason)`` rows."""
    return tuple(
        ModeEvent(float(row[0]), int(row[1]), int(row[2]), EventReason(int(row[3])).name.lower()) for row in raw
    )
