"""Files of ``uavtrack fly``: the logs, the truth, ``flight.json``, ``campaign.csv`` and ``campaign.md``."""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..._files import atomic_open, atomic_path, atomic_write_text
from ...analysis.attitude_campaign import ANGLES, CAMPAIGN_COLUMNS, CampaignRow
from ...analysis.flight_metrics import flight_doublets, onboard_errors
from ...sim.fixed_wing.record import FlightRecord
from .campaign import CampaignResult, result_summary

__all__ = ["campaign_markdown", "flight_json", "flight_summary_json", "save_truth", "write_campaign"]

_TRUTH_FIELDS = ("t", "pos_ned", "vel_ned", "q_wxyz", "euler", "omega_body", "specific_force_body", "airspeed",
                 "alpha", "beta", "wheels_on_ground", "airframe_contact", "surfaces", "throttle", "wind_ned",
                 "commands", "phase", "waypoint", "phi_ref", "lateral_command", "lateral_saturated")


def save_truth(record: FlightRecord, path: Path) -> Path:
    """The whole 200 Hz flight record as a compressed ``.npz`` (``phase_names`` alongside)."""
    arrays: dict[str, Any] = {name: np.asarray(getattr(record, name)) for name in _TRUTH_FIELDS}
    arrays["phase_names"] = np.array(record.phase_names)
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, **arrays)
    return Path(path)


def flight_summary_json(flights: Mapping[str, FlightRecord]) -> dict[str, Any]:
    """``flight.json``: the summary keys over every flight flown (all must hold) and each flight's own summary.

    ``lifted_off``, ``landed``, ``stopped`` hold when they hold for every flight; ``max_sink_rate_mps`` is the
    largest, ``waypoints_passed`` the smallest and ``realtime_factor`` the slowest of them.
    """
    summaries = {name: record.summary for name, record in flights.items()}
    sinks = [s.max_sink_rate_mps for s in summaries.values() if np.isfinite(s.max_sink_rate_mps)]
    return {
        "lifted_off": all(s.lifted_off for s in summaries.values()),
        "landed": all(s.landed for s in summaries.values()),
        "stopped": all(s.stopped for s in summaries.values()),
        "max_sink_rate_mps": max(sinks) if sinks else None,
        "waypoints_passed": min(s.waypoints_passed for s in summaries.values()),
        "waypoints_total": max(s.waypoints_total for s in summaries.values()),
        "realtime_factor": min(s.realtime_factor for s in summaries.values()),
        "flights": {name: flight_json(record) for name, record in flights.items()},
    }


def flight_json(record: FlightRecord) -> dict[str, Any]:
    """One flight's entry of ``flight.json``: its summary, what the roll channel measured, its roll doublets
    (:func:`~uavtrack.analysis.flight_metrics.flight_doublets`) and, flown on the estimate, the on-board
    filter's airborne error against the truth (:func:`~uavtrack.analysis.flight_metrics.onboard_errors`)."""
    errors = onboard_errors(record)
    return {**record.summary.to_json(), "feedback": record.plan.feedback,
            "doublets": [d.to_json() for d in flight_doublets(record)],
            "onboard_estimator": None if errors is None else errors.to_json()}


def _write_csv(rows: Iterable[CampaignRow], path: Path) -> None:
    with atomic_open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=CAMPAIGN_COLUMNS)
        writer.writeheader()
        for row in rows:
            record = row.as_record()
            writer.writerow({key: (f"{value:.4f}" if isinstance(value, float) else value)
                             for key, value in record.items()})


def _summary_rows(rows: Sequence[CampaignRow], estimator: str, window: str) -> list[CampaignRow]:
    """The rows a table shows: the ``mean`` row of a noisy case, the only row of the others."""
    chosen = [r for r in rows if r.estimator == estimator and r.window == window]
    noisy = {r.case for r in chosen if r.seed == "mean"}
    return [r for r in chosen if r.case not in noisy or r.seed == "mean"]


def _estimator_table(rows: Sequence[CampaignRow], estimator: str, window: str) -> list[str]:
    lines = ["| case | | φ [deg] | θ [deg] | ψ [deg] |", "|---|---|---:|---:|---:|"]
    for row in _summary_rows(rows, estimator, window):
        for label, values in (("MIN", row.minimum_deg), ("MAX", row.maximum_deg), ("MEAN", row.mean_abs_deg)):
            lines.append(f"| {row.case} | {label} | " + " | ".join(f"{v:.3f}" for v in values) + " |")
    return lines


def campaign_markdown(result: CampaignResult, flights: Mapping[str, FlightRecord], seeds: int) -> str:
    """``campaign.md``: the claims, one table per estimator and window (thesis Tables 4.3-4.5), the extra runs."""
    lines = [
        "# Synthetic estimator campaign (thesis Sections 4.4.1 and 4.5)",
        "",
        "Our JSBSim model of the Ultrastick 25e, our autopilot and our sensor noise levels, not the thesis' HIL "
        "data: the numbers may legitimately differ from Tables 4.3-4.5. MIN and MAX are the signed extremes of "
        "wrap(estimate − truth), MEAN the mean of its absolute value; the window runs from the end of mode 1 to "
        f"the end of the log. Noisy cases: the mean over {seeds} seed{'s' if seeds > 1 else ''} (each seed is in "
        "campaign.csv).",
        "",
        "| flight | lifted off | landed | stopped | sink rate m/s | waypoints | realtime factor |",
        "|---|---|---|---|---:|---:|---:|",
    ]
    for name, record in flights.items():
        s = record.summary
        lines.append(f"| {name} | {s.lifted_off} | {s.landed} | {s.stopped} | {s.max_sink_rate_mps:.2f} | "
                     f"{s.waypoints_passed}/{s.waypoints_total} | {s.realtime_factor:.0f} |")
    lines += ["", "## Pass criteria", "", "| claim | holds | numbers |", "|---|---|---|"]
    for claim in result.claims:
        lines.append(f"| {claim.name} | {'yes' if claim.holds else '**no**'} | {claim.detail} |")
    for name, reason in result.unavailable.items():
        lines += ["", f"{name}: not run ({reason})."]
    for window, title in (("whole", "whole run"), ("airborne", "airborne part")):
        for estimator in result.estimators:
            lines += ["", f"## {estimator}, {title}", "", *_estimator_table(result.rows, estimator, window)]
    lines += ["", "## Extra runs (init-offset, B-late, pitot scale 1.05), whole run", ""]
    lines += ["| run | estimator | | φ [deg] | θ [deg] | ψ [deg] |", "|---|---|---|---:|---:|---:|"]
    for row in (r for r in result.extra_rows if r.window == "whole"):
        for label, values in (("MIN", row.minimum_deg), ("MAX", row.maximum_deg), ("MEAN", row.mean_abs_deg)):
            lines.append(f"| {row.case} | {row.estimator} | {label} | " + " | ".join(f"{v:.3f}" for v in values)
                         + " |")
    for note in result.notes:
        lines += ["", note]
    lines.append("")
    return "\n".join(lines)


def write_campaign(result: CampaignResult, flights: Mapping[str, FlightRecord], out: Path, seeds: int
                   ) -> list[Path]:
    """Write ``campaign.csv`` (every row), ``campaign.md`` and ``campaign.json`` (claims) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path, json_path = out / "campaign.csv", out / "campaign.md", out / "campaign.json"
    _write_csv(result.rows, csv_path)
    atomic_write_text(md_path, campaign_markdown(result, flights, seeds))
    atomic_write_text(json_path, json.dumps({**result_summary(result), "angles": list(ANGLES)}, indent=2))
    return [csv_path, md_path, json_path]
