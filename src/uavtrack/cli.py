"""Command line: a thin Typer front end over ``uavtrack.experiments`` and ``uavtrack.reporting``."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from .design import LQTracker
from .errors import UavtrackError
from .experiments import load_lq_tracker_config, resolve_plants, run_comparison
from .experiments.config import LQTrackerConfig
from .experiments.outputs import write_comparison, write_meta
from .reporting.tables import DISPLAY_COLUMNS, TABLE_LEGEND, display_rows

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Optimal tracking control and state estimation of small UAVs.")
console = Console()
errors = Console(stderr=True)
TABLE_WIDTH = 180
"""Width the comparison table is laid out for (wider than most terminals' default of 80)."""


class PlantChoice(StrEnum):
    """Values of ``--plant``."""

    design = "design"
    thesis = "thesis"
    sideslip = "sideslip"
    all = "all"


class ControllerChoice(StrEnum):
    """Controllers ``uavtrack design`` knows."""

    lq_tracker = "lq-tracker"


def _fail(exc: Exception) -> None:
    errors.print(f"[bold red]error:[/] {exc}", highlight=False)
    raise typer.Exit(code=2)


def _design_notes(config: LQTrackerConfig, tracker: LQTracker) -> list[str]:
    poles = ", ".join(_complex_text(z) for z in sorted(tracker.closed_loop_eigenvalues, key=abs, reverse=True))
    return [
        f"- lq-tracker: Q1 = diag({config.Q1_diag}), Q2 = diag({config.Q2_diag}), R = diag({config.R_diag}), "
        f"pre-stabilization {config.prestabilize.method} {config.prestabilize.poles or ''}",
        f"- lq-tracker closed-loop poles (A - B K_x): {poles}; DARE residual {tracker.dare_residual:.2e}",
    ]


def _complex_text(z: complex) -> str:
    return f"{z.real:.4f}" if abs(z.imag) < 1e-12 else f"{z.real:.4f}{z.imag:+.4f}j"


@app.command()
def compare(
    plant: Annotated[PlantChoice, typer.Option(help="truth plant(s) to fly the doublet on")] = PlantChoice.all,
    disturbances: Annotated[bool, typer.Option("--disturbances", help="also run with the disturbance steps")] = False,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("results/compare"),
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress display")] = False,
) -> None:
    """Thesis Chapter 2 comparison: design, simulate the roll doublet, print and save the table."""
    try:
        plants = resolve_plants(plant.value)
        config = LQTrackerConfig()
        with Progress(TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn(),
                      console=errors, transient=True, disable=quiet) as bar:
            total = len(plants) * (2 if disturbances else 1)
            task = bar.add_task("designing", total=total)
            comparison = run_comparison(
                plants, disturbances=disturbances,
                progress=lambda text: bar.update(task, advance=1, description=text),
            )
        written = write_comparison(comparison, out, _design_notes(config, config.design()))
    except UavtrackError as exc:
        _fail(exc)
        return
    table = Table(title="Roll-doublet comparison", caption=escape(TABLE_LEGEND))
    for _, heading in DISPLAY_COLUMNS:
        table.add_column(escape(heading), justify="right", no_wrap=True)
    for cells in display_rows(comparison.runs):
        table.add_row(*cells)
    Console(width=max(console.width, TABLE_WIDTH)).print(table, highlight=False)
    for name, reason in comparison.unavailable:
        console.print(f"{name}: {reason}")
    if not quiet:
        console.print(f"wrote {len(written)} files to {out}/")


def design_json(tracker: LQTracker) -> dict[str, object]:
    """The ``--json`` object of ``uavtrack design lq-tracker``."""
    w = tracker.weights
    return {
        "dt": tracker.dt, "A": tracker.system.A.tolist(), "B": tracker.system.B.tolist(),
        "C_r": tracker.system.C.tolist(), "Q1": w.Q1.tolist(), "Q2": w.Q2.tolist(), "R": w.R.tolist(),
        "K_x1": tracker.K_x1.tolist(), "K_x": tracker.K_x.tolist(), "K_S2": tracker.K_S2.tolist(),
        "K_r": tracker.K_r.tolist(), "dare_residual": tracker.dare_residual,
        "closed_loop_eigenvalues": [[float(z.real), float(z.imag)] for z in tracker.closed_loop_eigenvalues],
    }


@app.command()
def design(
    controller: Annotated[ControllerChoice, typer.Argument(help="controller id")],
    config: Annotated[Path | None, typer.Option(help="TOML file overriding the default weights")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("results/design"),
) -> None:
    """Design one controller and print its gains and diagnostics."""
    try:
        settings = load_lq_tracker_config(config)
        tracker = settings.design()
    except UavtrackError as exc:
        _fail(exc)
        return
    payload = design_json(tracker)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{controller.value}.json").write_text(json.dumps(payload, indent=2) + "\n")
    write_meta(out, f"design {controller.value}", settings.model_dump())
    if as_json:
        typer.echo(json.dumps(payload))
        return
    console.print(f"[bold]{controller.value}[/] on the {settings.parameters} design model, dt = {tracker.dt} s")
    for line in _design_notes(settings, tracker):
        console.print(line, highlight=False)
    with np.printoptions(precision=4, suppress=True, linewidth=120):
        for name in ("K_x", "K_S2", "K_r"):
            console.print(f"{name} =\n{getattr(tracker, name)}", highlight=False)


def main() -> None:
    """Entry point."""
    app()


if __name__ == "__main__":
    main()
