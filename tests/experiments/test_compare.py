"""The main job end to end: the acceptance figures of the nominal LQ tracker."""

from __future__ import annotations

import math

import pytest

from uavtrack.experiments import run_comparison


@pytest.fixture(scope="module")
def comparison():
    return run_comparison(["design", "thesis", "sideslip"], disturbances=True)


def test_design_plant_has_no_steady_error(comparison):
    metrics = comparison.run("lq-tracker", "design").metrics
    assert metrics is not None
    assert abs(metrics.e_phi_31s_deg) < 1e-6 and abs(metrics.e_phi_end_deg) < 1e-6
    assert not metrics.saturated


def test_thesis_plant_acceptance(comparison):
    run = comparison.run("lq-tracker", "thesis")
    assert run.result.status == "ok" and run.metrics is not None
    m = run.metrics
    assert not m.saturated
    assert math.isfinite(m.Ts1_s) and math.isfinite(m.Ts2_s)
    assert abs(m.e_phi_31s_deg) < 0.05 and abs(m.e_phi_end_deg) < 0.05
    assert m.peak_da_deg < 25.0 and m.peak_dr_deg < 10.0


def test_lq_tracker_cannot_reject_the_disturbance_steps(comparison):
    # thesis finding: without an estimator a steady roll error remains after the torque steps
    disturbed = comparison.run("lq-tracker", "thesis", disturbed=True).metrics
    assert disturbed is not None
    assert abs(disturbed.e_phi_31s_deg) > 0.1 and abs(disturbed.e_phi_end_deg) > 0.1


def test_every_run_has_a_state_dimension(comparison):
    controllers = {run.controller for run in comparison.runs}
    assert "lq-tracker" in controllers and len(controllers) >= 6
    assert len(comparison.runs) == len(controllers) * 3 * 2
    assert comparison.run("lq-tracker", "thesis").state_dim == 5
    assert comparison.run("integral-ff", "thesis").state_dim == 6


def test_every_controller_is_stable_on_design_and_thesis(comparison):
    for run in comparison.runs:
        if run.plant in ("design", "thesis") and not run.disturbed:
            assert run.result.status == "ok", run.controller
            assert run.metrics is not None and not run.metrics.saturated, run.controller
            assert math.isfinite(run.metrics.Ts1_s) and math.isfinite(run.metrics.Ts2_s), run.controller


@pytest.mark.parametrize("controller", ["ff", "integral-ff", "lq-servo"])
def test_integral_designs_and_ff_have_no_steady_error(comparison, controller):
    for plant in ("design", "thesis"):
        metrics = comparison.run(controller, plant).metrics
        assert metrics is not None
        assert abs(metrics.e_phi_31s_deg) < 0.05, (controller, plant)
