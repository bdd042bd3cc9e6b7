"""``uavtrack fly --campaign --feedback estimate``: the roll doublets flown on the truth and on the estimate.

The estimator campaign (:mod:`.campaign`) flies one trajectory per wind setting with the truth fed back, as
the thesis' HIL tests did. The closed-loop rows add, for each of the six cases of thesis Section 4.5, a flight
of its own with the case's sensors and the attitude filter in the loop (:func:`~.flights.fly_case`), and set
its roll-doublet metrics (:func:`~uavtrack.analysis.flight_metrics.flight_doublets`) beside those of the
flight on the truth in the same wind: ``closed_loop.csv`` (one row per case, feedback and doublet) and
``closed_loop.md``; ``flight.json`` gets the in-flight estimator errors and the wall time.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..._files import atomic_open, atomic_write_text
from ...analysis.flight_metrics import FlightDoublet, OnboardErrors, flight_doublets, onboard_errors
from ...estimation.attitude.runner import Backend
from ...sim.fixed_wing.record import FlightRecord
from .cases import ESTIMATOR_CASES
from .flights import FlightSetup, fly_case

__all__ = ["CLOSED_LOOP_COLUMNS", "ClosedLoopResult", "closed_loop_markdown", "run_closed_loop", "write_closed_loop"]

CLOSED_LOOP_COLUMNS = ("case", "feedback", "doublet", "start_s", "Ts1_s", "Ts2_s", "steady_error_deg")
"""Columns of ``closed_loop.csv``; a settling time that never came (outside the 5 % band at the end) is empty."""


@dataclass(frozen=True)
class ClosedLoopResult:
    """The closed-loop flights of the six cases and their doublets beside those of the truth flights."""

    flights: Mapping[str, FlightRecord]
    """Case label -> its flight on the estimate."""
    doublets: Mapping[tuple[str, str], tuple[FlightDoublet, ...]]
    """``(case, feedback)`` -> the doublets, ``feedback`` "truth" (the campaign's flight in the case's wind) or
    "estimate"."""
    errors: Mapping[str, OnboardErrors | None]
    """Case label -> the in-flight filter's airborne error."""
    wall_s: float
    """Wall time of the six flights on the estimate [s]."""

    def to_json(self) -> dict[str, Any]:
        """``flight.json``'s ``closed_loop`` entry."""
        cases = {}
        for case, record in self.flights.items():
            errors = self.errors[case]
            cases[case] = {"completed": record.summary.completed, "status": str(record.summary.status),
                           "onboard_estimator": None if errors is None else errors.to_json(),
                           "doublets": {feedback: [d.to_json() for d in self.doublets[case, feedback]]
                                        for feedback in ("truth", "estimate")}}
        return {"wall_s": round(self.wall_s, 2), "cases": cases}


def run_closed_loop(setup: FlightSetup, truth_flights: Mapping[str, FlightRecord], *, backend: Backend = "auto",
                    progress: Callable[[str], None] | None = None) -> ClosedLoopResult:
    """Fly each case of thesis Section 4.5 on the estimate; its doublets beside those of ``truth_flights``.

    ``truth_flights`` is the campaign's ``{"NW": ..., "W": ...}`` (flown on the truth).
    """
    flights: dict[str, FlightRecord] = {}
    doublets: dict[tuple[str, str], tuple[FlightDoublet, ...]] = {}
    errors: dict[str, OnboardErrors | None] = {}
    on_truth = {name: flight_doublets(record) for name, record in truth_flights.items()}
    start = time.perf_counter()
    for case in ESTIMATOR_CASES:
        if progress is not None:
            progress(f"closed loop: flying {case.label} on the estimate")
        record = fly_case(setup, case, backend=backend)
        flights[case.label] = record
        doublets[case.label, "truth"] = on_truth["W" if case.wind else "NW"]
        doublets[case.label, "estimate"] = flight_doublets(record)
        errors[case.label] = onboard_errors(record)
    return ClosedLoopResult(flights, doublets, errors, time.perf_counter() - start)


def _cell(value: float) -> str:
    return f"{value:.3f}" if math.isfinite(value) else ""


def closed_loop_markdown(result: ClosedLoopResult) -> str:
    """``closed_loop.md``: per case, the doublet metrics on the truth and on the estimate, and the filter's error."""
    lines = ["# Closed loop: the roll channel on the truth and on the attitude filter", "",
             f"Six flights on the estimate, {result.wall_s:.1f} s of wall time. Ts1, Ts2: 5 % settling times of the "
             "true roll angle after the doublet's two steps (never: outside the band at the end of the half); "
             "steady: mean |φ − φ_ref| over the last second of each half. Means over the doublets.", "",
             "| case | completed | Ts1 truth [s] | Ts1 estimate [s] | Ts2 truth [s] | Ts2 estimate [s] | "
             "steady truth [deg] | steady estimate [deg] | filter RMS φ, θ, ψ [deg] |",
             "|---|---|---:|---:|---:|---:|---:|---:|---|"]
    for case, record in result.flights.items():
        cells = []
        for name in ("Ts1_s", "Ts2_s", "steady_error_deg"):
            for feedback in ("truth", "estimate"):
                values = [getattr(d, name) for d in result.doublets[case, feedback]]
                finite = [v for v in values if math.isfinite(v)]
                never = len(values) - len(finite)
                text = f"{sum(finite) / len(finite):.2f}" if finite else "never"
                cells.append(text + (f" ({never} never)" if finite and never else ""))
        errors = result.errors[case]
        rms = "" if errors is None else ", ".join(f"{v:.2f}" for v in errors.rms_deg)
        lines.append(f"| {case} | {'yes' if record.summary.completed else '**no**'} | " + " | ".join(cells)
                     + f" | {rms} |")
    lines.append("")
    return "\n".join(lines)


def write_closed_loop(result: ClosedLoopResult, out: Path) -> list[Path]:
    """Write ``closed_loop.csv`` and ``closed_loop.md`` into ``out`` (atomically)."""
    csv_path, md_path = out / "closed_loop.csv", out / "closed_loop.md"
    with atomic_open(csv_path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CLOSED_LOOP_COLUMNS)
        for (case, feedback), doublets in result.doublets.items():
            for i, d in enumerate(doublets):
                writer.writerow([case, feedback, i, f"{d.start_s:.3f}", _cell(d.Ts1_s), _cell(d.Ts2_s),
                                 _cell(d.steady_error_deg)])
    atomic_write_text(md_path, closed_loop_markdown(result))
    return [csv_path, md_path]
