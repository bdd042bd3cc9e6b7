"""Comparison tables as CSV and Markdown (thesis Tables 2.1, 2.2, 3.1, 3.2)."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import asdict

from ..analysis.comparison import Comparison, ComparisonRun
from ..analysis.findings import Finding

CSV_COLUMNS = (
    "controller", "plant", "disturbed", "Ts1_s", "Ts2_s", "mean_abs_e_phi_deg", "mean_abs_rbar_dps",
    "norm_p_dps", "norm_da_deg", "norm_dr_deg", "rms_p_dps", "rms_da_deg", "rms_dr_deg", "peak_da_deg",
    "peak_dr_deg", "saturated", "e_phi_31s_deg", "e_phi_end_deg", "state_dim",
)
"""The exact header of ``comparison.csv``."""

_METRIC_COLUMNS = CSV_COLUMNS[3:-1]


def _csv_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:.10g}"
    return str(value)


def run_row(run: ComparisonRun) -> dict[str, object]:
    """One CSV row; a diverged run has ``nan`` metrics and ``inf`` settling times."""
    row: dict[str, object] = {"controller": run.controller, "plant": run.plant, "disturbed": run.disturbed}
    if run.metrics is None:
        row.update(dict.fromkeys(_METRIC_COLUMNS, math.nan))
        row.update({"Ts1_s": math.inf, "Ts2_s": math.inf, "saturated": False})
    else:
        row.update(asdict(run.metrics))
    row["state_dim"] = run.state_dim
    return row


def comparison_csv(runs: Sequence[ComparisonRun]) -> str:
    """``comparison.csv`` text: :data:`CSV_COLUMNS`, one row per run."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for run in runs:
        row = run_row(run)
        writer.writerow([_csv_value(row[column]) for column in CSV_COLUMNS])
    return buffer.getvalue()


def _fmt(value: object, digits: int = 3) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isinf(value):
            return "n/s"
        if math.isnan(value):
            return "—"
        return f"{value:.{digits}g}" if abs(value) < 1e-3 and value != 0.0 else f"{value:.{digits}f}"
    return str(value)


DISPLAY_COLUMNS = (
    ("controller", "controller"), ("plant", "plant"), ("disturbed", "dist"), ("Ts1_s", "Ts1"), ("Ts2_s", "Ts2"),
    ("mean_abs_e_phi_deg", "|e_phi|"), ("mean_abs_rbar_dps", "|r_bar|"), ("norm_p_dps", "||p||"),
    ("norm_da_deg", "||da||"), ("norm_dr_deg", "||dr||"), ("peak_da_deg", "pk da"), ("peak_dr_deg", "pk dr"),
    ("saturated", "sat"), ("e_phi_31s_deg", "e31"), ("e_phi_end_deg", "e_end"), ("state_dim", "n_x"),
)
"""Columns of the printed and Markdown tables: (CSV column, heading)."""


TABLE_LEGEND = (
    "Ts1, Ts2 [s]: settling to the 5 % band after the +20 deg and -20 deg reference changes (n/s = never "
    "settles); |e_phi| [deg], |r_bar| [deg/s]: means of the absolute values; ||p|| [deg/s], ||da||, ||dr|| [deg]: "
    "2-norms over the 50 s run; pk: peak |command| [deg]; sat: a surface saturated; e31, e_end [deg]: roll "
    "error at 31 s and at the end; n_x: controller states."
)
"""Units and meaning of the columns, printed under the tables."""


def display_rows(runs: Sequence[ComparisonRun]) -> list[list[str]]:
    """Formatted cells of the printed table, in :data:`DISPLAY_COLUMNS` order."""
    return [[_fmt(run_row(run)[key]) for key, _ in DISPLAY_COLUMNS] for run in runs]


def _cell(text: object) -> str:
    """A Markdown table cell (pipes escaped)."""
    return str(text).replace("|", "\\|")


def state_dimension_markdown(runs: Sequence[ComparisonRun]) -> list[str]:
    """The state-dimension table (thesis Tables 2.2 / 3.2): one row per controller and setting."""
    seen: dict[str, ComparisonRun] = {}
    for run in runs:
        seen.setdefault(run.controller + (" (disturbance variant)" if run.disturbed else ""), run)
    lines = ["| controller | states | which |", "|---|---|---|"]
    lines += [f"| {name} | {run.state_dim} | {run.state_description or '—'} |" for name, run in seen.items()]
    return lines


def findings_markdown(findings: Sequence[Finding]) -> list[str]:
    """The "Thesis findings, side by side" table."""
    lines = ["| thesis finding (LQ tracker) | plant | holds | measured | where it does not |", "|---|---|---|---|---|"]
    lines += ["| " + " | ".join(_cell(c) for c in (f.finding, f.plant, "yes" if f.holds else "no", f.measured,
                                                   f.explanation or "—")) + " |" for f in findings]
    return lines


def comparison_markdown(comparison: Comparison, design_notes: Sequence[str] = (),
                        findings: Sequence[Finding] = (), finding_notes: Sequence[str] = ()) -> str:
    """``comparison.md``: the table, state dimensions, the thesis findings, what did not run, designs."""
    headings = [heading for _, heading in DISPLAY_COLUMNS]
    lines = ["# Roll-doublet comparison", "", TABLE_LEGEND, "",
             "| " + " | ".join(_cell(h) for h in headings) + " |", "|" + "---|" * len(headings)]
    lines += ["| " + " | ".join(_cell(c) for c in cells) + " |" for cells in display_rows(comparison.runs)]
    lines += ["", "## Controller state dimensions (thesis Tables 2.2, 3.2)", "",
              *state_dimension_markdown(comparison.runs)]
    diverged = [run for run in comparison.runs if run.metrics is None]
    if diverged:
        lines += ["", "## Diverged runs", ""]
        lines += [f"- {run.controller} on {run.plant}: {run.result.reason}" for run in diverged]
    if comparison.unavailable:
        lines += ["", "## Controllers without a row", ""]
        lines += [f"- {name}: {reason}" for name, reason in comparison.unavailable]
    if design_notes:
        lines += ["", "## Designs", "", *design_notes]
    if findings:
        lines += ["", "## Thesis findings, side by side", "",
                  "The thesis' findings (thesis Tables 2.1-2.2, 3.1-3.2) checked on our rows.", "",
                  *findings_markdown(findings), *(["", *finding_notes] if finding_notes else [])]
    return "\n".join(lines) + "\n"
