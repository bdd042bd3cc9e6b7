"""DARE solution, residual, Riccati recursion and the solvability diagnosis (thesis Section 2.3)."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg

from uavtrack.errors import RiccatiError
from uavtrack.linalg import (
    dare_residual,
    diagnose_dare,
    riccati_recursion,
    solve_dare,
)
from uavtrack.linalg.riccati import ACCEPTED_RESIDUAL


def test_solve_dare_agrees_with_python_control_and_scipy(rng):
    A = rng.normal(size=(5, 5))
    B = rng.normal(size=(5, 2))
    Q = np.diag(rng.uniform(0.1, 2.0, 5))
    R = np.diag([0.5, 2.0])
    solution = solve_dare(A, B, Q, R)
    K_control, P_control, _ = control.dlqr(A, B, Q, R)
    np.testing.assert_allclose(solution.P, P_control, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(solution.K, K_control, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(solution.P, scipy.linalg.solve_discrete_are(A, B, Q, R), rtol=1e-8, atol=1e-10)
    assert solution.residual < 1e-9 * np.linalg.norm(Q)
    assert np.max(np.abs(solution.closed_loop_eigenvalues)) < 1.0


def test_residual_detects_a_wrong_solution(rng):
    A = rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 1))
    Q, R = np.eye(3), np.eye(1)
    P = solve_dare(A, B, Q, R).P
    assert dare_residual(A, B, Q, R, P) < 1e-10
    # relative to the balanced terms (about 4 ||P|| here, which mostly cancel): 1 % off gives ~1e-4
    assert dare_residual(A, B, Q, R, 1.01 * P) > 1e-5
    assert dare_residual(A, B, Q, R, 1.01 * P) > 1e3 * ACCEPTED_RESIDUAL


def test_riccati_recursion_converges_to_the_dare(rng):
    A = rng.normal(size=(4, 4)) * 0.6
    B = rng.normal(size=(4, 2))
    Q, R = np.eye(4), np.eye(2)
    P, K = riccati_recursion(A, B, Q, R, Q, 400)
    steady = solve_dare(A, B, Q, R)
    np.testing.assert_allclose(P[0], steady.P, rtol=1e-9)
    np.testing.assert_allclose(K[0], steady.K, rtol=1e-9, atol=1e-12)
    assert P.shape == (401, 4, 4) and K.shape == (400, 2, 4)
    np.testing.assert_allclose(P[-1], Q)


def test_diagnosis_finds_the_unweighted_roll_integrator(model):
    names = model.state_names
    phi = names.index("phi")
    Q = np.diag([1.0 if i != phi else 0.0 for i in range(model.n)])
    report = diagnose_dare(model.A, model.B, Q, np.eye(2), state_names=names)
    assert report.stabilizable
    assert not report.solvable
    hidden = [mode for mode in report.unit_circle_modes if not mode.observable]
    assert len(hidden) == 1
    assert abs(hidden[0].eigenvalue - 1.0) < 1e-9
    assert hidden[0].unseen_states == ("phi",)
    assert "weight phi" in report.suggestion
    assert "UNOBSERVABLE" in str(report)


def test_failed_dare_raises_with_the_report(model):
    phi = model.state_names.index("phi")
    Q = np.diag([1.0 if i != phi else 0.0 for i in range(model.n)])
    with pytest.raises(RiccatiError, match="no valid stabilizing solution") as caught:
        solve_dare(model.A, model.B, Q, np.eye(2), state_names=model.state_names)
    assert caught.value.report is not None
    assert not caught.value.report.solvable
    assert "DARE solvability diagnosis" in str(caught.value)
    assert "phi" in str(caught.value)


def test_theorem1_weighting_is_confirmed_solvable(model):
    # Track [phi, r]: C_r = [V 0] after a permutation (M = 0), Q2 > 0, diagonal Q1 > 0.
    C_r = np.zeros((2, model.n))
    C_r[0, model.state_names.index("phi")] = 1.0
    C_r[1, model.state_names.index("r")] = 1.0
    Q1 = np.diag(np.linspace(0.5, 2.0, model.n))
    Q2 = np.diag([30.0, 300.0])
    H = C_r.T @ np.linalg.inv(C_r @ C_r.T)
    C_bar = np.eye(model.n) - H @ C_r
    Q = C_bar.T @ Q1 @ C_bar + C_r.T @ Q2 @ C_r
    report = diagnose_dare(model.A, model.B, Q, np.eye(2), C_r=C_r, Q1=Q1, Q2=Q2)
    assert report.theorem1_applies is True
    assert report.output_structure is not None and report.output_structure.m_is_zero
    assert report.q_positive_definite and report.solvable
    # and the DARE is indeed solvable on the open-loop model, with a small residual
    solution = solve_dare(model.A, model.B, Q, np.eye(2))
    assert solution.residual < 1e-9 * np.linalg.norm(Q)


def test_washout_output_breaks_the_structure_condition(model):
    report = diagnose_dare(model.A, model.B, np.eye(model.n), np.eye(2), C_r=model.C,
                           Q1=np.eye(model.n), Q2=np.eye(2))
    assert report.output_structure is not None
    assert not report.output_structure.m_is_zero  # r_bar = r - 15 xF uses 3 columns for 2 outputs
    assert report.theorem1_applies is False


def test_unstabilizable_pair_is_reported():
    A = np.diag([1.2, 0.5])
    B = np.array([[0.0], [1.0]])
    report = diagnose_dare(A, B, np.eye(2), np.eye(1))
    assert not report.stabilizable
    assert report.unreachable_unstable_modes == (pytest.approx(1.2),)
    assert "no input reaches" in report.suggestion


def test_validity_tolerances_are_shared_by_the_dare_and_the_game_dare():
    import uavtrack.conventions as conventions
    import uavtrack.linalg.game_riccati as game
    import uavtrack.linalg.riccati as riccati

    assert riccati.ACCEPTED_RESIDUAL == game.GAME_RESIDUAL_RTOL == conventions.RICCATI_RESIDUAL_RTOL == 1e-8
    assert riccati.REFINE_RESIDUAL == game.GAME_REFINE_RESIDUAL == conventions.RICCATI_REFINE_RESIDUAL == 1e-12
    assert conventions.RICCATI_PSD_RTOL == conventions.RICCATI_SYMMETRY_RTOL == 1e-8
    scale = 10.0  # ||P||_F of diag(10, eps) is 10
    assert not riccati._not_psd(np.diag([scale, -0.5 * conventions.RICCATI_PSD_RTOL * scale]))
    assert riccati._not_psd(np.diag([scale, -2.0 * conventions.RICCATI_PSD_RTOL * scale]))
