"""The thesis findings are computed from the measured rows (an independent recount here)."""

from __future__ import annotations

import pytest

from uavtrack.analysis.findings import CLOSE_FACTOR, no_disturbance_findings
from uavtrack.experiments import run_comparison


@pytest.fixture(scope="module")
def comparison():
    return run_comparison(["design"])


def test_findings_match_a_recount(comparison):
    runs = [r for r in comparison.runs if r.metrics is not None]
    findings = {f.finding: f for f in no_disturbance_findings(comparison)}
    lq = next(r for r in runs if r.controller == "lq-tracker").metrics
    fastest = min(r.metrics.Ts1_s + r.metrics.Ts2_s for r in runs)
    assert findings["shortest settling times (Ts1 + Ts2)"].holds == (lq.Ts1_s + lq.Ts2_s <= fastest)
    most_p = max(r.metrics.norm_p_dps for r in runs)
    assert findings["most roll-rate energy ||p||"].holds == (lq.norm_p_dps >= most_p)
    da = sorted((r.metrics.norm_da_deg for r in runs), reverse=True)
    assert findings["near the most surface energy (||da|| in the top 2)"].holds == (lq.norm_da_deg >= da[1])
    simple = next(r for r in runs if r.controller == "simple-lq").metrics
    close = (simple.Ts1_s + simple.Ts2_s) <= CLOSE_FACTOR * (lq.Ts1_s + lq.Ts2_s)
    assert findings["Simple LQ is close to the LQ tracker"].holds == close
    assert findings["does not saturate"].holds == (not lq.saturated)
    for finding in findings.values():
        assert finding.holds or finding.explanation


def test_disturbance_findings_match_a_recount():
    from uavtrack.analysis.findings import STEADY_ERROR_DEG, disturbance_findings

    comparison = run_comparison(["thesis"], disturbances=True)
    findings = {f.finding: f for f in disturbance_findings(comparison)}
    lq = comparison.run("lq-tracker", "thesis", disturbed=True).metrics
    minimax = comparison.run("minimax", "thesis", disturbed=True).metrics
    lq_error = max(abs(lq.e_phi_31s_deg), abs(lq.e_phi_end_deg))
    minimax_error = max(abs(minimax.e_phi_31s_deg), abs(minimax.e_phi_end_deg))
    assert findings["the LQ tracker keeps a steady roll error under the torque steps"].holds == (
        lq_error > STEADY_ERROR_DEG)
    assert findings["the minimax tracker rejects them"].holds == (minimax_error <= STEADY_ERROR_DEG)
    tracking_lq = comparison.run("lq-tracker", "thesis").metrics
    tracking_minimax = comparison.run("minimax", "thesis").metrics
    slower = (tracking_minimax.Ts1_s + tracking_minimax.Ts2_s) > (tracking_lq.Ts1_s + tracking_lq.Ts2_s)
    assert findings["the minimax tracker is slower in tracking than the LQ tracker"].holds == slower
