"""The robustness campaign of the LQ and minimax trackers: configuration, chunk task, summary (thesis Chapter 5).

:func:`robustness_chunk` is the top-level task the driver sends to workers: a pure function of the
campaign configuration (a JSON-ready dict) and a :class:`~.plan.ChunkSpec`. Each process builds the
nominal controller, the scenario and the noise once per configuration and keeps them (``lru_cache``).
"""

from __future__ import annotations

from functools import lru_cache, partial
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ...analysis.robustness.corners import MC_NORMAL_KAPPA, corner_count, lag_time
from ...analysis.robustness.effects import common_noise, saw
from ...analysis.robustness.evaluate import CampaignSetup, evaluate_corners, summarize_level
from ...analysis.robustness.model_uncertainty import (
    GROUP_LABELS,
    GROUPS,
    NON_IDENTIFIED_NOTE,
    derivative_uncertainty,
    model_layout,
    model_parameter_set,
    model_run_values,
    runs_per_sample,
)
from ...analysis.robustness.parameters import LQ_PARAMETERS, MM_PARAMETERS
from ...analysis.robustness.thesis_form import minimax_thesis_form, thesis_form_gains
from ...errors import InvalidValueError
from ...models.aircraft_model import AircraftModel
from ...sim.linear.scenario import roll_doublet
from ...sim.robust import kernel as robust_kernel
from ...sim.robust.corner_plants import delay_buffer_length
from ...sim.robust.linear_form import linear_form
from ..config import CONFIGS, aircraft_model, model_record
from .plan import ChunkSpec, canonical_json, effective_chunk_size, plan_chunks

__all__ = ["ENGINE_VERSION", "MODEL_FIELDS", "RobustnessConfig", "assemble_levels", "campaign_plan", "group_of_block",
           "robustness_chunk", "summary_from_levels"]

ENGINE_VERSION = "5"
"""Enters the campaign hash: bump it when a result of the engine changes."""

CONTROLLER_PARAMETERS = {"lq-tracker": LQ_PARAMETERS, "minimax": MM_PARAMETERS}


class RobustnessConfig(BaseModel):
    """A robustness campaign (thesis Section 5.1): controller, level grid, corners, effects, seed.

    Levels, corners, estimator effects and the roll-doublet scenario: docs/theory/robustness-campaign.md.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    controller: Literal["lq-tracker", "minimax"] = "lq-tracker"
    levels_pct: tuple[float, ...] = tuple(float(level) for level in range(0, 95, 5))
    limit_corners: int | None = Field(default=None, ge=1, description="first N corners of each level")
    seed: int = Field(default=0, ge=0)
    noise_mode: Literal["common", "per_corner", "off"] = Field(
        default="common", description="one noise realisation for all corners, one per corner, or none")
    delay: Literal["pade2", "exact", "integer"] = Field(
        default="pade2", description="truth-plant delay model: the thesis' Padé, exact fractional or whole samples")
    saw: bool = True
    saw_centering: Literal["thesis", "mean"] = "thesis"
    te_rule: Literal["clamp", "linear"] = "clamp"
    disturbances: bool | None = Field(default=None, description="torque steps (default: minimax only)")
    chunk_size: int = Field(default=2048, ge=1)
    mode: Literal["corners", "mc"] = "corners"
    samples: int | None = Field(default=None, ge=1, description="realisations per level in Monte Carlo mode")
    distribution: Literal["uniform", "normal", "corner"] = "uniform"
    kernel: Literal["auto", "numpy", "compiled"] = Field(
        default="auto", description="simulation loop: NumPy, the fused numba kernel, or auto (compiled if numba)")
    uncertainty: Literal["thesis", "model"] = Field(
        default="thesis", description="thesis: percentage levels of the nominal Ultrastick; model: the model file's "
        "identified covariance (Monte Carlo and k-sigma ellipsoids)")
    model: str | None = Field(default=None, description="the aircraft model of a model campaign (its source)")
    model_sha256: str | None = Field(default=None, description="sha256 of the model file's bytes")

    def is_model(self) -> bool:
        """Whether this is a campaign on an identified model (``uncertainty == "model"``)."""
        return self.uncertainty == "model"

    def aircraft(self) -> AircraftModel:
        """The aircraft model of a model campaign."""
        if self.model is None:
            raise InvalidValueError("--uncertainty model needs --model FILE: a model file with an [uncertainty] table")
        return aircraft_model(self.model)

    def parameters(self) -> tuple[Any, ...]:
        """The uncertain parameters of the controller (12 for LQ, 15 for minimax); a model campaign's use the model."""
        if self.is_model():
            return model_parameter_set(self.aircraft(), with_inertias=self.controller == "minimax")
        return CONTROLLER_PARAMETERS[self.controller]

    def groups(self) -> tuple[str, ...]:
        """The sample groups of a model campaign (:data:`~uavtrack.analysis.robustness.model_uncertainty.GROUPS`)."""
        return GROUPS if self.is_model() else ()

    def corners_per_level(self) -> int:
        """``2^n`` (Monte Carlo: ``samples``; model: ``samples 2^q`` per group), or ``limit_corners`` when smaller."""
        if self.is_model():
            if self.samples is None:
                raise InvalidValueError("samples: --uncertainty model needs --samples N (derivative samples)")
            full = self.samples * runs_per_sample(self.parameters())
        elif self.mode == "mc":
            if self.samples is None:
                raise InvalidValueError("samples: Monte Carlo mode needs --samples N (realisations per level)")
            full = self.samples
        else:
            full = corner_count(len(self.parameters()))
        return full if self.limit_corners is None else min(full, self.limit_corners)

    def max_delay(self) -> float | None:
        """The largest ``T_d`` [s] the command register of the buffer delay models holds.

        Corners and uniform draws stay within ``T_d (1 + L scale)`` at the largest level; a normal draw is held
        to six standard deviations beyond it (its rarer tail is marked invalid, not clipped).
        """
        if self.delay == "pade2":
            return None
        delay = next(p for p in self.parameters() if p.name == "T_d")
        spread = max(self.levels_pct) / 100.0 * delay.scale
        if self.mode == "mc" and self.distribution == "normal":
            spread *= 6.0 / MC_NORMAL_KAPPA
        return delay.nominal * (1.0 + spread)

    def with_disturbances(self) -> bool:
        """Whether the scenario has the torque steps."""
        return self.controller == "minimax" if self.disturbances is None else self.disturbances

    def resolved_kernel(self) -> str:
        """``numpy`` or ``compiled``: ``auto`` becomes ``compiled`` when numba is installed."""
        if self.kernel == "auto":
            return "compiled" if robust_kernel.AVAILABLE else "numpy"
        if self.kernel == "compiled" and not robust_kernel.AVAILABLE:
            raise InvalidValueError("kernel='compiled' needs numba: pip install 'uavtrack[fast]'")
        return self.kernel

    def to_json(self) -> dict[str, Any]:
        """The configuration as plain JSON types (tuples become lists): the ``config`` of a run's ``meta.json``.

        ``RobustnessConfig(**config.to_json())`` rebuilds an equal configuration.

        Returns
        -------
        dict of str to JSON values
            Every field by name, ``kernel`` as given (``"auto"`` unresolved; :meth:`hashed` resolves it).

        Examples
        --------
        >>> config = RobustnessConfig(levels_pct=(0.0, 50.0), limit_corners=4)
        >>> data = config.to_json()
        >>> data["levels_pct"], data["kernel"]
        ([0.0, 50.0], 'auto')
        >>> RobustnessConfig(**data) == config
        True
        """
        return _without_default_model_fields(self.model_dump(mode="json"))

    def hashed(self) -> dict[str, Any]:
        """Everything a result depends on (the campaign hash is taken over this; ``kernel`` resolved, since the
        compiled and NumPy loops agree to rounding only).

        Built from pydantic's own dump, not :meth:`to_json`, so that a change of the output format can never
        change the hash an existing campaign is resumed under.
        """
        return {"engine_version": ENGINE_VERSION, **_without_default_model_fields(self.model_dump(mode="json")),
                "kernel": self.resolved_kernel()}


MODEL_FIELDS = ("uncertainty", "model", "model_sha256")
"""The fields of a model campaign: left out of the dumps of a thesis campaign, whose hash and files stay unchanged."""


def _without_default_model_fields(data: dict[str, Any]) -> dict[str, Any]:
    if data.get("uncertainty") == "thesis" and data.get("model") is None and data.get("model_sha256") is None:
        return {key: value for key, value in data.items() if key not in MODEL_FIELDS}
    return data


def group_of_block(config: RobustnessConfig, block: int) -> tuple[float, str | None]:
    """The level [%] and the sample group (None in a thesis campaign) of block ``block`` (a chunk's level index)."""
    groups = config.groups()
    if not groups:
        return config.levels_pct[block], None
    return config.levels_pct[block // len(groups)], groups[block % len(groups)]


def campaign_plan(config: RobustnessConfig) -> list[ChunkSpec]:
    """The chunk plan: per level (thesis), or per level and sample group (model: block ``G i + g``)."""
    if not config.is_model():
        return plan_chunks(config.levels_pct, config.corners_per_level(), config.chunk_size)
    runs, size, groups = config.corners_per_level(), effective_chunk_size(config.chunk_size), config.groups()
    return [ChunkSpec("", len(groups) * i + g, float(level), start, min(start + size, runs))
            for i, level in enumerate(config.levels_pct) for g in range(len(groups))
            for start in range(0, runs, size)]


@lru_cache(maxsize=4)
def campaign_setup(config_json: str) -> CampaignSetup:
    """The shared setup of a campaign configuration (canonical JSON), built once per process."""
    config = RobustnessConfig.model_validate_json(config_json)
    if config.is_model():
        return _model_setup(config)
    scenario = roll_doublet(disturbances=config.with_disturbances())
    noise = common_noise(config.seed, scenario.steps) if config.noise_mode == "common" else None
    saw_signal = saw(np.arange(scenario.steps), centering=config.saw_centering) if config.saw else None
    controller_config = CONFIGS[config.controller]()
    design = controller_config.design()
    controller = controller_config.build(design)
    if config.controller == "lq-tracker":
        measures = partial(thesis_form_gains, K_x=design.K_x, K_r=design.K_r, dt=scenario.dt)
    else:
        system = design.system
        measures = partial(minimax_thesis_form, A=system.A, B=system.B, G=system.G, K_x=design.K_x, K_r=design.K_r,
                           K_d=design.K_d, dt=scenario.dt)
    max_delay = config.max_delay()
    buffer = None if max_delay is None else delay_buffer_length(max_delay, scenario.dt, config.delay)
    return CampaignSetup(parameters=config.parameters(), controller=controller, scenario=scenario, noise=noise,
                         saw=saw_signal, te_rule=config.te_rule, form=linear_form(controller, n_measured=3),
                         mode=config.mode, distribution=config.distribution, seed=config.seed,
                         compiled=config.resolved_kernel() == "compiled", design_measures=measures,
                         noise_mode=config.noise_mode, delay=config.delay, buffer_length=buffer, max_delay=max_delay)


def _model_setup(config: RobustnessConfig) -> CampaignSetup:
    """The setup of a model campaign: designs, plants, layout and samples of the aircraft model."""
    aircraft = config.aircraft()
    record = model_record(str(config.model))
    if record is not None and config.model_sha256 is not None and record["sha256"] != config.model_sha256:
        raise InvalidValueError(f"--model {config.model}: the model file changed since the campaign started "
                                "(sha256 differs); run a new campaign with --force-new")
    scenario = roll_doublet(dt=aircraft.sample_time, disturbances=config.with_disturbances())
    noise = common_noise(config.seed, scenario.steps) if config.noise_mode == "common" else None
    saw_signal = saw(np.arange(scenario.steps), centering=config.saw_centering) if config.saw else None
    controller_config = CONFIGS[config.controller]().with_model(str(config.model))
    design = controller_config.design()
    controller = controller_config.build(design)
    layout = model_layout(aircraft)
    if config.controller == "lq-tracker":
        measures = partial(thesis_form_gains, K_x=design.K_x, K_r=design.K_r, dt=scenario.dt, layout=layout)
    else:
        system = design.system
        measures = partial(minimax_thesis_form, A=system.A, B=system.B, G=system.G, K_x=design.K_x, K_r=design.K_r,
                           K_d=design.K_d, dt=scenario.dt, layout=layout)
    parameters = config.parameters()
    values = partial(model_run_values, parameters, derivative_uncertainty(aircraft), seed=config.seed,
                     te_rule=config.te_rule)
    max_delay = config.max_delay()
    buffer = None if max_delay is None else delay_buffer_length(max_delay, scenario.dt, config.delay)
    return CampaignSetup(parameters=parameters, controller=controller, scenario=scenario, noise=noise,
                         saw=saw_signal, te_rule=config.te_rule, form=linear_form(controller, n_measured=3),
                         mode=config.mode, distribution=config.distribution, seed=config.seed,
                         compiled=config.resolved_kernel() == "compiled", design_measures=measures,
                         noise_mode=config.noise_mode, delay=config.delay, buffer_length=buffer, max_delay=max_delay,
                         layout=layout, model_values=values, groups=config.groups())


def robustness_chunk(spec: ChunkSpec, config: dict[str, Any]) -> dict[str, np.ndarray]:
    """Per-corner arrays of one chunk (the driver's task)."""
    settings = {key: value for key, value in config.items() if key != "engine_version"}
    setup = campaign_setup(canonical_json(settings))
    if setup.groups:
        group = setup.groups[spec.level_index % len(setup.groups)]
        return evaluate_corners(setup, spec.level_pct, spec.start, spec.stop, group)
    return evaluate_corners(setup, spec.level_pct, spec.start, spec.stop)


def assemble_levels(chunks: list[tuple[ChunkSpec, dict[str, np.ndarray]]]) -> dict[int, dict[str, np.ndarray]]:
    """Per-level arrays in corner order from the chunks (envelopes combined by min / max, exact)."""
    by_level: dict[int, list[tuple[ChunkSpec, dict[str, np.ndarray]]]] = {}
    for spec, arrays in chunks:
        by_level.setdefault(spec.level_index, []).append((spec, arrays))
    levels = {}
    for index, items in sorted(by_level.items()):
        items.sort(key=lambda item: item[0].start)
        joined = {key: np.concatenate([a[key] for _, a in items]) for key in items[0][1]
                  if not key.startswith("envelope")}
        with np.errstate(invalid="ignore"):
            joined["envelope_min"] = np.fmin.reduce([a["envelope_min"] for _, a in items])
            joined["envelope_max"] = np.fmax.reduce([a["envelope_max"] for _, a in items])
        levels[index] = joined
    return levels


def summary_from_levels(config: RobustnessConfig, levels: dict[int, dict[str, np.ndarray]]) -> dict[str, Any]:
    """``summary.json``: per-level arrays under ``levels_pct, n_all, n_valid, n_unstable, PI, ...``.

    A model campaign has one entry per level and sample group (``group``: ``mc``, ``k1``, ``k2``, ``k3``).
    """
    if config.is_model():
        return _model_summary(config, levels)
    rows = [summarize_level(levels[i]) for i in sorted(levels)]
    summary: dict[str, Any] = {
        "controller": config.controller,
        "levels_pct": [config.levels_pct[i] for i in sorted(levels)],
        "T_e_s": [lag_time(level_pct=config.levels_pct[i], rule=config.te_rule) for i in sorted(levels)],
        "corners_per_level": config.corners_per_level(),
        "limited": config.limit_corners is not None,
    }
    for key in rows[0] if rows else ():
        summary[key] = [row[key] for row in rows]
    return summary


def _model_summary(config: RobustnessConfig, levels: dict[int, dict[str, np.ndarray]]) -> dict[str, Any]:
    """The summary of a model campaign: one row per (level, group) block, with the model and the rules stated."""
    blocks = sorted(levels)
    placed = [group_of_block(config, block) for block in blocks]
    rows = [summarize_level(levels[block]) for block in blocks]
    aircraft = config.aircraft()
    uncertainty = derivative_uncertainty(aircraft)
    record = model_record(str(config.model)) or {"name": aircraft.name, "source": config.model,
                                                 "sha256": config.model_sha256}
    summary: dict[str, Any] = {
        "controller": config.controller,
        "uncertainty": "model",
        "model": {**record, "sha256": config.model_sha256 or record["sha256"]},
        "varied": list(uncertainty.names),
        "standard_errors": aircraft.standard_errors,
        "covariance_rank": uncertainty.rank,
        "non_identified": NON_IDENTIFIED_NOTE,
        "samples": config.samples,
        "runs_per_sample": runs_per_sample(config.parameters()),
        "group_labels": dict(GROUP_LABELS),
        "group": [group for _, group in placed],
        "levels_pct": [level for level, _ in placed],
        "T_e_s": [lag_time(level_pct=level, rule=config.te_rule) for level, _ in placed],
        "corners_per_level": config.corners_per_level(),
        "limited": config.limit_corners is not None,
    }
    for key in rows[0] if rows else ():
        summary[key] = [row[key] for row in rows]
    return summary
