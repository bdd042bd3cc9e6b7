"""Writing a quadrotor scenario's folder ``DIR/<scenario>/`` (docs/theory/quadrotor-experiments.md, outputs).

``meta.json``, ``metrics.json`` (metrics plus the ``checks`` list), ``trajectory_<plant>.csv``, the
tables (CSV and Markdown) and the figures (PNG and PDF).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import scipy

from ..._files import atomic_open, atomic_write_text
from ...models.quadrotor import INPUT_NAMES, STATE_NAMES
from ...status import RunStatus
from ..outputs import write_meta
from .scenarios import ScenarioResult, Table


def _clean(value: Any) -> Any:
    """JSON-ready copy: mappings to dicts, arrays to lists, non-finite floats to ``None``."""
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(float(value)) else None
    return value


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.6g}"
    return str(value)


def write_table(table: Table, out: Path) -> list[Path]:
    """Write ``<name>.csv`` and ``<name>.md``."""
    csv_path, md_path = out / f"{table.name}.csv", out / f"{table.name}.md"
    with atomic_open(csv_path, newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(table.columns)
        writer.writerows([[_cell(v) for v in row] for row in table.rows])
    lines = [f"# {table.title or table.name}", "", "| " + " | ".join(table.columns) + " |",
             "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in table.rows]
    atomic_write_text(md_path, "\n".join(lines) + "\n")
    return [csv_path, md_path]


def write_trajectories(result: ScenarioResult, out: Path) -> list[Path]:
    """``trajectory_<plant>.csv``: one row per sample of every run on that plant.

    Columns: run, t, the 12 states, du (4), u (4), r (12, empty where not referenced), omega_1..4,
    saturated and status. The input columns of the final sample are empty.
    """
    written = []
    header = ["run", "t", *STATE_NAMES, *(f"du_{n}" for n in ("dT", "tau_phi", "tau_theta", "tau_psi")),
              *(f"u_{n}" for n in INPUT_NAMES), *(f"r_{n}" for n in STATE_NAMES),
              *(f"omega_{i}" for i in range(1, 5)), "saturated", "status"]
    for plant in dict.fromkeys(run.plant for run in result.runs):
        path = out / f"trajectory_{plant}.csv"
        with atomic_open(path, newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(header)
            for run in (r for r in result.runs if r.plant == plant):
                for k in range(run.t.size):
                    has_input = k < run.steps
                    du = run.du[k] if has_input else [None] * 4
                    u = run.u[k] if has_input else [None] * 4
                    omega = run.omega[k] if has_input else [None] * 4
                    saturated = int(run.saturated[k]) if has_input else ""
                    status = run.status if k == run.t.size - 1 else RunStatus.OK
                    row = [run.label, f"{run.t[k]:.6g}", *(repr(float(v)) for v in run.x[k]),
                           *(_num(v) for v in du), *(_num(v) for v in u), *(_num(v) for v in run.reference[k]),
                           *(_num(v) for v in omega), saturated, status]
                    writer.writerow(row)
        written.append(path)
    return written


def _num(value: Any) -> str:
    if value is None:
        return ""
    number = float(value)
    return repr(number) if math.isfinite(number) else ""


def write_scenario(result: ScenarioResult, out: Path) -> list[Path]:
    """Write every output of ``result`` into ``out`` (created if needed); returns the written paths."""
    from ...reporting import quadrotor_plots as plots
    from ...reporting.plots import save as save_figure

    out.mkdir(parents=True, exist_ok=True)
    cfg = result.config
    config = cfg.to_json()
    config.update(numpy_version=np.__version__, scipy_version=scipy.__version__)
    written = [write_meta(out, f"quadrotor {cfg.scenario}", config, seed=cfg.seed)]
    metrics = {"scenario": cfg.scenario, "passed": result.passed, **_clean(result.metrics),
               "checks": [_clean(c.to_json()) for c in result.checks]}
    path = out / "metrics.json"
    atomic_write_text(path, json.dumps(metrics, indent=2) + "\n")
    written.append(path)
    written += write_trajectories(result, out)
    for table in result.tables:
        written += write_table(table, out)
    shown = [result.runs[i] for i in result.plotted] or list(result.runs)
    title = f"quadrotor {cfg.scenario}"
    written += save_figure(plots.states_figure(shown, title), out / "states.png", formats=plots.FORMATS)
    written += save_figure(plots.error_figure(shown, title), out / "tracking_error.png", formats=plots.FORMATS)
    written += save_figure(plots.inputs_figure(shown, title, cfg.omega_max), out / "inputs.png", formats=plots.FORMATS)
    return written
