"""The synthetic estimator campaign of thesis Sections 4.4.1 and 4.5 (``uavtrack fly --campaign``).

The plan is flown once per wind setting (NW, W); each of the six cases applies its noise and bias to that
flight's sensors, with 5 seeds for the noisy cases and one for NN. Every case log is run through our EKF
without (``thesis-no-wind``) and with (``thesis``) the wind correction, ref. [42] and, with the
``[compare]`` extra, ``ahrs``: the canonical names of :data:`uavtrack.estimation.attitude.registry.ESTIMATORS`.
The tables follow thesis Tables 4.3-4.5 (:mod:`uavtrack.analysis.attitude_campaign`);
the claims C2-C4, the init-offset runs, B-late, the 1.05 pitot scale and the provisional goal are
evaluated by the pass criteria of docs/theory/attitude-filters.md (synthetic campaign).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...analysis.attitude_campaign import CampaignRow, campaign_rows, mean_rows, window_masks
from ...analysis.attitude_scores import angle_errors, reference_at
from ...analysis.estimator_effects import fit_roll_lag, saw_profile
from ...conventions import wrap_angle
from ...estimation.attitude import AttitudeEKFConfig, AttitudeResult, registry, run_attitude_ekf
from ...estimation.attitude.ahrs_adapter import ahrs_missing_reason
from ...estimation.attitude.runner import Backend, available_backends
from ...estimation.logs.types import FlightLog
from ...sim.fixed_wing.record import FlightRecord
from .cases import ESTIMATOR_CASES
from .flights import FlightSetup, case_log

__all__ = ["CAMPAIGN_ESTIMATORS", "INIT_BIAS", "INIT_OFFSETS_DEG", "CampaignResult", "Claim", "campaign_backend",
           "run_estimators", "score_campaign"]

CAMPAIGN_ESTIMATORS = ("thesis-no-wind", "thesis", "ref42", "ahrs")
"""Estimators of the campaign tables, by their registry names (docs/theory/nonlinear-flight.md, outputs)."""
NOISY_SEEDS = 5
"""Seeds of each noisy case (docs/theory/attitude-filters.md, synthetic campaign)."""
INIT_BIAS = (0.007, 0.004, 0.011)
"""The bias estimate forced at the end of mode 1 in the init-offset runs [rad/s] (thesis Section 4.4.1) [R]."""
INIT_OFFSETS_DEG = ((0.0, 0.0, 0.0), (10.0, 10.0, 20.0))
"""Initial attitude errors of the two init-offset runs [deg] [R]."""
INIT_BIAS_LIMIT = 0.002
"""Bias error the init-offset runs must fall below within 100 s [rad/s]."""

ProgressCallback = Callable[[str], None]


@dataclass(frozen=True)
class Claim:
    """One pass criterion of the synthetic campaign: its id, whether it holds, and the numbers behind the verdict."""

    name: str
    holds: bool
    detail: str


@dataclass(frozen=True)
class CampaignResult:
    """Rows of the six-case tables, the extra runs and the claims."""

    rows: tuple[CampaignRow, ...]
    extra_rows: tuple[CampaignRow, ...]
    claims: tuple[Claim, ...]
    estimators: tuple[str, ...]
    unavailable: Mapping[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


def campaign_backend() -> Backend:
    """numba when installed (many runs of one log length: one compilation pays), else NumPy."""
    return "numba" if available_backends().get("numba") is None else "numpy"


def run_estimators(log: FlightLog, names: Sequence[str], *, backend: Backend | None = None,
                   config: AttitudeEKFConfig | None = None) -> dict[str, AttitudeResult]:
    """Run the registry's estimators ``names`` on one case log (``ahrs`` starts from the ``thesis`` run)."""
    return registry.run_estimators(log, names, config, backend=backend or campaign_backend())


def score_campaign(flights: Mapping[str, FlightRecord], setup: FlightSetup, *, seeds: int = NOISY_SEEDS,
                   progress: ProgressCallback | None = None, backend: Backend | None = None) -> CampaignResult:
    """Run every case, seed and estimator on the two flights (``{"NW": ..., "W": ...}``) and judge the claims.

    Parameters
    ----------
    flights
        The plan flown without (``"NW"``) and with (``"W"``) the steady wind.
    setup
        The sensor configuration and seed the logs are drawn with.
    seeds
        Seeds of each noisy case (5 by default; fewer for quick runs); NN cases have one.
    """
    missing = ahrs_missing_reason()
    names = tuple(n for n in CAMPAIGN_ESTIMATORS if n != "ahrs" or missing is None)
    unavailable = {} if missing is None else {"ahrs": missing}
    rows: list[CampaignRow] = []
    for case in ESTIMATOR_CASES:
        flight = flights["W" if case.wind else "NW"]
        repetitions = range(seeds if case.noise else 1)
        for repetition in repetitions:
            if progress is not None:
                progress(f"{case.label} seed {repetition}")
            log = case_log(flight, case, seed=setup.seed, repetition=repetition, sensors=setup.sensors)
            results = run_estimators(log, names, backend=backend)
            rows.extend(campaign_rows(results, log, case=case.label, seed=str(repetition)))
    rows.extend(mean_rows([r for r in rows if _is_noisy(r.case)]))
    extra, extra_claims, notes = _extra_runs(flights, setup, names, progress, backend)
    claims = (*_claims(rows, names), *extra_claims)
    return CampaignResult(tuple(rows), tuple(extra), claims, names, unavailable, notes)


def _is_noisy(case: str) -> bool:
    return case.split("/")[0] == "N"


def _table(rows: Sequence[CampaignRow], window: str = "whole") -> dict[tuple[str, str], CampaignRow]:
    """(estimator, case) -> the row summarizing it: the mean row of noisy cases, the only row of NN cases."""
    out: dict[tuple[str, str], CampaignRow] = {}
    for row in rows:
        if row.window != window:
            continue
        if _is_noisy(row.case) and row.seed != "mean":
            continue
        out[row.estimator, row.case] = row
    return out


def _claims(rows: Sequence[CampaignRow], names: Sequence[str]) -> list[Claim]:
    table = _table(rows)
    cases = [c.label for c in ESTIMATOR_CASES]
    claims = []
    worse = [f"{case} {angle}: {table['thesis', case].mean_abs_deg[j]:.3f} >= "
             f"{table['ref42', case].mean_abs_deg[j]:.3f}"
             for case in cases for j, angle in enumerate(("phi", "theta", "psi"))
             if table["thesis", case].mean_abs_deg[j] >= table["ref42", case].mean_abs_deg[j]]
    claims.append(Claim("C2", not worse, "thesis below ref42 in all 18 (case, angle) cells" if not worse
                        else f"{18 - len(worse)} of 18 cells lower; not in: " + "; ".join(worse)))
    parts, holds = [], True
    for windy in (c for c in cases if c.endswith("/W")):
        calm = windy[:-1] + "NW"
        excess = table["thesis-no-wind", windy].mean_abs_deg[2] - table["thesis-no-wind", calm].mean_abs_deg[2]
        corrected = table["thesis", windy].mean_abs_deg[2] - table["thesis", calm].mean_abs_deg[2]
        ref_w, ref_nw = table["ref42", windy].mean_abs_deg[2], table["ref42", calm].mean_abs_deg[2]
        ref_change = abs(ref_w - ref_nw) / max(ref_nw, 1e-12)
        ok = excess > 0 and corrected <= 0.5 * excess and ref_change < 0.10
        holds &= ok
        parts.append(f"{windy}: psi excess without correction {excess:+.3f} deg, with {corrected:+.3f} deg, "
                     f"ref42 change {100 * ref_change:.1f} %{'' if ok else ' (fails)'}")
    claims.append(Claim("C3", holds, "; ".join(parts)))
    parts, holds = [], True
    for biased in (c for c in cases if "/B/" in c):
        twin = biased.replace("/B/", "/NB/")
        ratios = [table["thesis", biased].mean_abs_deg[j] / max(table["thesis", twin].mean_abs_deg[j], 1e-12)
                  for j in range(3)]
        ok = max(ratios) <= 1.5
        holds &= ok
        parts.append(f"{biased} / {twin}: " + ", ".join(f"{r:.2f}" for r in ratios) + ("" if ok else " (fails)"))
    claims.append(Claim("C4", holds, "mean ratios phi, theta, psi: " + "; ".join(parts)))
    return claims


def _airborne_rms(result: AttitudeResult, log: FlightLog) -> np.ndarray:
    truth = reference_at(result.t, log.reference, max_gap_s=0.011)
    return np.degrees(angle_errors(result.euler, truth, window_masks(result, log)["airborne"]).rms)


def _bias_settle_time(result: AttitudeResult, log: FlightLog) -> float:
    """Seconds from the end of mode 1 until the p, q bias errors stay below the limit (inf: never)."""
    truth = log.truth
    assert truth is not None
    index = np.clip(np.searchsorted(truth.t, result.t), 0, truth.t.size - 1)
    error = np.abs(result.bias[:, :2] - np.asarray(truth.bias)[index, :2]).max(axis=1)
    after = np.asarray(result.mode) > 1
    bad = np.flatnonzero(after & ~(error < INIT_BIAS_LIMIT))
    start = float(result.init["t_end_s"])
    if bad.size == 0:
        return 0.0
    last = int(bad[-1])
    return float(result.t[last + 1] - start) if last + 1 < result.t.size else float("inf")


def _extra_runs(flights: Mapping[str, FlightRecord], setup: FlightSetup, names: Sequence[str],
                progress: ProgressCallback | None, backend: Backend | None
                ) -> tuple[list[CampaignRow], list[Claim], tuple[str, ...]]:
    """Init-offset (two initial errors), B-late and the 1.05 pitot scale (campaign.md only), and the goal."""
    rows: list[CampaignRow] = []
    claims: list[Claim] = []
    notes: list[str] = []
    nw, w = flights["NW"], flights["W"]
    log = case_log(nw, "N/B/NW", seed=setup.seed, sensors=setup.sensors)
    settle = []
    for offset in INIT_OFFSETS_DEG:
        if progress is not None:
            progress(f"init-offset {offset}")
        cfg = AttitudeEKFConfig(init_bias=INIT_BIAS, init_offset_deg=offset)
        result = run_attitude_ekf(log, cfg, backend=backend or campaign_backend())
        label = f"N/B/NW init-offset {offset[0]:g}/{offset[1]:g}/{offset[2]:g} deg"
        rows.extend(campaign_rows({"thesis": result}, log, case=label, seed="0"))
        settle.append(_bias_settle_time(result, log))
    claims.append(Claim("init-offset", all(s <= 100.0 for s in settle),
                        "bias error below 0.002 rad/s after " + ", ".join(f"{s:.1f} s" for s in settle)
                        + " (zero and (10, 10, 20) deg initial error)"))
    liftoff = nw.summary.liftoff_s
    if liftoff is not None:
        if progress is not None:
            progress("B-late")
        late = case_log(nw, "N/B/NW", seed=setup.seed, sensors=setup.sensors, gyro_bias_step_s=float(liftoff))
        rows.extend(campaign_rows(run_estimators(late, names, backend=backend), late, case="N/B/NW B-late",
                                  seed="0"))
    if progress is not None:
        progress("pitot 1.05")
    pitot = case_log(w, "N/NB/W", seed=setup.seed, sensors=setup.sensors, pitot_scale=1.05)
    pitot_results = run_estimators(pitot, names, backend=backend)
    rows.extend(campaign_rows(pitot_results, pitot, case="N/NB/W pitot 1.05", seed="0"))
    if pitot_results["thesis"].wind is not None:
        scale = np.asarray(pitot_results["thesis"].wind.scale)
        finite = scale[np.isfinite(scale)]
        if finite.size:
            notes.append(f"pitot 1.05 run: the wind filter's final k is {finite[-1]:.3f}")
    goal_log = case_log(w, "N/NB/W", seed=setup.seed, sensors=setup.sensors)
    goal = run_attitude_ekf(goal_log, AttitudeEKFConfig(), backend=backend or campaign_backend())
    rms = _airborne_rms(goal, goal_log)
    claims.append(Claim("provisional goal", bool(rms[0] <= 1.5 and rms[1] <= 1.5 and rms[2] <= 3.0),
                        f"N/NB/W thesis airborne RMS {rms[0]:.2f} / {rms[1]:.2f} / {rms[2]:.2f} deg "
                        "(goal 1.5 / 1.5 / 3)"))
    claims.extend(_estimator_effects(goal, goal_log, w))
    return rows, claims, tuple(notes)


def _estimator_effects(result: AttitudeResult, log: FlightLog, record: FlightRecord) -> list[Claim]:
    """The lag T_e and the saw of our roll estimate over the roll doublets (for the robustness campaign's
    estimator effects, thesis Section 5.1 and Fig. 5.1; docs/theory/robustness-campaign.md)."""
    truth = reference_at(result.t, log.reference, max_gap_s=0.011)[:, 0]
    index = np.clip(np.searchsorted(record.t, result.t), 0, record.t.size - 1)
    doublets = record.phase_mask("doublet")[index] & (np.asarray(result.mode) > 1)
    if doublets.sum() < 3:
        return [Claim("lag T_e", False, "the flight has no roll-doublet samples to fit the lag on")]
    lag = fit_roll_lag(result.t, result.euler[:, 0], truth, doublets)
    profile = saw_profile(result.t, wrap_angle(result.euler[:, 0] - truth), log.gps.t, doublets)
    return [
        Claim("lag T_e", lag.time_constant_s <= 0.036,
              f"T_e = {lag.time_constant_s:.3f} s over the doublets (target <= 0.036 s; RMS "
              f"{np.degrees(lag.rms_rad):.3f} deg with it, {np.degrees(lag.rms_without_lag_rad):.3f} deg without)"),
        Claim("saw", bool(np.degrees(profile.peak_to_peak_rad) <= 0.5),
              f"roll error folded over the 0.25 s GPS period: {np.degrees(profile.peak_to_peak_rad):.3f} deg "
              "peak to peak (target <= 0.5 deg; the robustness campaign's saw is 0.5 deg)"),
    ]


def result_summary(result: CampaignResult) -> dict[str, Any]:
    """JSON-ready claims, estimators and notes of a campaign."""
    return {"estimators": list(result.estimators), "unavailable": dict(result.unavailable),
            "claims": [{"name": c.name, "holds": c.holds, "detail": c.detail} for c in result.claims],
            "notes": list(result.notes)}
