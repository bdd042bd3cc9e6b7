"""The thesis' qualitative findings (thesis Sections 2.5 and 3.4, Tables 2.1 and 3.1), checked on measured rows.

Each finding is a comparison between the LQ tracker and the other controllers of one plant; the
verdict says whether it holds, with the numbers behind it and, where it does not, which
controller contradicts it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .comparison import Comparison, ComparisonRun
from .metrics import RollDoubletMetrics

LQ_TRACKER = "lq-tracker"
MINIMAX = "minimax"
STEADY_ERROR_DEG = 0.1
"""A steady roll error above this [deg] at 31 s or at the end counts as "not rejected"."""
SIMPLE_LQ = "simple-lq"
CLOSE_FACTOR = 1.5
"""Simple LQ is "close" when its settling-time sum is within this factor of the LQ tracker's."""


@dataclass(frozen=True)
class Finding:
    """One thesis finding on one plant."""

    finding: str
    plant: str
    holds: bool
    measured: str
    explanation: str


def _settling(m: RollDoubletMetrics) -> float:
    return m.Ts1_s + m.Ts2_s


def _rank(runs: list[ComparisonRun], key: Callable[[RollDoubletMetrics], float], name: str,
          largest: bool) -> tuple[int, ComparisonRun]:
    ordered = sorted((r for r in runs if r.metrics is not None), key=lambda r: key(r.metrics), reverse=largest)  # type: ignore[arg-type]
    names = [r.controller for r in ordered]
    return (names.index(name) + 1 if name in names else len(names) + 1), ordered[0]


def _extreme(finding: str, plant: str, runs: list[ComparisonRun], key: Callable[[RollDoubletMetrics], float],
             label: str, unit: str, largest: bool, within: int = 1, tie: float = 0.0) -> Finding:
    """The LQ tracker ranks within the first ``within`` by ``key``; ``tie`` is the resolution of ``key``."""
    rank, best = _rank(runs, key, LQ_TRACKER, largest)
    lq = next(r for r in runs if r.controller == LQ_TRACKER)
    assert lq.metrics is not None and best.metrics is not None
    value, best_value = key(lq.metrics), key(best.metrics)
    holds = rank <= within
    measured = f"LQ tracker {label} = {value:.3g} {unit} (rank {rank} of {len(runs)})"
    explanation = ""
    if not holds:
        explanation = f"{best.controller} has {'more' if largest else 'less'}: {best_value:.3g} {unit}"
        if tie and abs(value - best_value) <= 2 * tie + 1e-9:
            samples = round(abs(value - best_value) / tie)
            explanation += (f"; {samples} sample(s) of {tie:g} s apart, a tie at the floor that the 0.2 s delay "
                            "and the surface limits set for every design")
    return Finding(finding, plant, holds, measured, explanation)


def no_disturbance_findings(comparison: Comparison) -> list[Finding]:
    """The no-disturbance findings of the thesis' Chapter 2 on every plant of ``comparison``."""
    findings: list[Finding] = []
    for plant in dict.fromkeys(run.plant for run in comparison.runs):
        runs = [r for r in comparison.runs if r.plant == plant and not r.disturbed and r.metrics is not None]
        if not any(r.controller == LQ_TRACKER for r in runs) or len(runs) < 2:
            continue
        dt = float(runs[0].result.t[1] - runs[0].result.t[0])
        findings.append(_extreme("shortest settling times (Ts1 + Ts2)", plant, runs, _settling, "Ts1 + Ts2", "s",
                                 largest=False, tie=dt))
        findings.append(_extreme("smallest mean roll error", plant, runs, lambda m: m.mean_abs_e_phi_deg,
                                 "mean |e_phi|", "deg", largest=False))
        simple = next((r for r in runs if r.controller == SIMPLE_LQ), None)
        lq = next(r for r in runs if r.controller == LQ_TRACKER)
        assert lq.metrics is not None
        if simple is not None and simple.metrics is not None:
            ratio = _settling(simple.metrics) / _settling(lq.metrics)
            holds = ratio <= CLOSE_FACTOR
            findings.append(Finding(
                "Simple LQ is close to the LQ tracker", plant, holds,
                f"Simple LQ Ts1 + Ts2 = {_settling(simple.metrics):.3g} s, {ratio:.2f} x the LQ tracker's",
                "" if holds else f"more than {CLOSE_FACTOR} x slower"))
        findings.append(_extreme("most roll-rate energy ||p||", plant, runs, lambda m: m.norm_p_dps, "||p||",
                                 "deg/s", largest=True))
        findings.append(_extreme("near the most surface energy (||da|| in the top 2)", plant, runs,
                                 lambda m: m.norm_da_deg, "||da||", "deg", largest=True, within=2))
        peaks = f"peak da = {lq.metrics.peak_da_deg:.3g} deg, peak dr = {lq.metrics.peak_dr_deg:.3g} deg"
        findings.append(Finding("does not saturate", plant, not lq.metrics.saturated, peaks,
                                "" if not lq.metrics.saturated else "a surface reached its limit"))
    return findings


def _steady_error(m: RollDoubletMetrics) -> float:
    return max(abs(m.e_phi_31s_deg), abs(m.e_phi_end_deg))


def disturbance_findings(comparison: Comparison) -> list[Finding]:
    """The Chapter 3 findings (thesis Section 3.4, Table 3.1) on every plant with disturbed runs."""
    findings: list[Finding] = []
    for plant in dict.fromkeys(run.plant for run in comparison.runs if run.disturbed):
        runs = {r.controller: r for r in comparison.runs if r.plant == plant and r.disturbed and r.metrics is not None}
        lq, minimax = runs.get(LQ_TRACKER), runs.get(MINIMAX)
        if lq is not None and lq.metrics is not None:
            error = _steady_error(lq.metrics)
            findings.append(Finding(
                "the LQ tracker keeps a steady roll error under the torque steps", plant, error > STEADY_ERROR_DEG,
                f"LQ tracker e31 = {lq.metrics.e_phi_31s_deg:.3g} deg, e_end = {lq.metrics.e_phi_end_deg:.3g} deg",
                "" if error > STEADY_ERROR_DEG else f"its steady error stays below {STEADY_ERROR_DEG} deg"))
        if minimax is None or minimax.metrics is None:
            continue
        error = _steady_error(minimax.metrics)
        findings.append(Finding(
            "the minimax tracker rejects them", plant, error <= STEADY_ERROR_DEG,
            f"minimax e31 = {minimax.metrics.e_phi_31s_deg:.3g} deg, e_end = {minimax.metrics.e_phi_end_deg:.3g} deg",
            "" if error <= STEADY_ERROR_DEG else f"a steady error of {error:.3g} deg remains"))
        rejecting = {n: r for n, r in runs.items()
                     if r.metrics is not None and _steady_error(r.metrics) <= STEADY_ERROR_DEG}
        tracking = {r.controller: r.metrics for r in comparison.runs
                    if r.plant == plant and not r.disturbed and r.metrics is not None}
        if LQ_TRACKER in tracking and MINIMAX in tracking:  # tracking speed: the runs without disturbances
            t_minimax, t_lq = _settling(tracking[MINIMAX]), _settling(tracking[LQ_TRACKER])
            slower = t_minimax > t_lq
            findings.append(Finding(
                "the minimax tracker is slower in tracking than the LQ tracker", plant, slower,
                f"Ts1 + Ts2 without disturbances: minimax {t_minimax:.3g} s, LQ tracker {t_lq:.3g} s",
                "" if slower else "its disturbance estimate also absorbs the servo lag and speeds up the transients"))
        smallest = min(rejecting.values(), key=lambda r: r.state_dim) if rejecting else None
        holds = smallest is not None and minimax.state_dim <= smallest.state_dim
        others = ", ".join(f"{n} {r.state_dim}" for n, r in rejecting.items() if n != MINIMAX) or "none"
        findings.append(Finding(
            "the minimax tracker has the smallest state dimension among the rejecting designs", plant, holds,
            f"minimax {minimax.state_dim} states; other rejecting designs: {others}",
            "" if holds or smallest is None else f"{smallest.controller} needs only {smallest.state_dim}"))
    return findings
