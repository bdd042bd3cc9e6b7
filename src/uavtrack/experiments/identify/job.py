"""What ``uavtrack identify LOG`` does (docs/theory/identification.md).

Read the log, take its lateral channels, identify the model on the ``--segment`` ranges, score it and the
subspace baseline on the ``--validate`` ranges, and write the model file, ``identify.json``, ``meta.json``
and the figures. Everything is computed before the first file is written, so a failed run leaves no
output that looks complete; each file is written atomically and ``meta.json`` last.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ... import __version__
from ..._files import atomic_write_text
from ...errors import InvalidValueError
from ...estimation.identification import (
    ActuatorSpec,
    IdentificationOptions,
    LateralIdentification,
    identify_lateral,
    lateral_channels,
)
from ...estimation.identification.output_error import model_fit, offset_outputs
from ...estimation.identification.windows import nrmse_fit_percent
from ...estimation.logs import detect_format, read_log, read_umn_thor, sha256_of
from ...estimation.logs.types import FlightLog
from ...models.aircraft_file import load_aircraft_model
from ...models.aircraft_model import AircraftModel
from ..estimate.runner import parse_window
from ..outputs import git_revision
from .baseline import SubspaceBaseline, subspace_baseline
from .model_file import base_values, file_delay, identified_model_text

__all__ = ["IdentifyRun", "IdentifySettings", "parse_segments", "run_identify", "write_identify"]

MODEL_NAME_HELP = "letters, digits, '_', '-', '.'; at most 64 characters"


@dataclass(frozen=True)
class IdentifySettings:
    """The options of ``uavtrack identify``."""

    segments: tuple[tuple[float, float], ...]
    validation: tuple[tuple[float, float], ...] = ()
    delay_s: float | None = None
    max_delay_s: float = 0.3
    window_s: float = 4.0
    base: str = "NOMINAL"
    servo_hz: float | None = None
    servo_damping: float | None = None
    sideslip: bool | None = None
    name: str = "identified"
    log_format: str = "auto"


@dataclass(frozen=True)
class IdentifyRun:
    """An identification, its baseline and what the files need."""

    settings: IdentifySettings
    log_path: Path
    log_format: str
    log_sha256: str
    result: LateralIdentification
    baseline: SubspaceBaseline
    free_start_fit: dict[str, dict[str, float]]
    model_text: str
    model: AircraftModel
    base: AircraftModel
    actuator: ActuatorSpec


def parse_segments(values: Sequence[str], option: str) -> tuple[tuple[float, float], ...]:
    """``T0:T1`` strings of ``option`` (seconds) as ranges.

    Examples
    --------
    >>> parse_segments(["230:530", "533:578"], "--segment")
    ((230.0, 530.0), (533.0, 578.0))
    """
    return tuple(parse_window(text, option) for text in values)


def _read(path: Path, log_format: str) -> tuple[FlightLog, str]:
    used = detect_format(path) if log_format == "auto" else log_format
    if used == "thor":
        # the logged rates, with the onboard bias estimate removed; a per-segment offset absorbs the rest
        return read_umn_thor(path, add_onboard_bias=False), used
    return read_log(path, used), used


def _actuator(base: AircraftModel, settings: IdentifySettings) -> ActuatorSpec:
    actuator = base.actuator
    if settings.servo_hz is None and settings.servo_damping is None:
        return ActuatorSpec(actuator.order, actuator.natural_frequency, actuator.damping)
    hz = actuator.natural_frequency_hz if settings.servo_hz is None else settings.servo_hz
    damping = actuator.damping if settings.servo_damping is None else settings.servo_damping
    for option, value in (("--servo-hz", hz), ("--servo-damping", damping)):
        if value is None or not (np.isfinite(value) and value > 0):
            raise InvalidValueError(f"{option}: expected a positive number, found {value}")
    return ActuatorSpec(2, 2.0 * np.pi * float(hz), float(damping) if damping is not None else None)


def _check_name(name: str) -> None:
    if not re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", name):
        raise InvalidValueError(f"--name: expected {MODEL_NAME_HELP}, found {name!r}")


def run_identify(log_path: Path, settings: IdentifySettings) -> IdentifyRun:
    """Identify the lateral model of the log at ``log_path`` (no files written).

    Raises
    ------
    InvalidValueError, LogFormatError
        Bad options, a log without the channels, bad segments (see :func:`identify_lateral`).
    """
    _check_name(settings.name)
    if not settings.segments:
        raise InvalidValueError("--segment: expected at least one T0:T1 identification range")
    base = load_aircraft_model(settings.base)
    actuator = _actuator(base, settings)
    log, used_format = _read(Path(log_path), settings.log_format)
    channels = lateral_channels(log)
    sideslip = channels.beta is not None if settings.sideslip is None else settings.sideslip
    if sideslip and channels.beta is None:
        raise InvalidValueError("--sideslip: the log has no sideslip channel (air.aos); use --no-sideslip")
    options = IdentificationOptions(sideslip=sideslip, window_s=settings.window_s, delay_s=settings.delay_s,
                                    max_delay_s=settings.max_delay_s)
    result = identify_lateral(channels, list(settings.segments), list(settings.validation), actuator=actuator,
                              base_values=base_values(base, sideslip), options=options)
    order = len(result.outputs)
    baseline = subspace_baseline(result.identification.data,
                                 None if result.validation is None else result.validation.data,
                                 order, result.weights, offset_outputs(result.structure))
    free_start: dict[str, dict[str, float]] = {}
    for label, part in (("identification", result.identification), ("validation", result.validation)):
        if part is not None:
            fit = model_fit(result.structure, result.estimates, part.data, channels.dt, result.weights, actuator,
                            free_start=True)
            free_start[label] = dict(zip(result.outputs, map(float, nrmse_fit_percent(part.data.y, fit.simulated)),
                                         strict=True))
    sha = str(log.meta.get("sha256") or sha256_of(Path(log_path)))
    text, model = identified_model_text(result, base, actuator, name=settings.name, log_name=Path(log_path).name,
                                        log_sha256=sha)
    return IdentifyRun(settings=settings, log_path=Path(log_path), log_format=used_format, log_sha256=sha,
                       result=result, baseline=baseline, free_start_fit=free_start, model_text=text, model=model,
                       base=base, actuator=actuator)


def _fits(values: np.ndarray | None, outputs: tuple[str, ...]) -> dict[str, float] | None:
    return None if values is None else dict(zip(outputs, map(float, values), strict=True))


def identify_json(run: IdentifyRun) -> dict[str, Any]:
    """The content of ``identify.json``."""
    r = run.result
    names = list(r.fitted_names)
    return {
        "model": run.settings.name,
        "structure": "4-state [v, p, r, phi]" if r.structure.sideslip else "3-state [p, r, phi]",
        "outputs": list(r.outputs),
        "estimates": r.estimates,
        "standard_errors": r.standard_errors,
        "cramer_rao_standard_errors": r.white_standard_errors,
        "correlation": {"names": names, "matrix": [[float(v) for v in row] for row in r.correlation]},
        "held": r.held,
        "equation_error_start": r.start,
        "kinematics": r.structure.kinematics,
        "trim": {"airspeed_mps": r.structure.airspeed, "alpha_deg": float(np.degrees(r.structure.alpha)),
                 "theta_deg": float(np.degrees(r.structure.theta))},
        "delay": {"identified_s": r.delay_s, "estimated": run.settings.delay_s is None,
                  "grid_cost": {f"{k:.4f}": v for k, v in r.delay_costs.items()},
                  "model_file_s": file_delay(r.delay_s, run.base.sample_time)},
        "actuator": {"order": run.actuator.order, "natural_frequency_rad_s": run.actuator.natural_frequency,
                     "damping": run.actuator.damping},
        "segments": [list(s) for s in r.segments],
        "validation_segments": [list(s) for s in r.validation_segments],
        "window_s": run.settings.window_s,
        "windows": {"identification": r.identification.data.windows,
                    "validation": 0 if r.validation is None else r.validation.data.windows},
        "fit_percent": {
            "ours": r.fit_table(),
            "ours_free_initial_states": run.free_start_fit,
            "subspace_baseline": {"identification": _fits(run.baseline.identification_fit, r.outputs),
                                  "validation": _fits(run.baseline.validation_fit, r.outputs),
                                  "order": run.baseline.order, "method": "N4SID (nfoursid), free initial states"},
        },
        "output_weights": [float(w) for w in r.weights],
        "surfaces": r.surface_rule,
        "base_model": run.base.name,
        "log": {"path": str(run.log_path), "format": run.log_format, "sha256": run.log_sha256},
        "notes": [
            "standard_errors: Fisher information corrected for coloured residuals (Morelli & Klein 1997)",
            "equation-error start values on closed-loop data are biased by the feedback; only the output-error "
            "estimates are reported as the model",
            "held derivatives are not determined by these data; their values are the base model's",
        ],
    }


def write_identify(run: IdentifyRun, out: Path, *, figures: bool = True) -> list[Path]:
    """Write ``<name>.toml``, ``identify.json``, the figures and, last, ``meta.json`` into ``out``."""
    paths = [atomic_write_text(out / f"{run.settings.name}.toml", run.model_text),
             atomic_write_text(out / "identify.json", json.dumps(identify_json(run), indent=2) + "\n")]
    if figures:
        from ...reporting.identification_plots import write_identification_figures

        paths += write_identification_figures(run.result, out)
    meta = {"command": "identify", "log": str(run.log_path), "log_sha256": run.log_sha256,
            "settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(run.settings).items()},
            "uavtrack_version": __version__, "git_revision": git_revision(),
            "files": [p.name for p in paths]}
    paths.append(atomic_write_text(out / "meta.json", json.dumps(meta, indent=2, default=str) + "\n"))
    return paths
