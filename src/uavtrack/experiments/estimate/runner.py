"""``uavtrack estimate LOG``: read a flight log, run the attitude EKF and its baselines, score them (spec §11.4)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ...errors import InvalidValueError
from ...estimation.attitude import AttitudeEKFConfig, AttitudeResult, run_attitude_ekf, run_ref42
from ...estimation.logs import detect_format, prepare_thor, read_log, read_umn_thor
from ...estimation.logs.types import FlightLog
from .targets import THOR_SWAPPED_FIT, Target, generic_targets, swisslog_targets, thor_targets

__all__ = ["AHRS_TUNED_NOISES", "COMPARABLE", "EstimateRun", "parse_drop_gps", "run_estimate"]

COMPARABLE = ("ahrs", "ref42")
"""Estimators that ``--compare`` accepts."""

AHRS_TUNED_NOISES = (0.005, 0.5, 0.1)
"""σ_g, σ_a, σ_m of the ``ahrs`` EKF: the best point of the spec's §7.2 grid on Thor."""


@dataclass(frozen=True)
class EstimateRun:
    """Everything ``uavtrack estimate`` writes: the log, our result, the compared results and the targets."""

    path: Path
    log_format: str
    log: FlightLog
    config: AttitudeEKFConfig
    result: AttitudeResult
    compared: dict[str, AttitudeResult] = field(default_factory=dict)
    targets: tuple[Target, ...] = ()
    drop_gps: tuple[tuple[float, float], ...] = ()


def parse_drop_gps(values: Sequence[str]) -> list[tuple[float, float]]:
    """Parse ``T0:T1`` strings (seconds) into intervals; a malformed one raises :class:`InvalidValueError`."""
    intervals = []
    for text in values:
        parts = text.split(":")
        try:
            t0, t1 = (float(p) for p in parts)
        except ValueError:
            raise InvalidValueError(f"--drop-gps: expected T0:T1 in seconds (e.g. 300:360), found {text!r}") from None
        if not t1 > t0:
            raise InvalidValueError(f"--drop-gps: expected T0 < T1, found {text!r}")
        intervals.append((t0, t1))
    return intervals


def _compare_names(compare: Sequence[str]) -> list[str]:
    names = [c.strip() for c in compare if c.strip()]
    unknown = [c for c in names if c not in COMPARABLE]
    if unknown:
        raise InvalidValueError(f"--compare: expected names from {', '.join(COMPARABLE)}, found {', '.join(unknown)}")
    return names


def _targets(run_format: str, log: FlightLog, result: AttitudeResult, drop_gps: list[tuple[float, float]],
             compared: dict[str, AttitudeResult], swapped: tuple[AttitudeResult, FlightLog] | None) -> list[Target]:
    source = str(log.meta.get("source", ""))
    if run_format == "thor":
        return thor_targets(result, log, drop_gps=drop_gps, compared=compared, swapped=swapped)
    if run_format == "inertialnav" and "swisslog1" in Path(source).name.lower():
        return swisslog_targets(result) + generic_targets(result)
    return generic_targets(result)


def run_estimate(
    path: Path,
    *,
    log_format: str = "auto",
    config: AttitudeEKFConfig | None = None,
    drop_gps: Sequence[tuple[float, float]] = (),
    compare: Sequence[str] = (),
    backend: str = "auto",
) -> EstimateRun:
    """Read ``path``, run the filter (and the compared estimators) and evaluate the applicable targets."""
    names = _compare_names(compare)
    used_format = detect_format(path) if log_format == "auto" else log_format
    log = read_log(path, used_format)
    cfg = config or AttitudeEKFConfig()
    intervals = list(drop_gps)
    result = run_attitude_ekf(log, cfg, drop_gps=intervals or None, backend=backend)  # type: ignore[arg-type]
    compared: dict[str, AttitudeResult] = {}
    for name in names:
        if name == "ref42":
            compared[name] = run_ref42(log, cfg, backend=backend)
        else:
            from ...estimation.attitude.ahrs_adapter import run_ahrs_ekf

            compared[name] = run_ahrs_ekf(log, result, noises=AHRS_TUNED_NOISES)
    swapped = None
    if used_format == "thor" and not intervals:
        swapped_log = prepare_thor(read_umn_thor(path), fit_window=THOR_SWAPPED_FIT)
        swapped = (run_attitude_ekf(swapped_log, cfg, backend=backend), swapped_log)  # type: ignore[arg-type]
    targets = _targets(used_format, log, result, intervals, compared, swapped)
    return EstimateRun(Path(path), used_format, log, cfg, result, compared, tuple(targets), tuple(intervals))
