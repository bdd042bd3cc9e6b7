"""The coordinate-search tuner and its objective (thesis Section 2.5 rules)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.errors import InvalidValueError
from uavtrack.experiments import tuning
from uavtrack.experiments.config import FFConfig, LQTrackerConfig, PIDConfig, PrestabilizationConfig, SimpleLQConfig
from uavtrack.experiments.tuning import INFEASIBLE, evaluate, overshoot, tune


def test_overshoot_of_a_synthetic_doublet():
    dt = 0.04
    steps = 1250
    reference = np.zeros(steps)
    reference[125:800] = 1.0
    reference[800:] = -1.0
    phi = reference.copy()
    phi[200] = 1.1  # 10 % of the +1 step
    phi[900] = -1.3  # 0.3 beyond -1 on a step of size 2: 15 %
    assert overshoot(phi, reference, dt) == pytest.approx(0.15)


def test_objective_marks_saturation_and_overshoot_infeasible():
    umn = evaluate(PIDConfig(K_p=0.64, K_i=0.20, K_d=0.07, yaw_gain=0.065, windup_fraction=0.2))  # UMN gains
    assert not umn.feasible and "saturates" in umn.reason and umn.cost > INFEASIBLE
    ff = evaluate(FFConfig())
    assert ff.feasible and ff.cost == pytest.approx(ff.Ts1_s + ff.Ts2_s, abs=0.01)


def test_tuning_never_worsens_and_is_deterministic():
    start = SimpleLQConfig()
    first = tune(start, budget=25)
    second = tune(start, budget=25)
    assert first.evaluation.cost <= first.initial.cost
    assert first.config == second.config
    assert first.evaluations <= 25
    costs = [cost for _, cost in first.history]
    assert costs == sorted(costs, reverse=True)


# --- issue 13, fault 4: start values the search cannot use, and the budget ---------------------------

@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if the tuner evaluates anything (the checks must come first)."""
    def refuse(*args, **kwargs):
        raise AssertionError("the tuner simulated before refusing its input")

    monkeypatch.setattr(tuning, "evaluate", refuse)


@pytest.mark.parametrize(("config", "message"), [
    (LQTrackerConfig(Q1_diag=[0.0] * 8), r"start value of Q1_diag\[0\] is 0\.0; it is searched on a log scale and "
                                         r"must be a finite number > 0"),
    (SimpleLQConfig(w_p=-1.0), r"start value of w_p is -1\.0; .*log scale"),
    (PIDConfig(windup_fraction=0.0), r"start value of windup_fraction is 0\.0"),
    (FFConfig(poles=[1.2, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2]),
     r"start value of poles\[0\] is 1\.2; poles are searched on a logit scale and must lie strictly between 0 and 1"),
    (FFConfig(poles=[0.9, 0.0, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2]), r"poles\[1\] is 0\.0"),
    (LQTrackerConfig(prestabilize=PrestabilizationConfig(method="lqr")),
     r"does not set prestabilize\.poles, which the tuner searches \(set prestabilize\.method = 'poles'"),
    (LQTrackerConfig(Q2_diag=[1.0]), r"Q2_diag holds 1 value\(s\); the tuner searches Q2_diag\[1\], so it needs at "
                                     r"least 2"),
], ids=("zero-weight", "negative-weight", "zero-fraction", "pole-above-1", "pole-at-0", "no-poles", "short-list"))
def test_unsearchable_start_value_is_refused_before_any_simulation(config, message, no_simulation):
    with pytest.raises(InvalidValueError, match=message):
        tune(config, budget=5)


@pytest.mark.parametrize("budget", [0, -3, 2.5])
def test_budget_below_one_is_refused(budget, no_simulation):
    with pytest.raises(InvalidValueError, match=re.escape(f"budget must be a whole number >= 1; got {budget!r}")):
        tune(SimpleLQConfig(), budget=budget)


@pytest.mark.parametrize(("args", "text"), [
    (["--budget", "0"], "error: --budget must be a whole number >= 1 (simulations); got 0"),
    (["--budget", "-2"], "error: --budget must be a whole number >= 1 (simulations); got -2"),
])
def test_cli_refuses_a_budget_below_one(args, text, tmp_path):
    result = CliRunner().invoke(app, ["tune", "simple-lq", *args, "--out", str(tmp_path / "out"), "--quiet"])
    assert result.exit_code == 2
    assert result.output.strip() == text
    assert not (tmp_path / "out").exists()


def test_cli_refuses_a_zero_tunable_weight_in_one_line(tmp_path):
    start = tmp_path / "start.toml"
    start.write_text("Q1_diag = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n")
    result = CliRunner().invoke(app, ["tune", "lq-tracker", "--config", str(start), "--budget", "3",
                                      "--out", str(tmp_path / "out"), "--quiet"])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output
    assert lines[0].startswith("error: tune lq-tracker: the start value of Q1_diag[0] is 0.0")
    assert not (tmp_path / "out").exists()
