"""Command line: a thin Typer front end over ``uavtrack.experiments`` and ``uavtrack.reporting``."""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from contextlib import nullcontext as _nullcontext
from enum import StrEnum
from pathlib import Path
from typing import Annotated, NoReturn, ParamSpec, TypeVar

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from ._files import atomic_write_text, os_error_text, prepare_output_dir
from .errors import InvalidValueError, UavtrackError
from .experiments import resolve_plants, run_comparison
from .experiments.compare import default_configs
from .experiments.config import (
    DEFAULT_MODEL,
    ControllerConfig,
    is_ultrastick,
    load_config,
    model_label,
    model_source,
    on_model,
)
from .experiments.design_output import design_json, design_notes, diagnostic_lines
from .experiments.outputs import write_comparison, write_meta
from .experiments.quadrotor import SCENARIOS as QUADROTOR_SCENARIOS
from .experiments.quadrotor import QuadrotorConfig
from .experiments.quadrotor.config import PLANT_CHOICES
from .experiments.quadrotor.runner import resolve_scenarios, run_and_write
from .experiments.registry import REGISTRY, disturbance_exportable, entry, piecewise_ids, robust_ids
from .experiments.toml_output import config_toml
from .experiments.tuning import start_point
from .experiments.tuning import tune as tune_config
from .reporting.tables import DISPLAY_COLUMNS, TABLE_LEGEND, display_rows

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Optimal tracking control and state estimation of small UAVs.")
console = Console(emoji=False, soft_wrap=True)  # a line of user text (paths) stays one line
errors = Console(stderr=True, emoji=False)
TABLE_WIDTH = 180
"""Width the comparison table is laid out for (wider than most terminals' default of 80)."""


ControllerChoice = StrEnum("ControllerChoice", {name.replace("-", "_"): name for name in REGISTRY})  # type: ignore[misc]
"""Controller ids that ``uavtrack design`` and ``uavtrack tune`` know."""


MODEL_HELP = ("aircraft model: a packaged name (NOMINAL, MOD1, MOD2, MOD3; default: the configuration's "
              "parameters, NOMINAL) or a model file (.toml); see docs/theory/aircraft-models.md")
ModelOption = Annotated[str | None, typer.Option("--model", help=MODEL_HELP)]


def _with_model_record(config: dict[str, object], settings: ControllerConfig) -> dict[str, object]:
    """``config`` with the ``model`` record added when the model is not the default (default: unchanged)."""
    record = settings.model_record()
    return config if record is None else {**config, "model": record}


def _ultrastick_only(command: str, model: str | None) -> None:
    """Refuse, in one line, a ``--model`` other than the default for a command that flies the Ultrastick only."""
    if model is None:
        return
    source = model_source(model)
    if source == DEFAULT_MODEL:
        return
    kind = "an Ultrastick derivative set" if is_ultrastick(source) else "not an Ultrastick model"
    raise InvalidValueError(f"--model {model}: {command} supports the nominal Ultrastick 25e only (NOMINAL); "
                            f"the model is {kind}")


EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT), as shells report it."""

_P = ParamSpec("_P")
_R = TypeVar("_R")


def _fail(exc: Exception) -> NoReturn:
    text = os_error_text(exc) if isinstance(exc, OSError) and not isinstance(exc, UavtrackError) else str(exc)
    errors.print(f"[bold red]error:[/] {escape(' '.join(text.split()))}", highlight=False, soft_wrap=True)
    raise typer.Exit(code=2)


def guarded(command: Callable[_P, _R]) -> Callable[_P, _R]:
    """Run a command so that every fault ends in one line and a documented exit code.

    A :class:`~uavtrack.errors.UavtrackError`, a missing optional dependency or an ``OSError``
    (full disk, a file that vanished) prints ``error: ...`` and exits 2; Ctrl-C prints
    ``interrupted`` and exits 130. Exit codes of the command itself (0, 1) pass through.
    """

    @functools.wraps(command)
    def run(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return command(*args, **kwargs)
        except (UavtrackError, ImportError, OSError) as exc:
            _fail(exc)
        except KeyboardInterrupt:
            errors.print("interrupted", highlight=False)
            raise typer.Exit(code=EXIT_INTERRUPTED) from None

    return run


@app.command()
@guarded
def compare(
    plant: Annotated[str, typer.Option(help="truth plant(s) to fly the doublet on: design, thesis, sideslip, "
                                       "nonlinear (JSBSim 6-DOF), all (the linear ones) or a comma list")] = "all",
    disturbances: Annotated[bool, typer.Option("--disturbances", help="also run with the disturbance steps")] = False,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("results/compare"),
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress display")] = False,
    model: ModelOption = None,
) -> None:
    """Thesis Chapter 2 and 3 comparisons: design, fly the roll doublet, print and save the tables and figures.

    With --model every controller is designed on that model and flown on its truth plants (design, thesis; sideslip when the model has a 4-state form: --plant all leaves it out otherwise, --plant sideslip is refused); --plant nonlinear needs an Ultrastick model.
    """  # noqa: E501 (one paragraph per line: the help rewraps them)
    from .experiments.compare import check_plants

    plants = resolve_plants(plant)
    source = DEFAULT_MODEL if model is None else model_source(model)
    skipped = None
    if source != DEFAULT_MODEL and "sideslip" in plants and "all" in [p.strip() for p in plant.split(",")]:
        from .experiments.config import aircraft_model

        if aircraft_model(source).sideslip_A is None:
            plants = tuple(p for p in plants if p != "sideslip")
            skipped = f"sideslip: skipped (model {aircraft_model(source).name} has no 4-state form)"
    check_plants(plants, source)
    prepare_output_dir(out)
    configs = default_configs(source)
    with Progress(TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn(),
                  console=errors, transient=True, disable=quiet) as bar:
        total = len(plants) * (2 if disturbances else 1) * len(configs)
        task = bar.add_task("designing", total=total)
        comparison = run_comparison(
            plants, disturbances=disturbances, configs=configs,
            progress=lambda text: bar.update(task, advance=1, description=text),
        )
    written = write_comparison(comparison, out, design_notes(configs))
    table = Table(title="Roll-doublet comparison", caption=escape(TABLE_LEGEND))
    for _, heading in DISPLAY_COLUMNS:
        table.add_column(escape(heading), justify="right", no_wrap=True)
    for cells in display_rows(comparison.runs):
        table.add_row(*cells)
    Console(width=max(console.width, TABLE_WIDTH), emoji=False).print(table, highlight=False)
    for name, reason in comparison.unavailable:
        console.print(f"{name}: {reason}")
    if skipped is not None:
        console.print(skipped, highlight=False, markup=False)
    if not quiet:
        console.print(f"wrote {len(written)} files to {out}/")


@app.command()
@guarded
def design(
    controller: Annotated[ControllerChoice, typer.Argument(help="controller id")],
    config: Annotated[Path | None, typer.Option(help="TOML file overriding the default weights")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("results/design"),
    model: ModelOption = None,
) -> None:
    """Design one controller and print its gains and diagnostics (on --model's design model when given)."""
    name = str(controller.value)
    try:
        settings = on_model(load_config(name, config), model)
        prepare_output_dir(out)
        result = settings.design()
    except ImportError as exc:
        _fail(Exception(f"{name} is not available: {exc}"))
    payload = design_json(settings, result)
    atomic_write_text(out / f"{name}.json", json.dumps(payload, indent=2) + "\n")
    write_meta(out, f"design {name}", _with_model_record(settings.to_json(), settings))
    if as_json:
        typer.echo(json.dumps(payload))
        return
    console.print(f"[bold]{name}[/] on the {escape(model_label(settings))} design model, dt = {settings.dt} s")
    for line in design_notes({name: settings}):
        console.print(line, highlight=False)
    for line in diagnostic_lines(result):
        console.print(line, highlight=False)
    for output in getattr(result, "zero_dc_gain_outputs", ()):
        console.print(f"{output} has zero DC gain from the inputs: its constant reference is not fed forward "
                      "(zero column of K_r)", highlight=False, markup=False)
    with np.printoptions(precision=4, suppress=True, linewidth=120):
        for key, value in result.gains().items():
            console.print(f"{key} =\n{np.asarray(value)}", highlight=False)


@app.command()
@guarded
def tune(
    controller: Annotated[ControllerChoice, typer.Argument(help="controller id")],
    config: Annotated[Path | None, typer.Option(help="TOML file with the starting point")] = None,
    plant: Annotated[str, typer.Option(help="truth plant the doublet is flown on")] = "thesis",
    budget: Annotated[int, typer.Option(help="largest number of simulations")] = 400,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("results/tune"),
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress display")] = False,
    model: ModelOption = None,
) -> None:
    """Tune a controller by the thesis' rules (shortest Ts1 + Ts2, overshoot <= 5 %, commands <= 90 % of limits).

    With --model the designs use that model and the doublet is flown on its truth plant --plant.
    """
    from .experiments.compare import check_plants

    name = str(controller.value)
    if budget < 1:
        raise InvalidValueError(f"--budget must be a whole number >= 1 (simulations); got {budget}")
    start = on_model(load_config(name, config), model)
    start_point(start)  # every tunable start value can be searched (before any folder or simulation)
    check_plants(resolve_plants(plant), start.parameters)
    prepare_output_dir(out)
    with Progress(TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn(),
                  console=errors, transient=True, disable=quiet) as bar:
        task = bar.add_task(f"tuning {name}", total=budget)
        result = tune_config(start, plant_id=plant, budget=budget,
                             progress=lambda count, cost: bar.update(task, completed=count,
                                                                     description=f"tuning {name}: {cost:.3f}"))
    tuned = result.config.to_json()
    toml_text = config_toml(tuned)
    atomic_write_text(out / f"{name}.toml", toml_text)
    write_meta(out, f"tune {name}", _with_model_record({"start": start.to_json(), "plant": plant, "budget": budget,
                                                        "tuned": tuned, "evaluations": result.evaluations}, start))
    e0, e1 = result.initial, result.evaluation
    console.print(f"start: Ts1 + Ts2 = {e0.Ts1_s + e0.Ts2_s:.2f} s ({e0.reason}); "
                  f"tuned: Ts1 = {e1.Ts1_s:.2f} s, Ts2 = {e1.Ts2_s:.2f} s, overshoot {100 * e1.overshoot:.1f} % "
                  f"({e1.reason}) after {result.evaluations} simulations", highlight=False)
    typer.echo(toml_text)


class QuadrotorPlant(StrEnum):
    """Values of ``uavtrack quadrotor --plant``."""

    linear = "linear"
    nonlinear = "nonlinear"
    both = "both"


class QuadrotorStart(StrEnum):
    """Values of ``uavtrack quadrotor --x0``."""

    paper = "paper"
    hover = "hover"


QuadrotorScenario = StrEnum(  # type: ignore[misc]
    "QuadrotorScenario", {name.replace("-", "_"): name for name in (*QUADROTOR_SCENARIOS, "all", "list")})
"""Scenario ids of ``uavtrack quadrotor`` plus ``all`` and ``list``."""


@app.command()
@guarded
def quadrotor(
    scenario: Annotated[QuadrotorScenario, typer.Argument(help="scenario id, 'all' or 'list'")],
    plant: Annotated[QuadrotorPlant, typer.Option(help="plant(s) to run on")] = QuadrotorPlant.both,
    seed: Annotated[int, typer.Option(min=0, help="seed of the noise draws")] = 0,
    out: Annotated[Path, typer.Option(help="output directory (one folder per scenario)")] = Path("results/quadrotor"),
    horizon: Annotated[float | None, typer.Option(
        min=0.1, help="horizon [s] (default 20 s for A-C, 30 s else; at most 3600 s)")] = None,
    amp: Annotated[float, typer.Option(min=0.0, help="sine amplitude [m]")] = 5.0,
    omega_max: Annotated[float, typer.Option(min=1.0, help="rotor speed limit [rad/s]")] = 1000.0,
    no_gyro: Annotated[bool, typer.Option("--no-gyro", help="drop the gyroscopic rotor term")] = False,
    kf_inflate: Annotated[float, typer.Option(min=1e-12, help="factor on the KF velocity/rate noise (nonlinear)")
                          ] = 1.0,
    x0: Annotated[QuadrotorStart, typer.Option(help="initial state")] = QuadrotorStart.paper,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress display or summary")] = False,
) -> None:
    """Quadrotor LQR / LQ tracking experiments; exit code 0 only when every check passes."""
    name = str(scenario.value)
    if name == "list":
        for scenario_id in QUADROTOR_SCENARIOS:
            typer.echo(scenario_id)
        return
    names = resolve_scenarios(name)
    prepare_output_dir(out)
    base = QuadrotorConfig(scenario=names[0], plants=PLANT_CHOICES[plant.value], seed=seed, horizon=horizon,
                           amp=amp, omega_max=omega_max, gyro=not no_gyro, kf_inflate=kf_inflate, x0=x0.value)
    with Progress(TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn(),
                  console=errors, transient=True, disable=quiet) as bar:
        task = bar.add_task(f"quadrotor {names[0]}", total=len(names))
        results = run_and_write(names, base, out,
                                progress=lambda done: bar.update(task, advance=1, description=f"done {done}"))
    failed = [(result.config.scenario, c) for result, _ in results for c in result.checks if not c.passed]
    if not quiet:
        table = Table(title="quadrotor checks")
        for heading in ("scenario", "checks passed", "files"):
            table.add_column(heading)
        for result, paths in results:
            passed = sum(c.passed for c in result.checks)
            table.add_row(result.config.scenario, f"{passed}/{len(result.checks)}", str(len(paths)))
        console.print(table)
        for scenario_id, c in failed:
            console.print(f"FAILED {scenario_id}: {c.name}: {c.value} {c.relation} {c.threshold}", highlight=False,
                          markup=False)
        console.print(f"wrote {out}/", highlight=False)
    if failed:
        raise typer.Exit(code=1)


class LogFormatChoice(StrEnum):
    """Values of ``uavtrack estimate --format``."""

    auto = "auto"
    thor = "thor"
    inertialnav = "inertialnav"
    apm_mat = "apm-mat"
    ulog = "ulog"
    uavtrack_npz = "uavtrack-npz"


class BackendChoice(StrEnum):
    """Values of ``uavtrack estimate --backend``."""

    auto = "auto"
    numpy = "numpy"
    numba = "numba"


@app.command()
@guarded
def estimate(
    log: Annotated[Path, typer.Argument(help="flight log (.mat Thor / InertialNav / Mission Planner, .ulg, or the "
                                             ".npz of uavtrack fly)")],
    log_format: Annotated[LogFormatChoice, typer.Option("--format", help="log format")] = LogFormatChoice.auto,
    variant: Annotated[str, typer.Option(help="filter variant: additive (thesis) or mekf")] = "additive",
    preset: Annotated[str, typer.Option(help="thesis (multi-mode) or ref42 (the thesis' ref. [42])")] = "thesis",
    drop_gps: Annotated[list[str] | None, typer.Option("--drop-gps", help="remove GPS epochs in T0:T1 s (repeatable)")
                        ] = None,
    compare: Annotated[str, typer.Option(help="comma-separated baselines to run too: ahrs,ref42")] = "",
    backend: Annotated[BackendChoice, typer.Option(help="numpy, numba, or auto (numba for logs over 400,000 steps)")
                       ] = BackendChoice.auto,
    targets: Annotated[str, typer.Option(help="target table: auto (by the log's content), thor, swisslog1 or "
                                         "generic")] = "auto",
    fit_window: Annotated[str | None, typer.Option("--fit-window", help="hard-iron fit window of a Thor log, "
                                                   "T0:T1 s (default 213:380)")] = None,
    streaming: Annotated[bool, typer.Option("--streaming", help="run the filter sample by sample through its step "
                                            "object (same files as the whole-log run)")] = False,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("results/estimate"),
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the PNG figures")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no summary table")] = False,
) -> None:
    """Attitude and wind estimation on a flight log; exit code 0 only when every applicable target passes."""
    import warnings

    from ._files import FolderLock
    from .experiments.estimate.outputs import write_estimate
    from .experiments.estimate.runner import estimate_config, parse_drop_gps, parse_window, run_estimate

    config = estimate_config(variant, preset)
    window = None if fit_window is None else parse_window(fit_window, "--fit-window")
    intervals = parse_drop_gps(drop_gps or [])
    prepare_output_dir(out)
    with FolderLock(out, "estimate"), (errors.status(f"estimating {log.name}", spinner="dots") if not quiet
                                       else _nullcontext()):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # printed below, one line each, and kept in meta.json
            run = run_estimate(log, log_format=log_format.value, config=config, drop_gps=intervals,
                               compare=compare.split(","), backend=backend.value, targets=targets,
                               fit_window=window, streaming=streaming)
        paths = write_estimate(run, out, figures=not no_figures)
    for text in (*run.warnings, *run.notes):
        errors.print(f"warning: {escape(' '.join(text.split()))}", highlight=False, soft_wrap=True)
    failed = [t for t in run.targets if not t.passed]
    if not quiet:
        table = Table(title=escape(f"estimate {log.name}"), title_justify="left",
                      caption=escape(f"format {run.log_format}, backend {run.result.backend}"
                                     + (", streaming" if run.streaming else "")), caption_justify="left")
        for heading in ("target", "value", "threshold", "passed"):
            table.add_column(heading)
        for target in run.targets:
            value = target.value
            shown = f"{value:.4g}" if isinstance(value, float) else str(value)
            table.add_row(escape(target.id), shown, escape(str(target.threshold)), "yes" if target.passed else "NO")
        Console(width=TABLE_WIDTH, emoji=False).print(table)
        for event in run.result.events:
            console.print(f"mode {event.from_mode} -> {event.to_mode} at {event.t:.2f} s ({event.reason})",
                          highlight=False, markup=False)
        console.print(f"wrote {len(paths)} files to {out}/", highlight=False)
    if failed:
        raise typer.Exit(code=1)


@app.command()
@guarded
def fly(
    plan: Annotated[Path | None, typer.Option(help="flight-plan TOML, or a packaged plan by name: default, "
                                              "identification (default: default)")] = None,
    write_plan: Annotated[Path | None, typer.Option(help="write the default plan to this TOML file to edit, "
                                                    "and exit")] = None,
    case: Annotated[list[str] | None, typer.Option("--case", help="estimator case NOISE/BIAS/WIND, e.g. N/NB/W "
                                                   "(repeatable)")] = None,
    controller: Annotated[ControllerChoice, typer.Option(help="roll-channel controller")] = ControllerChoice.lq_tracker,  # type: ignore[attr-defined]
    seed: Annotated[int, typer.Option(min=0, help="seed of JSBSim and of the sensor noise")] = 0,
    campaign: Annotated[bool, typer.Option("--campaign", help="the six cases of the thesis' HIL campaign "
                                           "(Sec. 4.5, Tables 4.3-4.5) with every estimator: campaign.csv and "
                                           "campaign.md")] = False,
    seeds: Annotated[int, typer.Option(min=1, help="seeds per noisy case with --campaign")] = 5,
    feedback: Annotated[str | None, typer.Option(help="what the roll channel measures: truth, or estimate (the "
                                                 "attitude filter on the in-flight sensors; each case flies its "
                                                 "own trajectory); default: the plan's feedback key")] = None,
    wind_speed: Annotated[float, typer.Option(help="steady wind of the W cases, m/s")] = 6.0,
    wind_from_deg: Annotated[float, typer.Option(help="direction the wind blows from, deg")] = 277.0,
    turbulence: Annotated[str, typer.Option(help="JSBSim turbulence in the W flights: none, light, moderate, "
                                            "severe")] = "none",
    pitot_scale: Annotated[float, typer.Option(help="k_pitot: IAS = V_a / k")] = 1.0,
    drop_gps: Annotated[list[str] | None, typer.Option("--drop-gps", help="GPS outage T0:T1 s (repeatable)")
                        ] = None,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("results/fly"),
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the PNG figures")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress display")] = False,
    force: Annotated[bool, typer.Option("--force", help="let --write-plan overwrite an existing file")] = False,
    model: Annotated[str | None, typer.Option("--model", help="aircraft model: fly flies the JSBSim Ultrastick 25e "
                                              "with the nominal design, so only NOMINAL (or a copy of its file) is "
                                              "accepted")] = None,
) -> None:
    """Fly the nonlinear 6-DOF Ultrastick (JSBSim) through the flight plan with sensors and wind (exit 1 when
    the flight does not complete, or with --campaign when a claim of the thesis' HIL campaign, Sec. 4.5, fails;
    docs/theory/attitude-filters.md)."""
    from ._files import FolderLock
    from .experiments.estimate import parse_drop_gps
    from .experiments.fly.plan_file import write_default_plan
    from .experiments.fly.runner import fly_config, run_fly, run_fly_campaign

    _ultrastick_only("fly", model)
    if write_plan is not None:
        write_default_plan(write_plan, force=force)
        console.print(f"wrote the default flight plan to {write_plan}", highlight=False, markup=False)
        return
    try:
        outages = tuple((t0, t1 - t0) for t0, t1 in parse_drop_gps(drop_gps or []))
        config = fly_config(plan=None if plan is None else str(plan), cases=tuple(case or ("N/NB/W",)),
                            controller=controller.value, seed=seed, seeds=seeds, wind_speed_mps=wind_speed,
                            wind_from_deg=wind_from_deg, turbulence=turbulence, pitot_scale=pitot_scale,
                            gps_dropouts=outages, feedback=feedback)
        prepare_output_dir(out)
        runner_of = run_fly_campaign if campaign else run_fly
        with FolderLock(out, "fly"), (errors.status("flying", spinner="dots") if not quiet
                                      else _nullcontext()) as status:
            def progress(text: str) -> None:
                if status is not None:
                    status.update(escape(text))

            run = runner_of(config, out, progress=progress, figures=not no_figures)
    except (UavtrackError, ImportError, ValueError) as exc:
        _fail(exc)
    summary = run.summary
    table = Table(title="uavtrack fly", title_justify="left")
    for heading in ("flight", "lifted off", "landed", "stopped", "sink m/s", "waypoints", "realtime x"):
        table.add_column(heading)
    for name, record in run.flights.items():
        s = record.summary
        table.add_row(name, str(s.lifted_off), str(s.landed), str(s.stopped), f"{s.max_sink_rate_mps:.2f}",
                      f"{s.waypoints_passed}/{s.waypoints_total}", f"{s.realtime_factor:.0f}")
    Console(width=TABLE_WIDTH, emoji=False).print(table)
    for name, flight in summary["flights"].items():
        onboard = flight.get("onboard_estimator")
        if onboard is not None:
            rms = ", ".join(f"{v:.2f}" for v in onboard["rms_deg"])
            console.print(f"{name}: flown on the attitude filter, airborne error RMS roll, pitch, yaw {rms} deg; "
                          f"wings held level {onboard['held_s']:.1f} s ({onboard['held_airborne_s']:.1f} s airborne)",
                          highlight=False, markup=False)
    if run.closed_loop is not None:
        console.print(f"closed loop: six cases flown on the estimate in {run.closed_loop.wall_s:.0f} s "
                      "(closed_loop.md)", highlight=False, markup=False)
        for label, record in run.closed_loop.flights.items():
            if not record.summary.completed:
                console.print(f"closed loop {label} did not complete: {record.summary.reason}", highlight=False,
                              markup=False)
    if run.campaign is not None:
        for claim in run.campaign.claims:
            console.print(f"{claim.name}: {'holds' if claim.holds else 'does NOT hold'}: {claim.detail}",
                          highlight=False, markup=False)
    else:
        for name, estimate in summary["cases"].items():
            if not estimate["estimated"]:
                console.print(f"{name}: not estimated ({estimate['log']}): {estimate['reason']}", highlight=False,
                              markup=False)
                continue
            rms = ", ".join(f"{v:.2f}" for v in estimate["airborne_rms_deg"])
            console.print(f"{name}: our EKF airborne RMS roll, pitch, yaw {rms} deg ({estimate['log']})",
                          highlight=False, markup=False)
    for name, why in summary.get("not_completed", {}).items():
        console.print(f"flight {name} did not complete: {why}", highlight=False, markup=False)
    console.print(f"wrote {len(run.files)} files to {out}/", highlight=False)
    completed = all(r.summary.completed for r in run.flights.values()) and (
        run.closed_loop is None or all(r.summary.completed for r in run.closed_loop.flights.values()))
    claims_hold = run.campaign is None or all(c.holds for c in run.campaign.claims)
    if not (completed and claims_hold):
        raise typer.Exit(code=1)


@app.command()
@guarded
def identify(
    log: Annotated[Path, typer.Argument(help="flight log with surface channels (.mat Thor, the .npz of uavtrack fly, "
                                             "or any log whose extras hold delta_a and delta_r)")],
    segment: Annotated[list[str], typer.Option("--segment", help="identification range T0:T1 s (repeatable, "
                                                                  ">= 10 s each)")],
    validate: Annotated[list[str] | None, typer.Option("--validate", help="validation range T0:T1 s (repeatable)")
                        ] = None,
    delay_s: Annotated[float | None, typer.Option("--delay-s", help="input delay [s]; default: estimated on a grid "
                                                                     "0 ... --max-delay-s")] = None,
    max_delay_s: Annotated[float, typer.Option("--max-delay-s", help="largest delay of the grid [s]")] = 0.3,
    base: Annotated[str, typer.Option("--base", help="model giving the actuator, washout, sample time, inertias and "
                                                      "the values of derivatives the data do not determine")
                    ] = "NOMINAL",
    servo_hz: Annotated[float | None, typer.Option("--servo-hz", help="natural frequency of the surface servos "
                                                                       "[Hz] (default: the base model's)")] = None,
    servo_damping: Annotated[float | None, typer.Option("--servo-damping", help="damping of the servos "
                                                                                 "(default: the base model's)")
                             ] = None,
    window_s: Annotated[float, typer.Option("--window-s", help="length of the re-initialised windows [s]")] = 4.0,
    sideslip: Annotated[bool | None, typer.Option("--sideslip/--no-sideslip", help="fit the 4-state model with the "
                                                   "vane's sideslip (default: when the log has one)")] = None,
    name: Annotated[str, typer.Option("--name", help="name of the identified model (and of NAME.toml)")
                    ] = "identified",
    log_format: Annotated[LogFormatChoice, typer.Option("--format", help="log format")] = LogFormatChoice.auto,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("results/identify"),
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the PNG figures")] = False,
) -> None:
    """Identify the lateral-directional model of an aircraft from a flight log; write a model file.

    Equation-error start values, then an output-error fit of the 4-state model (3-state without a sideslip vane) on re-initialised windows through the known servo, the input delay on a grid, standard errors corrected for coloured residuals; derivatives the data do not determine are held at the base model's values and said so. Writes NAME.toml (a model file for --model), identify.json, figures and meta.json (docs/theory/identification.md).
    """  # noqa: E501 (one paragraph per line: the help rewraps them)
    from ._files import FolderLock
    from .experiments.identify.job import IdentifySettings, parse_segments, run_identify, write_identify

    for option, value in (("--max-delay-s", max_delay_s), ("--window-s", window_s)):
        if not (np.isfinite(value) and value > 0):
            raise InvalidValueError(f"{option}: expected a positive number of seconds, found {value}")
    if delay_s is not None and not (np.isfinite(delay_s) and 0 <= delay_s <= 2.0):
        raise InvalidValueError(f"--delay-s: expected a delay in [0, 2] s, found {delay_s}")
    settings = IdentifySettings(
        segments=parse_segments(segment, "--segment"), validation=parse_segments(validate or [], "--validate"),
        delay_s=delay_s, max_delay_s=max_delay_s, window_s=window_s, base=base, servo_hz=servo_hz,
        servo_damping=servo_damping, sideslip=sideslip, name=name, log_format=log_format.value)
    prepare_output_dir(out)
    with FolderLock(out, "identify"), errors.status(f"identifying {log.name}", spinner="dots"):
        run = run_identify(log, settings)
        paths = write_identify(run, out, figures=not no_figures)
    r = run.result
    table = Table(title=escape(f"identify {log.name}: {settings.name}"), title_justify="left",
                  caption=escape(f"delay {r.delay_s:.3f} s; standard errors corrected for coloured residuals"),
                  caption_justify="left")
    for heading in ("derivative", "estimate", "std error", "note"):
        table.add_column(heading)
    for derivative in r.structure.free:
        error = r.standard_errors.get(derivative)
        table.add_row(derivative, f"{r.estimates[derivative]:.4g}", "" if error is None else f"{error:.3g}",
                      escape(r.held.get(derivative, "")))
    Console(width=TABLE_WIDTH, emoji=False).print(table)
    fits = r.fit_table()
    for label, values in fits.items():
        baseline = run.baseline.identification_fit if label == "identification" else run.baseline.validation_fit
        ours = ", ".join(f"{k} {v:.1f}" for k, v in values.items())
        theirs = "" if baseline is None else ", ".join(f"{k} {v:.1f}" for k, v in zip(r.outputs, baseline, strict=True))
        console.print(f"{label} fit %: ours {ours}; N4SID {theirs}", highlight=False, markup=False)
    console.print(f"wrote {len(paths)} files to {out}/ (model file {settings.name}.toml)", highlight=False,
                  markup=False)


class PrecisionChoice(StrEnum):
    """Values of ``uavtrack export --precision``."""

    double = "double"
    float = "float"


EXPORT_CONTROLLER_HELP = (f"controller id: {', '.join(n for n in REGISTRY if n not in piecewise_ids())} (linear "
                          f"form) or {', '.join(piecewise_ids())} (piecewise-linear form, conditional integration)")
"""``uavtrack export CONTROLLER``'s help: the registry's controllers by export form."""
EXPORT_VARIANT_HELP = ("nominal, or disturbance: the variant of the disturbance runs (exports for "
                       f"{', '.join(disturbance_exportable())}; the UDEB variants do not)")
"""``--variant``'s help: the registry's controllers whose disturbance variant has a linear form."""


@app.command("export")
@guarded
def export_c(
    controller: Annotated[str | None, typer.Argument(help=EXPORT_CONTROLLER_HELP)] = None,
    config: Annotated[Path | None, typer.Option(help="TOML file overriding the default weights")] = None,
    precision: Annotated[PrecisionChoice, typer.Option(help="C type of every number")] = PrecisionChoice.double,
    prefix: Annotated[str | None, typer.Option(help="C name of the module and prefix of its symbols (default: the "
                                               "controller id with _ for -)")] = None,
    out: Annotated[Path | None, typer.Option(help="export folder (new, empty or an earlier export)")] = None,
    variant: Annotated[str, typer.Option(help=EXPORT_VARIANT_HELP)] = "nominal",
    check: Annotated[Path | None, typer.Option("--check", help="recompile this export folder and compare it with "
                                               "the Python design of its meta.json (exit 1 on a mismatch)")] = None,
    model: ModelOption = None,
) -> None:
    """Write a controller as a self-contained C99 module (NAME.h, NAME.c, NAME_demo.c, README.md, meta.json).

    All nine controllers export: six as their linear form, integral-ff, pid and lq-servo as a piecewise-linear form (integrating / frozen integrator and the anti-windup test). The export compares the compiled module with Python (double: 1e-12 rad; float: a per-sample bound). See docs/theory/c-export.md.

    Not to be confused with `uavtrack robustness export DIR`, which writes a campaign's per-corner results as a CSV table: this command writes code for the flight computer.
    """  # noqa: E501 (one paragraph per line: the help rewraps them)
    from .experiments.export import check_export, export_controller

    if check is not None:
        if controller is not None or out is not None or variant != "nominal" or model is not None:
            raise InvalidValueError("--check DIR takes no CONTROLLER, --out, --variant or --model; it checks an "
                                    "existing export with the model its meta.json records")
        report = check_export(check)
        for case in ("roll_doublet", "random"):
            result = report[case]
            bound = f", largest difference / bound {result['max_diff_over_bound']:.3g}" if "max_bound" in result else ""
            console.print(f"{case}: max |u_C - u_Python| = {result['max_abs_diff']:.3g} rad ({report['precision']}"
                          f"{bound}): {'ok' if result['passed'] else 'MISMATCH'}", highlight=False, markup=False)
        if not report["ok"]:
            raise typer.Exit(code=1)
        return
    if controller is None:
        raise InvalidValueError("CONTROLLER is required (or --check DIR)")
    if out is None:
        raise InvalidValueError("--out DIR is required: the folder the C module is written to")
    result = export_controller(controller, config, precision=precision.value, prefix=prefix, out=out,
                               variant=variant, model=model)
    if result.comparison is not None:
        for case in ("roll_doublet", "random"):
            console.print(f"{case}: max |u_C - u_Python| = {result.comparison[case]['max_abs_diff']:.3g} rad",
                          highlight=False, markup=False)
    else:
        console.print("no C compiler found: the code was written but not compared with Python", highlight=False,
                      markup=False)
    console.print(f"wrote {len(result.files)} files to {out}/", highlight=False, markup=False)
    if result.comparison is not None and not result.comparison["ok"]:
        raise typer.Exit(code=1)


robustness_app = typer.Typer(no_args_is_help=True, help="Stochastic robustness campaigns (thesis Chapter 5).")
app.add_typer(robustness_app, name="robustness")


RobustController = StrEnum("RobustController", {name.replace("-", "_"): name  # type: ignore[misc]
                                                for name in robust_ids()})
"""Values of ``uavtrack robustness run --controller``: the registry's controllers the robustness kernel runs."""
ROBUST_DEFAULT = RobustController(robust_ids()[0])
"""The default of ``--controller``: the first of them (the LQ tracker)."""


@robustness_app.command("run")
@guarded
def robustness_run(
    controller: Annotated[RobustController, typer.Option(help="tracker to campaign")] = ROBUST_DEFAULT,
    levels: Annotated[str | None, typer.Option(help="levels in %: START:STOP:STEP or a comma list (default 0:90:5; "
                                               "with --uncertainty model 15: the level of the non-identified "
                                               "parameters' rules)")] = None,
    limit_corners: Annotated[int | None, typer.Option(min=1, help="first N corners of each level (quick runs)")
                             ] = None,
    workers: Annotated[int | None, typer.Option(min=1, help="worker processes (default: one per CPU)")] = None,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address tcp://HOST:PORT")] = None,
    scheduler_timeout: Annotated[float, typer.Option(help="seconds to wait for the Dask scheduler to answer (> 0)")
                                 ] = 10.0,
    resume: Annotated[bool, typer.Option("--resume", help="complete an interrupted campaign in --out")] = False,
    force_new: Annotated[bool, typer.Option("--force-new", help="move a campaign already in --out aside to "
                                            "<out>.old-K and start afresh")] = False,
    seed: Annotated[int, typer.Option(min=0, help="seed of the measurement noise")] = 0,
    noise_mode: Annotated[str, typer.Option(help="measurement noise: common (one realisation for all corners), "
                                            "per_corner or off")] = "common",
    delay: Annotated[str, typer.Option(help="truth-plant delay model: pade2 (the thesis'), exact (fractional "
                                       "samples) or integer")] = "pade2",
    chunk: Annotated[int, typer.Option(min=1, help="corners per chunk")] = 2048,
    mode: Annotated[str, typer.Option(help="corners (binary distribution, all 2^n) or mc (Monte Carlo)")
                    ] = "corners",
    samples: Annotated[int | None, typer.Option(min=1, help="realisations per level with --mode mc; with "
                                                "--uncertainty model the derivative samples (and points per "
                                                "ellipsoid) per group, default 512")] = None,
    dist: Annotated[str, typer.Option(help="Monte Carlo distribution: uniform, normal or corner")] = "uniform",
    out: Annotated[Path, typer.Option(help="campaign folder")] = Path("results/robustness"),
    quiet: Annotated[bool, typer.Option("--quiet", help="final summary only")] = False,
    model: Annotated[str | None, typer.Option("--model", help="aircraft model: with --uncertainty thesis NOMINAL "
                                              "(or a copy of its file) only; with --uncertainty model a model "
                                              "file with an [uncertainty] table (docs/theory/aircraft-models.md)")
                     ] = None,
    uncertainty: Annotated[str, typer.Option(help="thesis (percentage levels of the nominal derivatives) or model "
                                             "(the --model file's identified covariance: Monte Carlo and the 1, 2, "
                                             "3-sigma ellipsoids)")] = "thesis",
) -> None:
    """Run a campaign: every corner of every level, stability, saturation, settling; ``summary.json``.

    With --uncertainty model the controllers are designed on --model's design model and flown on plants built from it, with its derivatives drawn from the identified covariance (--samples N draws, and N points on each k-sigma ellipsoid, k = 1, 2, 3); the actuator, delay and estimator lag keep the thesis' rules at --levels. See docs/theory/robustness-campaign.md.
    """  # noqa: E501 (one paragraph per line: the help rewraps them)
    if uncertainty not in ("thesis", "model"):
        raise InvalidValueError(f"--uncertainty: expected one of thesis, model, found {uncertainty!r}")
    source = None
    if uncertainty == "thesis":
        if model is not None and model_source(model) != DEFAULT_MODEL:
            raise InvalidValueError(f"--model {model}: robustness run --uncertainty thesis varies the nominal "
                                    "Ultrastick 25e by the thesis' percentage levels (NOMINAL only); for a model file "
                                    "with an [uncertainty] table use --uncertainty model")
    elif model is None:
        raise InvalidValueError("--uncertainty model needs --model FILE: a model file with an [uncertainty] table "
                                "(docs/theory/aircraft-models.md)")
    else:
        source = model_source(model)
    from .experiments.robustness import ProgressPrinter
    from .experiments.robustness.job import DEFAULT_MODEL_LEVELS, levels_from_text, robustness_config, run_robustness

    try:
        text = levels if levels is not None else DEFAULT_MODEL_LEVELS if source is not None else "0:90:5"
        grid = levels_from_text(text, controller.value)
        extra = {} if source is None else {"uncertainty": "model", "model": source}
        config = robustness_config(controller=controller.value, levels_pct=grid, limit_corners=limit_corners,
                                   seed=seed, chunk_size=chunk, mode=mode, samples=samples, distribution=dist,
                                   noise_mode=noise_mode, delay=delay, **extra)
        printer = ProgressPrinter(entry(controller.value).short, quiet=quiet)
        outcome, summary = run_robustness(config, out, resume=resume, force_new=force_new, workers=workers,
                                          scheduler=scheduler, scheduler_timeout=scheduler_timeout,
                                          progress=printer)
    except (UavtrackError, ImportError, ValueError) as exc:
        _fail(exc)
    printer.summary(outcome)
    if summary is not None and not quiet:
        grouped = "group" in summary
        table = Table(title=escape(f"robustness {controller.value}" + (
            f" on {summary['model']['name']} (identified covariance)" if grouped else "")), title_justify="left")
        for heading in (("group",) if grouped else ()) + ("level %", "n_valid", "PI", "PI upper", "P_sat",
                                                          "Ts1 max s", "Ts2 max s"):
            table.add_column(heading)
        for i, level in enumerate(summary["levels_pct"]):
            row = [summary[key][i] for key in ("n_valid", "PI", "PI_upper", "P_sat", "Ts1_max_s", "Ts2_max_s")]
            first = (summary["group"][i],) if grouped else ()
            table.add_row(*first, f"{level:g}", *("-" if v is None else f"{v:.4g}" for v in row))
        Console(width=TABLE_WIDTH, emoji=False).print(table)
        if grouped:
            console.print(f"note: {summary['non_identified']}", highlight=False, markup=False)
            console.print(f"wrote {out}/summary.json, comparison.md, envelopes.npz and report/", highlight=False,
                          markup=False)
        else:
            console.print(f"wrote {out}/summary.json, comparison.md and report/", highlight=False, markup=False)
    if outcome.exit_code:
        raise typer.Exit(code=outcome.exit_code)


@robustness_app.command("report")
@guarded
def robustness_report(
    out: Annotated[Path, typer.Argument(help="campaign folder")],
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the figures")] = False,
    envelope_level: Annotated[float | None, typer.Option(help="level [%] of the envelope figure, one of the "
                                                         "campaign's (default 15 when it has it)")] = None,
) -> None:
    """Rebuild ``summary.json`` from the chunk files; write ``comparison.md`` and the figures."""
    from .experiments.robustness.job import report_campaign

    try:
        report_campaign(out, figures=not no_figures, envelope_level=envelope_level)
    except (UavtrackError, OSError, ValueError) as exc:
        _fail(exc)
    typer.echo((out / "comparison.md").read_text(), nl=False)


@robustness_app.command("replay")
@guarded
def robustness_replay(
    out: Annotated[Path, typer.Argument(help="campaign folder")],
    corner: Annotated[str, typer.Option(help="LEVEL_POSITION,CORNER (e.g. 7,1234: the L07 chunks, corner 1234)")],
) -> None:
    """Re-simulate one corner with its trajectories; writes ``DIR/replay/L<i>_C<c>.png``."""
    from .experiments.robustness.job import replay_corner
    from .reporting.robustness_report import write_replay_figure

    try:
        position, corner_id = (int(part) for part in corner.split(","))
    except ValueError:
        _fail(InvalidValueError(f"--corner: expected LEVEL_POSITION,CORNER such as 7,1234, found {corner!r}"))
    try:
        replay = replay_corner(out, position, corner_id)
    except (UavtrackError, OSError, ValueError) as exc:
        _fail(exc)
    path = write_replay_figure(out / "replay" / f"L{position:02d}_C{corner_id:06d}.png", replay)
    console.print(f"level {replay['level_pct']:g} %, corner {corner_id}: Ts = {replay['settling_s']} s, "
                  f"saturated {replay['saturated']}; wrote {path}", highlight=False, markup=False)


@robustness_app.command("export")
@guarded
def robustness_export(
    out: Annotated[Path, typer.Argument(help="campaign folder")],
    csv_path: Annotated[Path | None, typer.Option("--csv", help="output CSV (default DIR/corners.csv)")] = None,
) -> None:
    """Every corner's results (validity, stability, ρ, saturation, settling, norms, gains) as one CSV."""
    from .experiments.robustness.job import export_corners

    target = csv_path or out / "corners.csv"
    try:
        rows = export_corners(out, target)
    except (UavtrackError, OSError, ValueError) as exc:
        _fail(exc)
    console.print(f"wrote {rows} corners to {target}", highlight=False, markup=False)


models_app = typer.Typer(no_args_is_help=True, help="Aircraft model files: the packaged models and your own.")
app.add_typer(models_app, name="models")


@models_app.command("list")
@guarded
def models_list() -> None:
    """List the packaged aircraft models (use a name or a model file with ``models show``)."""
    from .models.aircraft_file import PACKAGED_MODELS, load_aircraft_model

    table = Table(title="Aircraft models", title_justify="left")
    for heading in ("name", "source", "states", "trim airspeed m/s", "sample time s", "standard errors"):
        table.add_column(heading)
    for name in PACKAGED_MODELS:
        model = load_aircraft_model(name)
        table.add_row(escape(model.name), escape(model.provenance.source), model.states, f"{model.trim_airspeed:g}",
                      f"{model.sample_time:g}", "yes" if model.covariance is not None else "no")
    Console(width=max(console.width, TABLE_WIDTH), emoji=False).print(table, highlight=False)


@models_app.command("show")
@guarded
def models_show(
    model: Annotated[str, typer.Argument(help="packaged name (NOMINAL, MOD1, MOD2, MOD3) or a model file (.toml)")],
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Show one aircraft model: derivatives, actuator, delay, washout, provenance."""
    from .models.aircraft_file import load_aircraft_model

    loaded = load_aircraft_model(model)
    payload = loaded.to_json()
    if as_json:
        typer.echo(json.dumps(payload))
        return
    console.print(f"[bold]{escape(loaded.name)}[/] ({escape(loaded.origin)}): {escape(loaded.description)}",
                  highlight=False)
    table = Table(title=escape("3-state derivatives [p, r, phi] (per rad)"), title_justify="left")
    for name in payload["three_state"]:
        table.add_column(name, justify="right")
    table.add_row(*(f"{value:.10g}" for value in payload["three_state"].values()))
    console.print(table, highlight=False)
    with np.printoptions(precision=6, suppress=True, linewidth=120):
        if loaded.sideslip_A is not None:
            console.print(f"4-state [v, p, r, phi] (v in m/s): A =\n{loaded.sideslip_A}\nB =\n{loaded.sideslip_B}",
                          highlight=False, markup=False)
        console.print(f"disturbance G (rows p', r' for [d_L, d_N], 1/(kg m^2)) =\n{loaded.disturbance_matrix}",
                      highlight=False, markup=False)
    act = loaded.actuator
    shape = f"2nd order, {act.natural_frequency_hz:g} Hz, damping {act.damping:g}" if act.order == 2 else \
        f"1st order, {act.natural_frequency_hz:g} Hz"
    rate = "none" if act.rate_limit_deg_s is None else f"{act.rate_limit_deg_s:g} deg/s"
    lines = [
        f"trim airspeed {loaded.trim_airspeed:g} m/s; sample time {loaded.sample_time:g} s",
        f"actuator: {shape}; limits aileron {act.aileron_limit_deg:g} deg, rudder {act.rudder_limit_deg:g} deg; "
        f"rate limit {rate}",
        f"input delay {loaded.input_delay:g} s ({loaded.input_delay_steps} samples; 2nd-order Pade in design)",
        f"washout s / (s + {loaded.washout_corner:g})",
        f"conventions: aileron {loaded.conventions['aileron']}, rudder {loaded.conventions['rudder']}",
        "standard errors: " + (", ".join(f"{k} {v:.4g}" for k, v in loaded.standard_errors.items()) or "none"),
        f"source: {loaded.provenance.source} ({loaded.provenance.date})",
        f"citation: {loaded.provenance.citation}",
    ]
    if loaded.provenance.notes:
        lines.append(f"notes: {loaded.provenance.notes}")
    for line in lines:
        console.print(line, highlight=False, markup=False)


def main() -> None:
    """Entry point."""
    app()


if __name__ == "__main__":
    main()
