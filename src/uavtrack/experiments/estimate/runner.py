"""``uavtrack estimate LOG``: read a flight log, run the attitude EKF and its baselines, score them.

See docs/index.md (the commands) and docs/theory/attitude-filters.md.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ...errors import InvalidValueError, LogFormatError
from ...estimation.attitude import (
    AttitudeEKFConfig,
    AttitudeResult,
    Backend,
    check_backend,
    run_attitude_ekf,
)
from ...estimation.attitude.ahrs_adapter import AHRS_TUNED_NOISES
from ...estimation.attitude.registry import ESTIMATORS, run_estimators
from ...estimation.attitude.replay import run_streaming
from ...estimation.attitude.samples import check_imu_time
from ...estimation.logs import detect_format, prepare_thor, read_log, read_umn_thor
from ...estimation.logs.thor import THOR_FIT_WINDOW
from ...estimation.logs.types import FlightLog
from ...option_errors import option_error
from .targets import THOR_SWAPPED_FIT, Target, generic_targets, is_swisslog1, swisslog_targets, thor_targets

__all__ = ["AHRS_TUNED_NOISES", "COMPARABLE", "IMU_TIME_CHANNELS", "TARGET_SETS", "EstimateRun", "estimate_config",
           "parse_drop_gps", "parse_window", "require_estimate", "run_estimate"]

COMPARABLE = tuple(name for name in ESTIMATORS if name != "thesis")
"""Estimators that ``--compare`` accepts: every registry name but ``thesis``, the filter the command runs."""


TARGET_SETS = ("auto", "thor", "swisslog1", "generic")
"""Values of ``--targets``: ``auto`` chooses by the log's content (format, and SwissLog1's signature)."""

IMU_TIME_CHANNELS = {"thor": "flight_data.time", "inertialnav": "IMUtime", "apm-mat": "IMU.TimeMS",
                     "ulog": "sensor_combined.timestamp", "uavtrack-npz": "imu.t"}
"""The IMU time channel of each format, as the file names it (for messages)."""


@dataclass(frozen=True)
class EstimateRun:
    """Everything ``uavtrack estimate`` writes: the log, our result, the compared results and the targets.

    ``target_set`` is the table scored (``thor``, ``swisslog1`` or ``generic``), ``warnings`` the warnings
    raised while reading and preparing the log, ``notes`` what was left out and why.
    """

    path: Path
    log_format: str
    log: FlightLog
    config: AttitudeEKFConfig
    result: AttitudeResult
    compared: dict[str, AttitudeResult] = field(default_factory=dict)
    targets: tuple[Target, ...] = ()
    drop_gps: tuple[tuple[float, float], ...] = ()
    target_set: str = "generic"
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    streaming: bool = False

    def hard_iron(self) -> dict[str, Any] | None:
        """The hard-iron fit applied to the log (Thor), for ``meta.json``; None when none was fitted."""
        meta = self.log.meta
        if "hard_iron_offset" not in meta:
            return None
        return {"window_s": meta.get("fit_window"), "offset_G": meta["hard_iron_offset"],
                "radius_G": meta.get("hard_iron_radius"), "residual_rms_G": meta.get("hard_iron_residual"),
                "samples": meta.get("hard_iron_samples"), "problem": meta.get("hard_iron_problem")}


def estimate_config(variant: str = "additive", preset: str = "thesis") -> AttitudeEKFConfig:
    """The filter configuration of ``--variant`` / ``--preset``; a bad value names the option and its choices."""
    try:
        return AttitudeEKFConfig(variant=variant, preset=preset)  # type: ignore[arg-type]
    except ValidationError as exc:
        raise option_error(exc, AttitudeEKFConfig, {"variant": "--variant", "preset": "--preset"}) from None


def parse_window(text: str, option: str) -> tuple[float, float]:
    """Parse one ``T0:T1`` string (seconds, ``T0 < T1``); a malformed one raises :class:`InvalidValueError`.

    Examples
    --------
    >>> parse_window("300:360", "--drop-gps")
    (300.0, 360.0)
    >>> parse_window("360:300", "--drop-gps")
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: --drop-gps: expected finite T0 < T1, found '360:300'
    """
    parts = text.split(":")
    try:
        t0, t1 = (float(p) for p in parts)
    except ValueError:
        raise InvalidValueError(f"{option}: expected T0:T1 in seconds (e.g. 300:360), found {text!r}") from None
    if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
        raise InvalidValueError(f"{option}: expected finite T0 < T1, found {text!r}")
    return t0, t1


def parse_drop_gps(values: Sequence[str]) -> list[tuple[float, float]]:
    """Parse ``T0:T1`` strings (seconds) into intervals; a malformed one raises :class:`InvalidValueError`."""
    return [parse_window(text, "--drop-gps") for text in values]


def _compare_names(compare: Sequence[str]) -> list[str]:
    names = [c.strip() for c in compare if c.strip()]
    unknown = [c for c in names if c not in COMPARABLE]
    if unknown:
        raise InvalidValueError(f"--compare: expected names from {', '.join(COMPARABLE)}, found {', '.join(unknown)}")
    return names


def _target_set(targets: str, run_format: str, log: FlightLog) -> str:
    if targets not in TARGET_SETS:
        raise InvalidValueError(f"--targets: expected one of {', '.join(TARGET_SETS)}, found {targets!r}")
    if targets == "thor" and run_format != "thor":
        raise InvalidValueError(f"--targets thor: the T1-T10 table needs a UMN Thor log (its onboard reference, "
                                f"biases and flight timeline); this log is {run_format}")
    if targets != "auto":
        return targets
    if run_format == "thor":
        return "thor"
    return "swisslog1" if is_swisslog1(log) else "generic"


def _targets(target_set: str, log: FlightLog, result: AttitudeResult, drop_gps: list[tuple[float, float]],
             compared: dict[str, AttitudeResult], swapped: tuple[AttitudeResult, FlightLog] | None) -> list[Target]:
    if target_set == "thor":
        return thor_targets(result, log, drop_gps=drop_gps, compared=compared, swapped=swapped)
    if target_set == "swisslog1":
        return swisslog_targets(result) + generic_targets(result)
    return generic_targets(result)


def _read(path: Path, used_format: str, fit_window: tuple[float, float] | None) -> FlightLog:
    if used_format != "thor":
        if fit_window is not None:
            raise InvalidValueError(f"--fit-window: applies to UMN Thor logs (the only format whose magnetometer is "
                                    f"fitted here); this log is {used_format}")
        return read_log(path, used_format)
    raw = read_umn_thor(path)
    try:
        return prepare_thor(raw, fit_window=fit_window or THOR_FIT_WINDOW)
    except LogFormatError as exc:
        if "hard-iron" not in str(exc):
            raise
        raise LogFormatError(f"{exc} (set the window with --fit-window T0:T1)") from exc


def _check_drop_gps(log: FlightLog, intervals: Sequence[tuple[float, float]]) -> None:
    times = log.gps.t
    for t0, t1 in intervals:
        if times.size == 0:
            raise InvalidValueError(f"--drop-gps {t0:g}:{t1:g}: the log has no GPS epochs to remove")
        if not np.any((times >= t0) & (times <= t1)):
            raise InvalidValueError(
                f"--drop-gps {t0:g}:{t1:g}: removes no GPS epoch; the log's {times.size} GPS epochs span "
                f"{times[0]:.6g}-{times[-1]:.6g} s"
            )


def require_estimate(result: AttitudeResult, log: FlightLog, cfg: AttitudeEKFConfig, where: str) -> None:
    """Raise :class:`LogFormatError` when the filter never left mode 1, so that nothing was estimated.

    Parameters
    ----------
    result : AttitudeResult
        The run of the filter on ``log``.
    log : FlightLog
        The log it ran on (its IMU span goes into the message).
    cfg : AttitudeEKFConfig
        The configuration of the run (its initialization settings go into the message).
    where : str
        The log's name for the message.
    """
    end = result.init.get("t_end_s")
    if end is not None and np.isfinite(end):
        return
    t = log.imu.t
    span = f"{t[0]:.6g}-{t[-1]:.6g} s" if t.size else "no samples"
    raise LogFormatError(
        f"{where}: nothing estimated: the filter stayed in mode 1 (initialization) over the whole log (IMU {span}); "
        f"it needs {cfg.init_s:g} s of valid gyro, accelerometer and magnetometer samples with the aircraft still, "
        f"{cfg.init_timeout_s:g} s of samples, or a detected take-off"
    )


def run_estimate(
    path: Path,
    *,
    log_format: str = "auto",
    config: AttitudeEKFConfig | None = None,
    drop_gps: Sequence[tuple[float, float]] = (),
    compare: Sequence[str] = (),
    backend: str = "auto",
    targets: str = "auto",
    fit_window: tuple[float, float] | None = None,
    streaming: bool = False,
) -> EstimateRun:
    """Read ``path``, run the filter (and the compared estimators) and evaluate the applicable targets.

    Parameters
    ----------
    path : Path
        The flight log.
    log_format : str
        ``"auto"`` (by content) or a format name of :data:`uavtrack.estimation.logs.FORMATS`.
    config : AttitudeEKFConfig, optional
        The filter's configuration (defaults when omitted).
    drop_gps : sequence of (float, float)
        GPS outages to simulate; each must hold at least one GPS epoch of the log.
    compare : sequence of str
        Baselines from :data:`COMPARABLE` to run too.
    backend : str
        ``"auto"``, ``"numpy"`` or ``"numba"`` (:data:`~uavtrack.estimation.attitude.BACKENDS`); any other string
        is an :class:`~uavtrack.errors.InvalidValueError` naming ``--backend``.
    targets : str
        The target table, one of :data:`TARGET_SETS`; ``"auto"`` decides by the log's content.
    fit_window : (float, float), optional
        Hard-iron fit window of a Thor log in s (default ``THOR_FIT_WINDOW``).
    streaming : bool, default False
        Run our filter sample by sample through the step object
        (:func:`~uavtrack.estimation.attitude.replay.run_streaming`) instead of the whole-log loop; the result
        is the same.

    Returns
    -------
    EstimateRun

    Raises
    ------
    LogFormatError
        An unreadable log; IMU time stamps that leave the filter no usable samples (reversed, constant, or
        spanning less than the initialization window); a run that never finished its initialization.
    InvalidValueError
        A bad ``compare``, ``backend``, ``targets``, ``fit_window`` or ``drop_gps`` (outside the log's GPS epochs).
    """
    used_backend = check_backend(backend, "--backend")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = _run(Path(path), log_format, config or AttitudeEKFConfig(), list(drop_gps), _compare_names(compare),
                   used_backend, targets, fit_window, streaming)
    for item in caught:  # raised again under the caller's filters; kept in the run for meta.json
        warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
    return replace(run, warnings=tuple(dict.fromkeys(str(w.message) for w in caught)))


def _run(path: Path, log_format: str, cfg: AttitudeEKFConfig, intervals: list[tuple[float, float]],
         names: list[str], backend: Backend, targets: str, fit_window: tuple[float, float] | None,
         streaming: bool = False) -> EstimateRun:
    if targets not in TARGET_SETS:
        raise InvalidValueError(f"--targets: expected one of {', '.join(TARGET_SETS)}, found {targets!r}")
    used_format = detect_format(path) if log_format == "auto" else log_format
    log = _read(path, used_format, fit_window)
    check_imu_time(log.imu.t, init_s=cfg.init_s, channel=IMU_TIME_CHANNELS.get(used_format, "imu.t"))
    _check_drop_gps(log, intervals)
    target_set = _target_set(targets, used_format, log)
    ours = run_streaming if streaming else run_attitude_ekf
    result = ours(log, cfg, drop_gps=intervals or None, backend=backend)
    require_estimate(result, log, cfg, path.name)
    compared = run_estimators(log, names, cfg, base=result, backend=backend)
    swapped = None
    notes: list[str] = []
    if target_set == "thor" and not intervals:
        try:
            swapped_log = prepare_thor(read_umn_thor(path), fit_window=THOR_SWAPPED_FIT)
        except LogFormatError as exc:
            notes.append(f"T1.swapped_fit not scored: {exc}")
        else:
            swapped = (run_attitude_ekf(swapped_log, cfg, backend=backend), swapped_log)
    scored = _targets(target_set, log, result, intervals, compared, swapped)
    return EstimateRun(path, used_format, log, cfg, result, compared, tuple(scored), tuple(intervals),
                       target_set=target_set, notes=tuple(notes), streaming=streaming)
