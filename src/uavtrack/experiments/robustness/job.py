"""``uavtrack robustness run`` and ``report``: a whole campaign into a folder (robustness spec §3, §4.6)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ...analysis.robustness.corners import parse_levels
from ...errors import InvalidValueError
from ..outputs import write_meta
from .campaign import RobustnessConfig, assemble_levels, campaign_setup, robustness_chunk, summary_from_levels
from .driver import CampaignOutcome, Progress, run_campaign
from .plan import canonical_json, plan_chunks
from .store import CampaignStore

__all__ = ["export_corners", "levels_from_text", "replay_corner", "report_campaign", "run_robustness"]


def levels_from_text(text: str, controller: str) -> tuple[float, ...]:
    """``"0:90:5"`` or ``"0,35"`` validated against the controller's parameter set (spec §6)."""
    parameters = RobustnessConfig(controller=controller).parameters()  # type: ignore[arg-type]
    try:
        return tuple(float(level) for level in parse_levels(text, parameters).levels_pct)
    except InvalidValueError as exc:
        raise InvalidValueError(f"--levels {text!r}: {exc}") from exc


def report_campaign(out: Path, *, figures: bool = True, envelope_level: float = 15.0) -> dict[str, Any]:
    """Rebuild ``summary.json`` from the chunk files and write ``comparison.md`` and the figures."""
    store = CampaignStore(out)
    manifest = store.load_manifest()
    settings = {key: value for key, value in manifest["config"].items() if key != "engine_version"}
    config = RobustnessConfig.model_validate(settings)
    plan = store.plan()
    loaded = store.load_chunks()
    levels = assemble_levels([(spec, loaded[spec.chunk_id]) for spec in plan])
    summary = summary_from_levels(config, levels)
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    from ...reporting.robustness_report import (
        comparison_markdown,
        write_envelope_figure,
        write_model_runs_figure,
        write_robustness_figures,
    )

    (out / "comparison.md").write_text(comparison_markdown(summary))
    if figures:
        write_robustness_figures(out / "report", summary)
        scenario_t = campaign_setup(canonical_json(settings)).scenario.t
        envelopes = {config.levels_pct[i]: (arrays["envelope_min"], arrays["envelope_max"])
                     for i, arrays in levels.items()}
        write_envelope_figure(out / "report" / "envelopes.png", scenario_t, envelopes, envelope_level)
        write_model_runs_figure(out / "report" / "mod_runs.png", model_runs(config))
    return summary


def model_runs(config: RobustnessConfig) -> dict[str, Any]:
    """The MOD1 / NOMINAL / MOD2 / MOD3 derivative sets run one by one with the nominal actuator and delay and
    without noise, saw or lag (thesis Figs. 5.3 and 5.5; MOD3 is a synthetic corner)."""
    import numpy as np

    from ...analysis.robustness.parameters import nominal_vector
    from ...models.ultrastick import PARAMETER_SETS
    from ...sim.robust_engine import simulate_corners

    setup = campaign_setup(canonical_json({k: v for k, v in config.hashed().items() if k != "engine_version"}))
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
    progress: Callable[[Progress], None] | None = None,
    figures: bool = True,
) -> tuple[CampaignOutcome, dict[str, Any] | None]:
    """Run (or resume) a campaign, then write the summary and the report when it is complete.

    ``force_new`` moves a campaign already in ``out`` aside (``<out>.old-K``) and starts afresh (spec §6).
    """
    plan = plan_chunks(config.levels_pct, config.corners_per_level(), config.chunk_size)
    outcome = run_campaign(config.hashed(), plan, robustness_chunk, out, resume=resume, force_new=force_new,
                           workers=workers, scheduler=scheduler, progress=progress)
    if not outcome.complete:
        return outcome, None
    summary = report_campaign(out, figures=figures)
    write_meta(out, "robustness run", config.model_dump(mode="json"), seed=config.seed)
    return outcome, summary


def _config_of(store: CampaignStore) -> RobustnessConfig:
    settings = {key: value for key, value in store.load_manifest()["config"].items() if key != "engine_version"}
    return RobustnessConfig.model_validate(settings)


def replay_corner(out: Path, level_position: int, corner: int) -> dict[str, Any]:
    """Re-simulate one corner of a campaign with its full trajectories (``uavtrack robustness replay``).

    ``level_position`` is the position of the level in the campaign's grid (the ``L..`` of the chunk ids).
    Returns the level, the corner's parameter values, its per-corner results and the traces.
    """
    import numpy as np

    from ...sim.robust_engine import simulate_corners

    store = CampaignStore(out)
    config = _config_of(store)
    if not 0 <= level_position < len(config.levels_pct):
        raise InvalidValueError(f"--corner: level position must be in 0..{len(config.levels_pct) - 1}, "
                                f"found {level_position}")
    if not 0 <= corner < config.corners_per_level():
        raise InvalidValueError(f"--corner: corner must be in 0..{config.corners_per_level() - 1}, found {corner}")
    level = config.levels_pct[level_position]
    setup = campaign_setup(canonical_json({k: v for k, v in config.hashed().items() if k != "engine_version"}))
    ids = np.array([corner], dtype=np.int64)
    values = setup.values(level, ids)
    named = {p.name: values[:, j] for j, p in enumerate(setup.parameters)}
    run = simulate_corners(setup.plants(named), setup.controller, setup.scenario,
                           noise=setup.noise_for(level, ids), saw=setup.saw, keep=np.array([0]), form=setup.form)
    return {
        "level_pct": level,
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


def export_corners(out: Path, path: Path) -> int:
    """Every corner's results as one CSV table (``uavtrack robustness export``); returns the row count."""
    import csv

    import numpy as np

    store = CampaignStore(out)
    config = _config_of(store)
    loaded = store.load_chunks()
    rows = 0
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(EXPORT_COLUMNS)
        for spec in store.plan():
            a = loaded[spec.chunk_id]
            for k in range(a["corner"].size):
                rho, *metrics = (("" if np.isnan(v) else repr(float(v)))
                                 for v in (a["rho"][k], *a["settling"][k], *a["norms"][k], *a["gain"][k]))
                flags = [int(a[key][k]) for key in ("valid", "stable", "marginal")]
                writer.writerow([config.levels_pct[spec.level_index], int(a["corner"][k]), *flags, rho,
                                 int(a["diverged"][k]), int(a["saturated"][k]), *metrics])
                rows += 1
    return rows
