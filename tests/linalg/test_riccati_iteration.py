"""Riccati iteration to the steady state (quadrotor paper eq. 5) on the quadrotor hover model."""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.errors import RiccatiError
from uavtrack.linalg import iterate_riccati, solve_dare
from uavtrack.models.quadrotor import discrete_hover_model

REG_Q = np.diag([0.04] * 3 + [4.0] * 3 + [0.04] * 3 + [1.0] * 3)
REG_R = np.diag([1.0, 100.0, 100.0, 2500.0])


def test_iteration_reaches_the_dare_gain_and_reports_its_count():
    model = discrete_hover_model()
    result = iterate_riccati(model.A, model.B, REG_Q, REG_R, 100 * REG_Q)
    dare = solve_dare(model.A, model.B, REG_Q, REG_R)
    assert np.linalg.norm(result.K - dare.K) <= 1e-8 * np.linalg.norm(dare.K)
    assert 100 < result.iterations < 1000
    # a looser tolerance stops earlier and is less accurate
    loose = iterate_riccati(model.A, model.B, REG_Q, REG_R, 100 * REG_Q, rtol=1e-6)
    assert loose.iterations < result.iterations
    assert np.linalg.norm(loose.K - dare.K) > np.linalg.norm(result.K - dare.K)


def test_unseen_unit_circle_mode_does_not_converge():
    # the integrator is reachable but unweighted: P decays like 1/k and never meets the test
    A = np.diag([1.0, 0.5])
    B = np.array([[1.0], [1.0]])
    with pytest.raises(RiccatiError, match="did not converge"):
        iterate_riccati(A, B, np.diag([0.0, 1.0]), np.eye(1), np.eye(2), max_iter=200)


def test_non_convergence_with_both_conditions_holding_says_what_failed():
    # a barely weighted integrator: a stabilizing solution exists, but the iteration crawls; the diagnosis
    # must report the failed iteration instead of only "a stabilizing solution exists"
    A, B = np.eye(1), np.eye(1)
    with pytest.raises(RiccatiError, match=r"did not converge in 50 steps \(last relative change") as info:
        iterate_riccati(A, B, np.array([[1e-16]]), np.eye(1), np.eye(1), max_iter=50)
    report = info.value.report
    assert report.solvable
    assert "failed numerically: the Riccati iteration did not converge" in report.suggestion
    assert "both conditions hold: a stabilizing solution exists" not in str(info.value)
