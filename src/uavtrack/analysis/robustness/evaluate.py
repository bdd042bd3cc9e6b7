"""Per-chunk computation and per-level aggregation of a robustness campaign (docs/theory/robustness-campaign.md).

:func:`evaluate_corners` is a pure function of the campaign setup and a corner range of one level: corner
values → validity → truth plants → closed loops → stability and steady-state gain → saturating
simulation of the stable corners → per-corner arrays and the chunk's envelopes. :func:`summarize_level`
turns the per-corner arrays of a whole level (in corner order) into counts, probabilities with
Clopper-Pearson bounds and extremes with their corner ids.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...conventions import SCHUR_MARGIN
from ...design.controller import Controller
from ...errors import InvalidValueError
from ...sim.linear.batch import PlantBatch
from ...sim.linear.scenario import Scenario
from ...sim.robust.corner_plants import DEFAULT_LAYOUT, CornerLayout, corner_plants
from ...sim.robust.engine import (
    ENVELOPE_SIGNALS,
    NORM_SIGNALS,
    CornerRun,
    closed_loop_matrices,
    simulate_corners,
    spectral_radii,
)
from ...sim.robust.linear_form import LinearForm, closed_loop_from_form
from .corners import LevelGrid, corner_values, monte_carlo_values, valid_mask
from .effects import corner_noise
from .parameters import UncertainParameter
from .statistics import clopper_pearson

__all__ = ["CampaignSetup", "evaluate_corners", "summarize_level"]


@dataclass(frozen=True, eq=False)
class CampaignSetup:
    """What every chunk of a campaign shares: the parameter set, the controller, the scenario, the effects."""

    parameters: tuple[UncertainParameter, ...]
    controller: Controller
    scenario: Scenario
    noise: FloatArray | None
    saw: FloatArray | None
    te_rule: str = "clamp"
    form: LinearForm | None = None
    mode: str = "corners"
    distribution: str = "uniform"
    seed: int = 0
    compiled: bool = False
    design_measures: Callable[[Mapping[str, FloatArray]], dict[str, FloatArray]] | None = None
    """The thesis-form measures of the corners' named values (:mod:`.thesis_form`; None: not computed)."""
    noise_mode: str = "common"
    """``"common"`` (``noise`` broadcast to every corner), ``"per_corner"`` (stream ``(1, i, c)``) or ``"off"``."""
    delay: str = "pade2"
    """Delay model of the truth plants (:func:`~uavtrack.sim.robust.corner_plants.corner_plants`)."""
    buffer_length: int | None = None
    """Command register of the ``"exact"`` / ``"integer"`` delays, fixed for the campaign (chunk invariance)."""
    max_delay: float | None = None
    """Largest ``T_d`` the register holds; a corner beyond it is invalid (only far tails of a normal draw)."""
    layout: CornerLayout = DEFAULT_LAYOUT
    """Which plant state is which and the fixed parts of the plants (the aircraft model's; default Ultrastick)."""
    model_values: Callable[[str, float, np.ndarray], FloatArray] | None = None
    """A model campaign's ``(group, level_pct, runs) -> values (N, n)``
    (:func:`~.model_uncertainty.model_run_values`); None: the thesis' corners or Monte Carlo draws."""
    groups: tuple[str, ...] = ()
    """The sample groups of a model campaign (block ``b`` of level position ``b // len(groups)`` is group
    ``groups[b % len(groups)]``); empty for the thesis campaign."""

    def values(self, level_pct: float, corners: np.ndarray, group: str | None = None) -> FloatArray:
        """Parameter values ``(N, n)`` of corner (or Monte Carlo sample, or model run) ids at one level."""
        if self.model_values is not None:
            if group is None:
                raise InvalidValueError("a model campaign needs the sample group of its runs")
            return self.model_values(group, level_pct, corners)
        if self.mode == "mc":
            return monte_carlo_values(self.parameters, level_pct, level_stream_index(level_pct), corners, self.seed,
                                      dist=self.distribution, te_rule=self.te_rule)  # type: ignore[arg-type]
        return corner_values(self.parameters, level_pct, corners, te_rule=self.te_rule)  # type: ignore[arg-type]

    def plants(self, named: Mapping[str, FloatArray]) -> PlantBatch:
        """Truth plants of named corner values with the campaign's delay model."""
        return corner_plants(named, self.scenario.dt, delay=self.delay,  # type: ignore[arg-type]
                             buffer_length=self.buffer_length, layout=self.layout)

    def noise_for(self, level_pct: float, corners: np.ndarray, group: str | None = None) -> FloatArray | None:
        """Measurement noise of the given corners: shared ``(K, 3)``, per corner ``(N, K, 3)`` or None.

        Per corner, stream ``(1, i, c)``; in a model campaign ``(1, G i + g, c)`` for group ``g`` of ``G``.
        """
        if self.noise_mode == "per_corner":
            index = level_stream_index(level_pct)
            if group is not None and self.groups:
                index = len(self.groups) * index + self.groups.index(group)
            return corner_noise(self.seed, index, np.asarray(corners, dtype=np.int64), self.scenario.steps)
        return self.noise


def _subset(plants: PlantBatch, index: np.ndarray) -> PlantBatch:
    return PlantBatch(A=plants.A[index], B=plants.B[index], G=plants.G[index], C=plants.C[index], dt=plants.dt,
                      input_delay=plants.input_delay, input_limits=plants.input_limits, name=plants.name)


def level_stream_index(level_pct: float) -> int:
    """The level index ``i`` of the random-stream address (``L / 5`` on the thesis grid)."""
    return int(LevelGrid((float(level_pct),)).indices[0])


def evaluate_corners(setup: CampaignSetup, level_pct: float, start: int, stop: int,
                     group: str | None = None) -> dict[str, np.ndarray]:
    """Per-corner results of corners ``start..stop-1`` of one level (docs/theory/robustness-campaign.md).

    In Monte Carlo mode (``setup.mode == "mc"``) the ids are sample ids ``s`` of ``SeedSequence(seed, (2, i, s))``;
    in a model campaign (``setup.model_values``) they are the runs of sample group ``group``
    (:mod:`.model_uncertainty`).

    Returns arrays ``corner, valid, stable, marginal, rho, lambda_dominant (N, 2)`` (real and imaginary part of
    the eigenvalue of largest modulus), ``diverged, saturated, settling (N, 2), norms (N, 5),
    gain (N, 2)`` (the steady roll per unit roll reference and per unit yaw-rate reference, Gr(1,1) and
    Gr(1,2)) and the chunk envelopes ``envelope_min/max (K, 5)`` over its stable, non-diverged corners.
    Corners that are not simulated hold NaN metrics.
    """
    corners = np.arange(start, stop, dtype=np.int64)
    n = corners.size
    values = setup.values(level_pct, corners, group)
    valid = valid_mask(values, setup.parameters)
    if setup.max_delay is not None:
        delay_column = [p.name for p in setup.parameters].index("T_d")
        valid &= values[:, delay_column] <= setup.max_delay
    out: dict[str, np.ndarray] = {
        "corner": corners,
        "valid": valid,
        "stable": np.zeros(n, dtype=bool),
        "marginal": np.zeros(n, dtype=bool),
        "rho": np.full(n, np.nan),
        "lambda_dominant": np.full((n, 2), np.nan),
        "diverged": np.zeros(n, dtype=bool),
        "saturated": np.zeros(n, dtype=bool),
        "settling": np.full((n, 2), np.nan),
        "norms": np.full((n, len(NORM_SIGNALS)), np.nan),
        "gain": np.full((n, 2), np.nan),
        "rho_design": np.full(n, np.nan),
        "Gr_design": np.full((n, 4), np.nan),
        "sigma_Ge": np.full(n, np.nan),
        "sigma_Ge_states": np.full(n, np.nan),
        "Gd_design": np.full((n, 4), np.nan),
        "sigma_Ged": np.full(n, np.nan),
        "sigma_Gdx": np.full(n, np.nan),
        "sigma_Grd": np.full(n, np.nan),
    }
    steps = setup.scenario.steps
    envelope_min = np.full((steps, len(ENVELOPE_SIGNALS)), np.nan)
    envelope_max = np.full((steps, len(ENVELOPE_SIGNALS)), np.nan)
    index = np.flatnonzero(valid)
    if index.size:
        names = [p.name for p in setup.parameters]
        named = {name: values[index, j] for j, name in enumerate(names)}
        plants = setup.plants(named)
        if setup.design_measures is not None:
            design = setup.design_measures(named)
            out["rho_design"][index] = design["rho_design"]
            out["Gr_design"][index] = design["Gr"].reshape(-1, 4)
            if "Gd" in design:
                out["Gd_design"][index] = design["Gd"].reshape(-1, 4)
            for key in ("sigma_Ge", "sigma_Ge_states", "sigma_Ged", "sigma_Gdx", "sigma_Grd"):
                if key in design:
                    out[key][index] = design[key]
        if setup.form is not None:
            A_cl, B_ref = closed_loop_from_form(plants.A, plants.B, plants.C, setup.form)
        else:
            A_cl, B_ref = closed_loop_matrices(plants, setup.controller)
        rho, dominant = spectral_radii(A_cl)
        out["rho"][index] = rho
        out["lambda_dominant"][index] = np.column_stack([dominant.real, dominant.imag])
        marginal = np.abs(rho - 1.0) <= SCHUR_MARGIN
        stable = (rho < 1.0 - SCHUR_MARGIN) & ~marginal
        out["marginal"][index] = marginal
        out["stable"][index] = stable
        stable_index = np.flatnonzero(stable)
        if stable_index.size:
            identity = np.eye(A_cl.shape[-1])
            try:
                steady = np.linalg.solve(identity - A_cl[stable_index], B_ref[stable_index])
                out["gain"][index[stable_index]] = steady[:, setup.layout.phi, :]
            except np.linalg.LinAlgError:
                pass
            members = stable_index
            run: CornerRun | None = simulate_corners(
                _subset(plants, members), setup.controller, setup.scenario,
                noise=setup.noise_for(level_pct, corners[index[members]], group), saw=setup.saw, form=setup.form,
                compiled=setup.compiled, layout=setup.layout)
            if run is not None and run.diverged.any():
                # the chunk is run again without the diverged corners, so no envelope holds their trajectories
                out["diverged"][index[members[run.diverged]]] = True
                members = members[~run.diverged]
                run = simulate_corners(
                    _subset(plants, members), setup.controller, setup.scenario,
                    noise=setup.noise_for(level_pct, corners[index[members]], group), saw=setup.saw,
                    form=setup.form, compiled=setup.compiled, layout=setup.layout) if members.size else None
            if run is not None and members.size:
                target = index[members]
                out["saturated"][target] = run.saturated
                out["settling"][target] = run.settling
                out["norms"][target] = run.norms
                envelope_min, envelope_max = run.envelope_min, run.envelope_max
    out["envelope_min"] = envelope_min
    out["envelope_max"] = envelope_max
    return out


def _extreme(values: FloatArray, corners: np.ndarray, use: np.ndarray) -> dict[str, Any]:
    finite = use & np.isfinite(values)
    if not finite.any():
        return {"min": None, "max": None, "argmin": None, "argmax": None}
    picked = np.flatnonzero(finite)
    low, high = picked[np.argmin(values[picked])], picked[np.argmax(values[picked])]
    return {"min": float(values[low]), "max": float(values[high]), "argmin": int(corners[low]),
            "argmax": int(corners[high])}


def summarize_level(arrays: dict[str, np.ndarray], confidence: float = 0.95) -> dict[str, Any]:
    """Counts, probabilities with Clopper-Pearson bounds and extremes of one level.

    ``PI = (n_unstable + n_marginal) / n_valid``; ``P_sat`` and ``P_NS`` are over the stable, non-diverged
    corners; extremes skip unsettled (infinite) times, which ``P_NS`` counts.
    """
    corners, valid = arrays["corner"], arrays["valid"]
    stable, marginal, diverged = arrays["stable"], arrays["marginal"], arrays["diverged"]
    n_all = int(corners.size)
    n_valid = int(valid.sum())
    n_marginal = int((valid & marginal).sum())
    n_unstable = int((valid & ~stable).sum()) - n_marginal
    simulated = valid & stable & ~diverged
    n_sim = int(simulated.sum())
    n_sat = int((simulated & arrays["saturated"]).sum())
    not_settled = simulated & ~np.all(np.isfinite(arrays["settling"]), axis=1)
    n_ns = int(not_settled.sum())

    def probability(k: int, n: int) -> tuple[float | None, float | None, float | None]:
        if n == 0:
            return None, None, None
        lower, upper = clopper_pearson(k, n, confidence)
        return k / n, float(lower), float(upper)

    PI, PI_lower, PI_upper = probability(n_unstable + n_marginal, n_valid)
    P_sat, P_sat_lower, P_sat_upper = probability(n_sat, n_sim)
    P_NS, _, _ = probability(n_ns, n_sim)
    settled = simulated & ~not_settled
    summary: dict[str, Any] = {
        "n_all": n_all, "n_valid": n_valid, "n_invalid": n_all - n_valid, "n_unstable": n_unstable,
        "n_marginal": n_marginal, "n_diverged": int((valid & diverged).sum()), "n_sat": n_sat,
        "n_not_settled": n_ns,
        "PI": PI, "PI_lower": PI_lower, "PI_upper": PI_upper,
        "PI_sim": None if n_valid == 0 else (n_unstable + n_marginal + int((valid & diverged).sum())) / n_valid,
        "P_sat": P_sat, "P_sat_lower": P_sat_lower, "P_sat_upper": P_sat_upper, "P_NS": P_NS,
        "rho_max": _extreme(arrays["rho"], corners, valid)["max"],
    }
    for w, name in enumerate(("Ts1", "Ts2")):
        extreme = _extreme(arrays["settling"][:, w], corners, settled)
        summary[f"{name}_max_s"] = extreme["max"]
        summary[f"{name}_argmax"] = extreme["argmax"]
    for j, name in enumerate(NORM_SIGNALS):
        extreme = _extreme(arrays["norms"][:, j], corners, simulated)
        summary[f"norm_{name}_min"], summary[f"norm_{name}_max"] = extreme["min"], extreme["max"]
        summary[f"norm_{name}_argmax"] = extreme["argmax"]
    for j, name in enumerate(("Gr11", "Gr12")):
        extreme = _extreme(arrays["gain"][:, j], corners, valid & stable)
        summary[f"{name}_min"], summary[f"{name}_max"] = extreme["min"], extreme["max"]
    design = arrays.get("rho_design")
    if design is not None and np.isfinite(design[valid]).any():
        n_design_unstable = int((valid & ~(design < 1.0)).sum())
        summary["PI_design"], summary["PI_design_lower"], summary["PI_design_upper"] = probability(
            n_design_unstable, n_valid)
        design_stable = valid & (design < 1.0)
        for j, name in enumerate(("Gr_design_11", "Gr_design_12", "Gr_design_21", "Gr_design_22")):
            extreme = _extreme(arrays["Gr_design"][:, j], corners, design_stable)
            summary[f"{name}_min"], summary[f"{name}_max"] = extreme["min"], extreme["max"]
        for name in ("sigma_Ge", "sigma_Ge_states", "sigma_Ged", "sigma_Gdx", "sigma_Grd"):
            summary[f"{name}_max"] = _extreme(arrays[name], corners, design_stable)["max"]
        for j, name in enumerate(("Gd_design_11", "Gd_design_12", "Gd_design_21", "Gd_design_22")):
            extreme = _extreme(arrays["Gd_design"][:, j], corners, design_stable)
            summary[f"{name}_min"], summary[f"{name}_max"] = extreme["min"], extreme["max"]
    return summary
