"""Writing a command's output directory: ``meta.json``, tables and figures."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

from .. import __version__
from .._files import atomic_write_text
from ..analysis.comparison import Comparison
from ..analysis.findings import disturbance_findings, no_disturbance_findings
from ..reporting.tables import comparison_csv, comparison_markdown
from .registry import plot_groups


def git_revision() -> str | None:
    """The git revision of the source tree, when it is a git checkout."""
    try:
        completed = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                                   cwd=Path(__file__).resolve().parent, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return completed.stdout.strip() or None if completed.returncode == 0 else None


def write_meta(out: Path, command: str, config: dict[str, Any], seed: int | None = None) -> Path:
    """Write ``out/meta.json`` with the command, its configuration, seed, version and git revision."""
    meta = {"command": command, "config": config, "seed": seed, "uavtrack_version": __version__,
            "git_revision": git_revision()}
    path = out / "meta.json"
    return atomic_write_text(path, json.dumps(meta, indent=2, default=str) + "\n")


FINDING_NOTES = (
    "Every design here was tuned by the same rules and search (`uavtrack tune`, objective in "
    "`uavtrack.experiments.tuning`), whereas the thesis tuned each by hand; settling times are resolved to one "
    "sample (0.04 s), so ranks that differ by a sample or two are ties.",
)
"""Context printed under the findings table."""


def write_comparison(comparison: Comparison, out: Path, design_notes: list[str]) -> list[Path]:
    """Write ``comparison.csv``, ``comparison.md``, ``meta.json`` and the PNG figures into ``out``.

    Figures: each signal of the LQ tracker on every plant (``phi.png``...), every controller on
    one plant in the thesis' two groups (``<plant>_group1.png``, ``<plant>_group2.png``), and an
    overview; ``_disturbed`` marks the runs with the disturbance steps.
    """
    from ..reporting import plots

    out.mkdir(parents=True, exist_ok=True)
    written = [out / "comparison.csv", out / "comparison.md"]
    atomic_write_text(written[0], comparison_csv(comparison.runs))
    findings = no_disturbance_findings(comparison) + disturbance_findings(comparison)
    atomic_write_text(written[1], comparison_markdown(comparison, design_notes, findings, FINDING_NOTES))
    written.append(write_meta(out, "compare", dict(comparison.config)))
    for disturbed in sorted({run.disturbed for run in comparison.runs}):
        runs = [run for run in comparison.runs if run.disturbed == disturbed and run.metrics is not None]
        if not runs:
            continue
        suffix = "_disturbed" if disturbed else ""
        for plant in dict.fromkeys(run.plant for run in runs):
            for group, members in plot_groups():
                chosen = [run for name in members for run in runs if run.plant == plant and run.controller == name]
                if not chosen:
                    continue
                path = out / f"{plant}_{group}{suffix}.png"
                title = f"{plant} plant{' with disturbance steps' if disturbed else ''}: {', '.join(members)}"
                plots.save(plots.group_figure(chosen, title), path)
                written.append(path)
        runs = [run for run in runs if run.controller == "lq-tracker"] or runs
        for key, _ in plots.SIGNALS:
            path = out / f"{key}{suffix}.png"
            plots.save(plots.signal_figure(runs, key, zoom=(4.0, 9.0)), path)
            written.append(path)
        path = out / f"overview{suffix}.png"
        title = "roll doublet" + (" with disturbance steps" if disturbed else "")
        plots.save(plots.overview_figure(runs, title), path)
        written.append(path)
    return written
