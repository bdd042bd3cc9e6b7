"""``uavtrack robustness run`` and ``report``: a whole campaign into a folder (robustness spec §3, §4.6)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ...analysis.robustness.corners import parse_levels
from ...errors import InvalidValueError
from ..outputs import write_meta
from .campaign import RobustnessConfig, assemble_levels, robustness_chunk, summary_from_levels
from .driver import CampaignOutcome, Progress, run_campaign
from .plan import plan_chunks
from .store import CampaignStore

__all__ = ["levels_from_text", "report_campaign", "run_robustness"]


def levels_from_text(text: str, controller: str) -> tuple[float, ...]:
    """``"0:90:5"`` or ``"0,35"`` validated against the controller's parameter set (spec §6)."""
    parameters = RobustnessConfig(controller=controller).parameters()  # type: ignore[arg-type]
    try:
        return tuple(float(level) for level in parse_levels(text, parameters).levels_pct)
    except InvalidValueError as exc:
        raise InvalidValueError(f"--levels {text!r}: {exc}") from exc


def report_campaign(out: Path, *, figures: bool = True) -> dict[str, Any]:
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
    from ...reporting.robustness_report import comparison_markdown, write_robustness_figures

    (out / "comparison.md").write_text(comparison_markdown(summary))
    if figures:
        write_robustness_figures(out / "report", summary)
    return summary


def run_robustness(
    config: RobustnessConfig,
    out: Path,
    *,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[Progress], None] | None = None,
    figures: bool = True,
) -> tuple[CampaignOutcome, dict[str, Any] | None]:
    """Run (or resume) a campaign, then write the summary and the report when it is complete."""
    plan = plan_chunks(config.levels_pct, config.corners_per_level(), config.chunk_size)
    outcome = run_campaign(config.hashed(), plan, robustness_chunk, out, resume=resume, workers=workers,
                           scheduler=scheduler, progress=progress)
    if not outcome.complete:
        return outcome, None
    summary = report_campaign(out, figures=figures)
    write_meta(out, "robustness run", config.model_dump(mode="json"), seed=config.seed)
    return outcome, summary
