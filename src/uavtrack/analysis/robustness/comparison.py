"""The campaign's numbers next to the thesis' (thesis Chapter 5; docs/theory/robustness-campaign.md, comparison)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["THESIS_NUMBERS", "ComparisonRow", "acceptable_levels", "thesis_comparison"]

THESIS_NUMBERS: dict[str, dict[str, str]] = {
    "lq-tracker": {
        "largest level with PI = 0": "35 %",
        "first level with P_sat > 0": "30 %",
        "Gr(1,1) ≈ 1 up to": "40 %",
        "performance acceptable (worst-case corners) to": "15 %",
        "largest level with PI_design = 0 (thesis-form loop)": "35 %",
        "σ_max(Ge) ≈ 1 up to (p, r, φ columns)": "60 %",
    },
    "minimax": {
        "largest level with PI = 0": "15 %",
        "first level with P_sat > 0": "20 %",
        "Gr(1,1) ≈ 1 up to": "30 %",
        "performance acceptable (worst-case corners) to": "15 %",
        "largest level with PI_design = 0 (thesis-form loop)": "15 %",
        "σ_max(Ge) ≈ 1 up to (p, r, φ columns)": "40 %",
        "Gd entries within 5 % of the ideal I up to": "acceptable to 15 % (leave it from 5 %)",
    },
}
"""Thesis Chapter 5 figures as read from the digit-stripped text."""

GAIN_TOLERANCE = 0.05
"""``|Gr(1,1) − 1|`` within which the steady roll gain counts as ≈ 1."""


@dataclass(frozen=True)
class ComparisonRow:
    """One row of ``comparison.md``: metric, the thesis' value, ours."""

    metric: str
    thesis: str
    ours: str


def _percent(level: float | None) -> str:
    return "none" if level is None else f"{level:g} %"


def _largest_prefix(levels: list[float], ok: list[bool]) -> float | None:
    """The largest level up to which every level satisfies ``ok`` (None when the first does not)."""
    largest = None
    for level, good in zip(levels, ok, strict=True):
        if not good:
            break
        largest = level
    return largest


def acceptable_levels(summary: dict[str, Any]) -> list[bool]:
    """Acceptance per level: PI = 0, P_sat = 0, max Ts ≤ 2x nominal, max ‖e_φ‖₂ ≤ 2x nominal, Gr(1,1) ≈ 1.

    The nominal values are those of the first level when it is 0 %.
    """
    levels = summary["levels_pct"]
    if not levels or levels[0] != 0.0:
        return [False] * len(levels)
    ts_nominal = max(summary["Ts1_max_s"][0] or 0.0, summary["Ts2_max_s"][0] or 0.0)
    norm_nominal = summary["norm_e_phi_max"][0] or 0.0
    verdict = []
    for i in range(len(levels)):
        times = [summary["Ts1_max_s"][i], summary["Ts2_max_s"][i]]
        gains = [summary["Gr11_min"][i], summary["Gr11_max"][i]]
        verdict.append(
            summary["PI"][i] == 0.0
            and (summary["P_sat"][i] or 0.0) == 0.0
            and (summary["P_NS"][i] or 0.0) == 0.0
            and all(t is not None and t <= 2.0 * ts_nominal for t in times)
            and (summary["norm_e_phi_max"][i] or 0.0) <= 2.0 * norm_nominal
            and all(g is not None and abs(g - 1.0) <= GAIN_TOLERANCE for g in gains)
        )
    return verdict


def thesis_comparison(summary: dict[str, Any]) -> list[ComparisonRow]:
    """The comparison table (docs/theory/robustness-campaign.md) for the summary's controller."""
    levels = list(summary["levels_pct"])
    thesis = THESIS_NUMBERS[summary["controller"]]
    stable = _largest_prefix(levels, [pi == 0.0 for pi in summary["PI"]])
    saturating = next((lv for lv, p in zip(levels, summary["P_sat"], strict=True) if (p or 0.0) > 0.0), None)
    gain_ok = [lo is not None and hi is not None and abs(lo - 1.0) <= GAIN_TOLERANCE and abs(hi - 1.0) <= GAIN_TOLERANCE
               for lo, hi in zip(summary["Gr11_min"], summary["Gr11_max"], strict=True)]
    ours = {
        "largest level with PI = 0": _percent(stable),
        "first level with P_sat > 0": _percent(saturating),
        "Gr(1,1) ≈ 1 up to": _percent(_largest_prefix(levels, gain_ok)),
        "performance acceptable (worst-case corners) to": _percent(_largest_prefix(levels, acceptable_levels(summary))),
    }
    if "PI_design" in summary:
        ours["largest level with PI_design = 0 (thesis-form loop)"] = _percent(
            _largest_prefix(levels, [pi == 0.0 for pi in summary["PI_design"]]))
        if summary.get("Gd_design_11_min") and summary["Gd_design_11_min"][0] is not None:
            ideal = ((1.0, "11"), (0.0, "12"), (0.0, "21"), (1.0, "22"))
            gd_ok = [all(summary[f"Gd_design_{entry}_{bound}"][i] is not None
                         and abs(summary[f"Gd_design_{entry}_{bound}"][i] - value) <= GAIN_TOLERANCE
                         for value, entry in ideal for bound in ("min", "max")) for i in range(len(levels))]
            ours["Gd entries within 5 % of the ideal I up to"] = _percent(_largest_prefix(levels, gd_ok))
        sigma_ok = [s is not None and abs(s - 1.0) <= GAIN_TOLERANCE for s in summary["sigma_Ge_states_max"]]
        ours["σ_max(Ge) ≈ 1 up to (p, r, φ columns)"] = _percent(_largest_prefix(levels, sigma_ok))
    return [ComparisonRow(metric, thesis[metric], ours.get(metric, "–")) for metric in thesis]
