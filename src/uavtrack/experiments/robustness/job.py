"""``uavtrack robustness run``, ``report``, ``replay`` and ``export``: a whole campaign in a folder.

Outputs, storage and resume: docs/theory/robustness-campaign.md.

Faults these commands handle (issue 13): the output folder is checked before any work; the campaign
folder is locked while a run or a report writes into it (``run`` and ``report`` refuse a folder
another process holds, naming its pid); every chunk is checked on load (id, campaign hash, the
sha256 of ``done.jsonl``), so a damaged, swapped or rewritten chunk is refused with the file named
and ``--resume`` suggested; ``summary.json``, ``comparison.md``, ``corners.csv`` and the figures are
written atomically. ``export`` and ``replay`` take no lock: they read a consistent snapshot, since a
committed chunk never changes and every one they read is verified.
"""

from __future__ import annotations

import json
import math
import shlex
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..._files import FolderLock, atomic_open, atomic_write_bytes, atomic_write_text, prepare_output_dir
from ...analysis.robustness.corners import LevelGrid, parse_levels
from ...errors import InvalidValueError, OutputPathError
from ...models.ultrastick import SAMPLE_TIME
from ...option_errors import option_error
from ..config import model_record
from ..outputs import write_meta
from .campaign import (
    RobustnessConfig,
    assemble_levels,
    campaign_plan,
    campaign_setup,
    group_of_block,
    robustness_chunk,
    summary_from_levels,
)
from .driver import CampaignOutcome, Progress, check_scheduler_timeout, run_campaign
from .executors import DEFAULT_SCHEDULER_TIMEOUT_S
from .plan import canonical_json
from .store import CampaignError, CampaignStore, NoCampaignError

__all__ = [
    "DEFAULT_ENVELOPE_LEVEL",
    "DEFAULT_MODEL_LEVELS",
    "DEFAULT_MODEL_SAMPLES",
    "OPTION_OF_FIELD",
    "export_corners",
    "levels_from_text",
    "replay_corner",
    "report_campaign",
    "resume_command",
    "robustness_config",
    "run_robustness",
]

DEFAULT_ENVELOPE_LEVEL = 15.0
"""Level [%] of the envelope figure when ``--envelope-level`` is not given (drawn only when in the grid)."""
DEFAULT_MODEL_LEVELS = "15"
"""``--levels`` of a model campaign when none is given: the level of the non-identified parameters' rules [%]."""
DEFAULT_MODEL_SAMPLES = 512
"""``--samples`` of a model campaign when none is given (derivative samples and points per ellipsoid)."""

OPTION_OF_FIELD = {
    "controller": "--controller",
    "levels_pct": "--levels",
    "limit_corners": "--limit-corners",
    "seed": "--seed",
    "chunk_size": "--chunk",
    "mode": "--mode",
    "samples": "--samples",
    "distribution": "--dist",
    "noise_mode": "--noise-mode",
    "delay": "--delay",
    "uncertainty": "--uncertainty",
    "model": "--model",
}
"""Command-line option of each :class:`RobustnessConfig` field that ``uavtrack robustness run`` sets."""


def levels_from_text(text: str, controller: str) -> tuple[float, ...]:
    """``"0:90:5"`` or ``"0,35"`` validated against the controller's parameter set.

    Parameters
    ----------
    text : str
        ``START:STOP:STEP`` (inclusive stop) or a comma list, in percent.
    controller : str
        ``"lq-tracker"`` or ``"minimax"``; its parameter set bounds the levels.

    Returns
    -------
    tuple of float
        The levels in percent, sorted and distinct.

    Raises
    ------
    InvalidValueError
        A malformed, unsorted, duplicated or negative grid, or a level the parameter set cannot take.

    Examples
    --------
    >>> levels_from_text("0:20:5", "lq-tracker")
    (0.0, 5.0, 10.0, 15.0, 20.0)
    >>> levels_from_text("0,35", "minimax")
    (0.0, 35.0)
    """
    parameters = RobustnessConfig(controller=controller).parameters()  # type: ignore[arg-type]
    try:
        return tuple(float(level) for level in parse_levels(text, parameters).levels_pct)
    except InvalidValueError as exc:
        raise InvalidValueError(f"--levels {text!r}: {exc}") from exc


def robustness_config(**fields: Any) -> RobustnessConfig:
    """The :class:`RobustnessConfig` of ``uavtrack robustness run``'s options, with the options' own messages.

    Parameters
    ----------
    **fields
        Field values of :class:`RobustnessConfig` (``mode``, ``samples``, ``distribution``, ...).

    Returns
    -------
    RobustnessConfig

    Raises
    ------
    InvalidValueError
        One line naming the option (``--mode``, ``--dist``, ``--noise-mode``, ``--delay``, ...), the
        allowed values and the value given; ``--samples`` outside Monte Carlo mode.

    Examples
    --------
    >>> robustness_config(mode="grid")
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: --mode: expected one of corners, mc, found 'grid'
    """
    try:
        config = RobustnessConfig(**fields)
    except ValidationError as exc:
        raise option_error(exc, RobustnessConfig, OPTION_OF_FIELD) from exc
    if config.is_model():
        return _model_config(config, fields)
    if config.model is not None:
        raise InvalidValueError(f"--model {config.model}: a model file's derivatives are campaigned with "
                                "--uncertainty model only")
    if config.mode != "mc" and config.samples is not None:
        raise InvalidValueError(f"--samples {config.samples}: realisations are drawn in Monte Carlo mode only "
                                "(--mode mc); corners mode runs every corner (limit them with --limit-corners)")
    if config.mode != "mc" and "distribution" in fields and config.distribution != "uniform":
        raise InvalidValueError(f"--dist {config.distribution}: a distribution is drawn from in Monte Carlo mode "
                                "only (--mode mc)")
    return config


def _model_config(config: RobustnessConfig, fields: dict[str, Any]) -> RobustnessConfig:
    """A model campaign's config, checked in one line each: the model, its table, the options it takes."""
    from ...analysis.robustness.model_uncertainty import check_campaign_model

    if config.model is None:
        raise InvalidValueError("--uncertainty model needs --model FILE: a model file with an [uncertainty] table "
                                "(docs/theory/aircraft-models.md)")
    if config.mode != "corners" or ("distribution" in fields and config.distribution != "uniform"):
        raise InvalidValueError(f"--mode {config.mode}, --dist {config.distribution}: --uncertainty model draws the "
                                "derivatives from the model's covariance (--samples N) and flies the thesis' binary "
                                "corners of the other parameters; leave --mode and --dist out")
    aircraft = config.aircraft()
    try:
        check_campaign_model(aircraft, with_inertias=config.controller == "minimax", sample_time=SAMPLE_TIME)
    except InvalidValueError as exc:
        raise InvalidValueError(f"{exc} (--model {config.model})") from None
    record = model_record(config.model)
    LevelGrid(config.levels_pct).check_parameters(config.parameters())
    update = {"samples": DEFAULT_MODEL_SAMPLES if config.samples is None else config.samples,
              "model_sha256": None if record is None else record["sha256"]}
    return RobustnessConfig(**{**config.model_dump(), **update})


def resume_command(config: RobustnessConfig, out: Path) -> str | None:
    """The ``uavtrack robustness run ... --resume`` command that completes the campaign of ``config`` in ``out``.

    ``None`` when the campaign used a setting the command line cannot give.
    """
    defaults = RobustnessConfig()
    for name in RobustnessConfig.model_fields:
        if name not in OPTION_OF_FIELD and name not in ("kernel", "model_sha256") \
                and getattr(config, name) != getattr(defaults, name):
            return None

    def level_text(level: float) -> str:
        short = f"{level:g}"
        return short if float(short) == level else repr(level)

    words = ["uavtrack", "robustness", "run", "--controller", config.controller,
             "--levels", ",".join(level_text(level) for level in config.levels_pct)]
    for name, option in OPTION_OF_FIELD.items():
        if name in ("controller", "levels_pct"):
            continue
        value = getattr(config, name)
        if value is not None and value != getattr(defaults, name):
            words += [option, str(value)]
    words += ["--out", str(out), "--resume"]
    return " ".join(shlex.quote(word) for word in words)


def _hint(config: RobustnessConfig, out: Path) -> str:
    command = resume_command(config, out)
    return f"run `{command}`" if command else "run the campaign's `uavtrack robustness run` command again with --resume"


def _other_command(folder: Path) -> str | None:
    """The command named by ``folder/meta.json`` when it is not ``robustness run``, else ``None``."""
    try:
        command = json.loads((folder / "meta.json").read_text(encoding="utf-8")).get("command")
    except (OSError, ValueError, AttributeError):
        return None
    return None if not isinstance(command, str) or command == "robustness run" else command


def _campaign_store(out: Path) -> tuple[CampaignStore, RobustnessConfig]:
    """The store and config of the campaign in ``out`` (it must exist); the messages advise the resume command."""
    folder = Path(out)
    if not folder.exists():
        raise NoCampaignError(f"{folder}: no such folder; give the --out folder of a `uavtrack robustness run`")
    if not folder.is_dir():
        raise NoCampaignError(f"{folder}: is a file, not a campaign folder")
    store = CampaignStore(folder)
    if not store.has_manifest():
        other = _other_command(folder)
        where = f" (it holds the output of `uavtrack {other}`)" if other else ""
        raise NoCampaignError(f"{folder} holds no robustness campaign: no manifest.json{where}")
    config = _config_of(store)
    store.resume_hint = _hint(config, folder)
    return store, config


def _config_of(store: CampaignStore) -> RobustnessConfig:
    settings = {key: value for key, value in store.load_manifest()["config"].items() if key != "engine_version"}
    try:
        return RobustnessConfig.model_validate(settings)
    except ValidationError as exc:
        raise CampaignError(f"{store.manifest_path}: the campaign config is not one this version reads "
                            f"({option_error(exc, RobustnessConfig, OPTION_OF_FIELD)})") from exc


def _envelope_level(config: RobustnessConfig, requested: float | None) -> float | None:
    """The grid level of the envelope figure: ``requested`` (which must be on the grid), else 15 % when present."""
    if requested is None:
        return DEFAULT_ENVELOPE_LEVEL if DEFAULT_ENVELOPE_LEVEL in config.levels_pct else None
    for level in config.levels_pct:
        if math.isclose(level, requested, rel_tol=0.0, abs_tol=1e-9):
            return level
    levels = ", ".join(f"{level:g}" for level in config.levels_pct)
    raise InvalidValueError(f"--envelope-level {requested:g}: the campaign has no such level; its levels are "
                            f"{levels} (%)")


def report_campaign(out: Path, *, figures: bool = True, envelope_level: float | None = None) -> dict[str, Any]:
    """Rebuild ``summary.json`` from the chunk files and write ``comparison.md`` and the figures.

    Parameters
    ----------
    out : Path
        The campaign folder.
    figures : bool
        Also write ``report/*.png``.
    envelope_level : float, optional
        Level [%] of ``report/envelopes.png``; it must be one of the campaign's levels. By default the
        15 % level, drawn only when the grid has it.

    Returns
    -------
    dict
        The summary.

    Raises
    ------
    NoCampaignError
        ``out`` is missing, a file, or holds no campaign manifest.
    InvalidValueError
        ``envelope_level`` is off the campaign's grid (checked before anything is written).
    DamagedFileError
        A chunk file is damaged (truncated, changed, swapped); nothing is written.
    CampaignError
        The campaign is incomplete.
    FolderLockedError
        A run (or another report) holds the folder.
    OutputPathError
        A write failed (disk full...); every file written is complete or absent.
    """
    store, config = _campaign_store(out)
    level = _envelope_level(config, envelope_level)
    with FolderLock(store.out, "robustness report"):
        return _write_report(store, config, figures=figures, envelope_level=level)


def _write_report(store: CampaignStore, config: RobustnessConfig, *, figures: bool,
                  envelope_level: float | None) -> dict[str, Any]:
    """Check and load every chunk, then write ``summary.json``, ``comparison.md`` and the figures (atomically)."""
    out = store.out
    plan = store.plan()
    loaded = store.load_chunks()
    levels = assemble_levels([(spec, loaded[spec.chunk_id]) for spec in plan])
    summary = summary_from_levels(config, levels)
    if config.is_model():
        return _write_model_report(store, config, levels, summary, figures=figures)
    from ...reporting.robustness_report import (
        comparison_markdown,
        write_envelope_figure,
        write_model_runs_figure,
        write_robustness_figures,
    )

    markdown = comparison_markdown(summary)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    atomic_write_text(out / "comparison.md", markdown)
    if figures:
        write_robustness_figures(out / "report", summary)
        if envelope_level is not None:
            scenario_t = campaign_setup(_setup_key(config)).scenario.t
            envelopes = {config.levels_pct[i]: (arrays["envelope_min"], arrays["envelope_max"])
                         for i, arrays in levels.items()}
            write_envelope_figure(out / "report" / "envelopes.png", scenario_t, envelopes, envelope_level)
        write_model_runs_figure(out / "report" / "mod_runs.png", model_runs(config))
    return summary


def _write_model_report(store: CampaignStore, config: RobustnessConfig, levels: dict[int, dict[str, Any]],
                        summary: dict[str, Any], *, figures: bool) -> dict[str, Any]:
    """A model campaign's ``summary.json``, ``comparison.md``, ``envelopes.npz`` and figures (atomically)."""
    import io

    import numpy as np

    from ...reporting.robustness_report import model_comparison_markdown, write_model_campaign_figures

    out = store.out
    scenario_t = campaign_setup(_setup_key(config)).scenario.t
    envelopes: dict[str, tuple[Any, Any]] = {}
    for block, arrays in levels.items():
        level, group = group_of_block(config, block)
        envelopes[f"{group}_L{level:g}"] = (arrays["envelope_min"], arrays["envelope_max"])
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    atomic_write_text(out / "comparison.md", model_comparison_markdown(summary))
    buffer = io.BytesIO()
    np.savez(buffer, t=scenario_t, **{f"{key}_{side}": pair[i] for key, pair in envelopes.items()
                                      for i, side in enumerate(("min", "max"))})
    atomic_write_bytes(out / "envelopes.npz", buffer.getvalue())
    if figures:
        write_model_campaign_figures(out / "report", summary, scenario_t, envelopes)
    return summary


def _setup_key(config: RobustnessConfig) -> str:
    return canonical_json({k: v for k, v in config.hashed().items() if k != "engine_version"})


def model_runs(config: RobustnessConfig) -> dict[str, Any]:
    """The MOD1 / NOMINAL / MOD2 / MOD3 derivative sets run one by one with the nominal actuator and delay and
    without noise, saw or lag (thesis Figs. 5.3 and 5.5; MOD3 is a synthetic corner)."""
    import numpy as np

    from ...analysis.robustness.parameters import nominal_vector
    from ...models.ultrastick import PARAMETER_SETS
    from ...sim.robust.engine import simulate_corners

    setup = campaign_setup(_setup_key(config))
    names = [p.name for p in setup.parameters]
    nominal = dict(zip(names, nominal_vector(setup.parameters), strict=True))
    sets = list(PARAMETER_SETS)
    values = {name: np.array([nominal[name]] * len(sets)) for name in names}
    for j, key in enumerate(sets):
        for derivative, value in vars(PARAMETER_SETS[key]).items():
            values[derivative][j] = value
    run = simulate_corners(setup.plants(values), setup.controller, setup.scenario,
                           keep=np.arange(len(sets)), form=setup.form)
    return {"t": setup.scenario.t, "reference": setup.scenario.reference, "labels": sets,
            "phi": run.traces["phi"], "settling": run.settling, "saturated": run.saturated}


def run_robustness(
    config: RobustnessConfig,
    out: Path,
    *,
    resume: bool = False,
    force_new: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT_S,
    progress: Callable[[Progress], None] | None = None,
    figures: bool = True,
) -> tuple[CampaignOutcome, dict[str, Any] | None]:
    """Run (or resume) a campaign, then write the summary and the report when it is complete.

    The options are checked and ``out`` is prepared before any work; the folder stays locked from
    before its manifest is read or written until the report is written, so a second run on the same
    folder is refused naming this one's pid. ``force_new`` moves a campaign already in ``out`` aside
    (``<out>.old-K``) and starts afresh.

    Parameters
    ----------
    config : RobustnessConfig
        The campaign (controller, levels, corners, effects, seed), e.g. from :func:`robustness_config`.
    out : Path
        Campaign folder; created when missing.
    resume : bool
        Complete an interrupted campaign in ``out`` (its config must be equal).
    force_new : bool
        Move a campaign already in ``out`` aside to ``<out>.old-K`` and start afresh.
    workers : int, optional
        Local worker processes; ``None`` means one per CPU (in-process for small jobs), 1 means in-process.
    scheduler : str, optional
        Dask scheduler address ``tcp://HOST:PORT`` (the ``[cluster]`` extra).
    scheduler_timeout : float
        Seconds to wait for the Dask scheduler to answer (> 0).
    progress : callable, optional
        Called with a :class:`~.driver.Progress` after every committed chunk.
    figures : bool
        Write the PNG and PDF figures of the report (matplotlib).

    Returns
    -------
    outcome : CampaignOutcome
        Exit code (0 complete, 3 failed chunks, 74 write error, 130 interrupted) and the chunks committed,
        resumed and failed.
    summary : dict or None
        The content of ``summary.json`` (per-level lists, one entry per level: ``levels_pct``, ``n_all``,
        ``n_valid``, ``n_unstable``, ``PI``, ...) when the campaign is complete, else ``None``.

    Raises
    ------
    InvalidValueError
        ``resume`` with ``force_new``, a bad ``scheduler_timeout``, a config without a corner count.
    OutputPathError
        ``out`` is a file, lies under a file, or cannot be written; or the report cannot be written.
    FolderLockedError
        Another process holds ``out``.
    CampaignError
        ``out`` holds the output of another command, or (with ``resume``) no campaign.

    Examples
    --------
    A tiny LQ-tracker campaign: levels 0 % and 35 %, the first 4 corners of each, in-process, NumPy loop.

    >>> import tempfile
    >>> from pathlib import Path
    >>> config = robustness_config(controller="lq-tracker", levels_pct=(0.0, 35.0), limit_corners=4,
    ...                            kernel="numpy")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     outcome, summary = run_robustness(config, Path(tmp) / "lq", workers=1, figures=False)
    ...     written = sorted(p.name for p in (Path(tmp) / "lq").glob("*.json"))
    >>> outcome.exit_code, len(outcome.committed)
    (0, 2)
    >>> summary["levels_pct"], summary["n_all"], summary["n_unstable"], summary["PI"]
    ([0.0, 35.0], [4, 4], [0, 0], [0.0, 0.0])
    >>> written
    ['manifest.json', 'meta.json', 'summary.json']
    """
    if resume and force_new:
        raise InvalidValueError("--resume and --force-new exclude each other: --resume completes the campaign in "
                                "--out, --force-new moves it aside and starts afresh; give one of them")
    check_scheduler_timeout(scheduler_timeout)
    plan = campaign_plan(config)
    folder = prepare_output_dir(out)
    other = _other_command(folder)
    if other is not None:
        raise CampaignError(f"{folder} holds no robustness campaign but the output of `uavtrack {other}` "
                            "(meta.json); choose another --out")
    with FolderLock(folder, "robustness run"):
        outcome = run_campaign(config.hashed(), plan, robustness_chunk, folder, resume=resume, force_new=force_new,
                               workers=workers, scheduler=scheduler, scheduler_timeout=scheduler_timeout,
                               progress=progress, lock=False)
        if not outcome.complete:
            return outcome, None
        store = CampaignStore(folder)
        store.resume_hint = _hint(config, folder)
        try:
            summary = _write_report(store, config, figures=figures, envelope_level=_envelope_level(config, None))
            write_meta(folder, "robustness run", meta_config(config), seed=config.seed)
        except OutputPathError as exc:
            raise OutputPathError(f"{exc} (every chunk is stored: `uavtrack robustness report {folder}` writes the "
                                  "report again)") from exc
    return outcome, summary


def meta_config(config: RobustnessConfig) -> dict[str, Any]:
    """The ``config`` of a campaign's ``meta.json``: the config, and for a model campaign the model's record
    (``model``: name, source, sha256) and the uncertainty mode."""
    data = config.to_json()
    if not config.is_model():
        return data
    record = model_record(str(config.model)) or {}
    data.pop("model_sha256", None)
    data["model"] = {"name": record.get("name"), "source": config.model, "sha256": config.model_sha256}
    return data


def replay_corner(out: Path, level_position: int, corner: int) -> dict[str, Any]:
    """Re-simulate one corner of a campaign with its full trajectories (``uavtrack robustness replay``).

    ``level_position`` is the position of the level in the campaign's grid (the ``L..`` of the chunk ids).
    Returns the level, the corner's parameter values, its per-corner results and the traces. The chunk
    holding the corner, when stored, is checked like every chunk a report reads (a damaged one is refused).
    """
    import numpy as np

    from ...sim.robust.engine import simulate_corners

    store, config = _campaign_store(out)
    blocks = len(config.levels_pct) * max(1, len(config.groups()))
    if not 0 <= level_position < blocks:
        raise InvalidValueError(f"--corner: level position must be in 0..{blocks - 1}, found {level_position}")
    if not 0 <= corner < config.corners_per_level():
        raise InvalidValueError(f"--corner: corner must be in 0..{config.corners_per_level() - 1}, found {corner}")
    holder = [spec.chunk_id for spec in store.plan()
              if spec.level_index == level_position and spec.start <= corner < spec.stop]
    check = store.check_chunks(store.load_manifest()["campaign_hash"], holder)
    if check.damaged:
        raise store.damaged_error(*next(iter(check.damaged.items())))
    level, group = group_of_block(config, level_position)
    setup = campaign_setup(_setup_key(config))
    ids = np.array([corner], dtype=np.int64)
    values = setup.values(level, ids, group)
    named = {p.name: values[:, j] for j, p in enumerate(setup.parameters)}
    run = simulate_corners(setup.plants(named), setup.controller, setup.scenario,
                           noise=setup.noise_for(level, ids, group), saw=setup.saw, keep=np.array([0]),
                           form=setup.form, layout=setup.layout)
    return {
        "level_pct": level,
        **({} if group is None else {"group": group}),
        "corner": corner,
        "parameters": {name: float(v[0]) for name, v in named.items()},
        "settling_s": [float(v) for v in run.settling[0]],
        "saturated": bool(run.saturated[0]),
        "diverged": bool(run.diverged[0]),
        "t": setup.scenario.t,
        "reference": setup.scenario.reference,
        "traces": {name: trace[0] for name, trace in run.traces.items()},
    }


EXPORT_COLUMNS = ("level_pct", "corner", "valid", "stable", "marginal", "rho", "diverged", "saturated", "Ts1_s",
                  "Ts2_s", "norm_e_phi", "norm_r", "norm_p", "norm_delta_a", "norm_delta_r", "Gr11", "Gr12")


def check_csv_target(path: Path, argument: str = "--csv") -> Path:
    """Check before any work that ``path`` can take a CSV written atomically; create its folder.

    Raises
    ------
    OutputPathError
        ``path`` is a folder, an existing file that is not a regular file (a device such as ``/dev/full``
        or a pipe, which an atomic write would replace), or lies under a file.
    """
    target = Path(path)
    if target.is_dir():
        raise OutputPathError(f"{argument} {target}: is a folder; give a file name")
    if target.exists() and not target.is_file():
        raise OutputPathError(f"{argument} {target}: exists and is not a regular file (a device or a pipe); the "
                              "CSV is written to a temporary file and renamed over it, so give a file path")
    for parent in target.parents:
        if parent.exists() and not parent.is_dir():
            raise OutputPathError(f"{argument} {target}: {parent} is a file, not a folder")
    prepare_output_dir(target.parent, argument=argument)
    return target


def export_corners(out: Path, path: Path) -> int:
    """Every corner's results as one CSV table (``uavtrack robustness export``); returns the row count.

    ``path`` is checked before the chunks are read, every chunk is checked on load (a damaged one is
    refused), and the CSV is written atomically.
    """
    import csv

    import numpy as np

    store, config = _campaign_store(out)
    target = check_csv_target(path)
    loaded = store.load_chunks()
    rows = 0
    model = config.is_model()
    with atomic_open(target, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(("level_pct", "group", *EXPORT_COLUMNS[1:]) if model else EXPORT_COLUMNS)
        for spec in store.plan():
            a = loaded[spec.chunk_id]
            level, group = group_of_block(config, spec.level_index)
            where = [level, group] if model else [level]
            for k in range(a["corner"].size):
                rho, *metrics = (("" if np.isnan(v) else repr(float(v)))
                                 for v in (a["rho"][k], *a["settling"][k], *a["norms"][k], *a["gain"][k]))
                flags = [int(a[key][k]) for key in ("valid", "stable", "marginal")]
                writer.writerow([*where, int(a["corner"][k]), *flags, rho,
                                 int(a["diverged"][k]), int(a["saturated"][k]), *metrics])
                rows += 1
    return rows
