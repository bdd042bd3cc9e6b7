"""The coordinate-search tuner and its objective (thesis Section 2.5 rules)."""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.experiments.config import FFConfig, PIDConfig, SimpleLQConfig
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
