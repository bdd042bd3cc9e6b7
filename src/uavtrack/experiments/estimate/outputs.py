"""Files of ``uavtrack estimate``: attitude, wind and innovation tables, targets, metadata, figures.

The files are listed in docs/index.md (the commands) and docs/theory/attitude-filters.md (outputs).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..._files import atomic_open, atomic_write_text, prepare_output_dir
from ...analysis.attitude_scores import reference_at
from ...conventions import RAD_TO_DEG
from ...estimation.attitude.flags import Mode, Sensor
from ...estimation.attitude.result import AttitudeResult
from ...estimation.attitude.updates import INNOVATION_COLUMNS
from ..outputs import write_meta
from .runner import EstimateRun

__all__ = ["ATTITUDE_COLUMNS", "WIND_COLUMNS", "write_estimate"]

ATTITUDE_COLUMNS = ("t_s", "mode", "phi_deg", "theta_deg", "psi_deg", "ref_phi_deg", "ref_theta_deg",
                    "ref_psi_deg", "status")
WIND_COLUMNS = ("t_s", "wind_speed_mps", "wind_from_deg", "pitot_scale")


def _cell(value: float, digits: int) -> str:
    return "" if not np.isfinite(value) else f"{value:.{digits}f}"


def _write_attitude(path: Path, result: AttitudeResult, reference: np.ndarray) -> Path:
    euler = result.euler * RAD_TO_DEG
    ref = reference * RAD_TO_DEG
    with atomic_open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(ATTITUDE_COLUMNS)
        for k in range(result.t.size):
            writer.writerow([
                f"{result.t[k]:.4f}", int(result.mode[k]),
                *(_cell(v, 4) for v in euler[k]), *(_cell(v, 4) for v in ref[k]), int(result.flags[k]),
            ])
    return path


def _write_wind(path: Path, result: AttitudeResult) -> Path:
    inn = result.innovations
    updates = inn["t_s"][(inn["sensor"] == int(Sensor.WIND)) & (inn["accepted"] > 0.5)]
    with atomic_open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(WIND_COLUMNS)
        if result.wind is None:
            return path
        index = np.searchsorted(result.t, updates)
        for k in index[index < result.t.size]:
            writer.writerow([
                f"{result.t[k]:.4f}", _cell(result.wind.speed[k], 4),
                _cell(result.wind.direction_from[k] * RAD_TO_DEG, 3), _cell(result.wind.scale[k], 5),
            ])
    return path


def _write_innovations(path: Path, result: AttitudeResult) -> Path:
    inn = result.innovations
    with atomic_open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([*INNOVATION_COLUMNS[:1], "sensor_name", *INNOVATION_COLUMNS[1:]])
        for row in inn:
            values = [_cell(float(row[name]), 6) for name in INNOVATION_COLUMNS]
            values[1:5] = [str(int(row[name])) for name in ("sensor", "mode", "submode", "dof")]
            writer.writerow([values[0], Sensor(int(row["sensor"])).name.lower(), *values[1:]])
    return path


def write_estimate(run: EstimateRun, out: Path, *, figures: bool = True) -> list[Path]:
    """Write every file of ``uavtrack estimate`` into ``out`` and return the paths.

    Each file is written to a temporary name and renamed into place, so a full disk or an interruption
    never leaves a table cut mid-row; the error (an :class:`~uavtrack.errors.OutputPathError`) names the file.
    """
    prepare_output_dir(out)
    reference = reference_at(run.result.t, run.log.reference)
    written = [
        _write_attitude(out / "attitude.csv", run.result, reference),
        _write_wind(out / "wind.csv", run.result),
        _write_innovations(out / "innovations.csv", run.result),
    ]
    for name, other in run.compared.items():
        written.append(_write_attitude(out / f"attitude_{name}.csv", other, reference_at(other.t, run.log.reference)))
    written.append(atomic_write_text(out / "targets.json", json.dumps([t.as_json() for t in run.targets], indent=2)
                                     + "\n"))
    config = {
        "log": str(run.path),
        "format": run.log_format,
        "reader": run.log.meta.get("reader"),
        "sha256": run.log.meta.get("sha256"),
        "drop_gps": [list(p) for p in run.drop_gps],
        "compare": sorted(run.compared),
        "targets": run.target_set,
        "hard_iron": run.hard_iron(),
        "warnings": list(run.warnings),
        "notes": list(run.notes),
        "backend": run.result.backend,
        "streaming": run.streaming,
        "attitude_ekf": run.config.to_json(),
        "summary": run.result.summary(),
        "modes": {m.name.lower(): int(m) for m in Mode},
    }
    written.append(write_meta(out, "estimate", config))
    if figures:
        from ...reporting.attitude_plots import write_estimate_figures

        compared = {name: (r.t, r.euler) for name, r in run.compared.items()}
        written += write_estimate_figures(out, run.result, reference, compared, title=run.path.name)
    return written
