"""Ill-scaled but well-posed DAREs (issue 13, fault 12): the accepted P is the exact one.

The acceptance test measures the residual against the size of the terms it balances, so rounding
in large terms is not taken for an error, and Newton (Kleinman / Hewer) steps refine a solver's
result whose residual is still large. Every test compares the accepted ``P`` with a solution known
in closed form: the nilpotent problem of the issue (``X = diag(1, 1 + d^2)``), and decoupled scalar
problems mixed by a rotation and rescaled by powers of two (exact in floating point, so the exact
solution of the scaled problem is ``T P T``).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from uavtrack.linalg import dare_residual, solve_dare
from uavtrack.linalg.game_riccati import solve_game_dare
from uavtrack.linalg.riccati import ACCEPTED_RESIDUAL, refine_dare

ILL_SCALES = (1e2, 1e4, 1e6)
POWER_OF_TWO_SCALES = (np.array([1.0, 2.0**10, 2.0**20]), np.array([2.0**20, 1.0, 2.0**-10]))
"""State scalings ``T = diag(s)`` up to about 1e6 (powers of two, so ``T^-1 A T`` is exact)."""


def _nilpotent(d: float) -> tuple[np.ndarray, ...]:
    """The issue's problem: A = [[0, d], [0, 0]], B = e2, Q = I, R = 1; X = diag(1, 1 + d^2), K = 0."""
    return (np.array([[0.0, d], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.eye(2), np.eye(1),
            np.diag([1.0, 1.0 + d * d]))


def _scalar_dare(a: np.ndarray, s: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Stabilizing root of ``s p^2 + (1 - a^2 - q s) p - q = 0`` (scalar DARE with s = b^2 / r)."""
    c = 1.0 - a**2 - q * s
    return (-c + np.sqrt(c**2 + 4.0 * s * q)) / (2.0 * s)


def _assert_close(P: np.ndarray, exact: np.ndarray, rtol: float) -> None:
    """``||P - exact|| <= rtol ||exact||`` (entries far below the norm are only known to rounding of it)."""
    error = float(np.linalg.norm(P - exact)) / float(np.linalg.norm(exact))
    assert error <= rtol, f"relative error {error:.3g} of P"


def _rotation(n: int) -> np.ndarray:
    rng = np.random.default_rng(1312)
    U, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return U


@pytest.mark.parametrize("d", ILL_SCALES)
def test_ill_scaled_nilpotent_dare_is_accepted_with_the_exact_solution(d):
    A, B, Q, R, X = _nilpotent(d)
    solution = solve_dare(A, B, Q, R)  # d = 1e4, 1e6 were refused ("relative residual 2.08e-06", "0.000604")
    _assert_close(solution.P, X, 1e-12)
    np.testing.assert_allclose(solution.K, 0.0, atol=1e-12)
    assert solution.residual <= ACCEPTED_RESIDUAL
    assert dare_residual(A, B, Q, R, X) == 0.0


@pytest.mark.parametrize("scale", POWER_OF_TWO_SCALES, ids=("up-to-2^20", "2^20-to-2^-10"))
def test_rescaled_states_give_the_transformed_exact_solution(scale):
    # decoupled scalar problems (one unstable) mixed by a rotation, then x = T z with T = diag(scale)
    a, b, q, r = np.array([1.2, 0.9, -0.7]), np.array([1.0, 0.5, 2.0]), np.array([1.0, 2.0, 0.5]), np.ones(3)
    p = _scalar_dare(a, b**2 / r, q)
    U = _rotation(3)
    A, B, Q, R = U @ np.diag(a) @ U.T, U @ np.diag(b), U @ np.diag(q) @ U.T, np.diag(r)
    P_exact = U @ np.diag(p) @ U.T
    T, T_inv = np.diag(scale), np.diag(1.0 / scale)
    solution = solve_dare(T_inv @ A @ T, T_inv @ B, T @ Q @ T, R)
    # back in the original coordinates the accepted P is the exact one; K transforms as K T
    _assert_close(T_inv @ solution.P @ T_inv, P_exact, 1e-9)
    K_exact = np.linalg.solve(R + B.T @ P_exact @ B, B.T @ P_exact @ A)
    np.testing.assert_allclose(solution.K @ T_inv, K_exact, rtol=1e-9, atol=1e-9)
    assert solution.residual <= ACCEPTED_RESIDUAL


def test_newton_refinement_repairs_an_inaccurate_solver_result(monkeypatch):
    # a solver result off by 1e-4 (relative) is refined to the exact solution instead of being refused
    A, B, Q, R, X = _nilpotent(1e3)
    perturbation = np.array([[1.0, 0.5], [0.5, -1.0]]) * 1e-4
    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", lambda *args, **kwargs: X * (1.0 + perturbation))
    solution = solve_dare(A, B, Q, R)
    assert solution.newton_steps >= 1
    _assert_close(solution.P, X, 1e-12)
    assert solution.residual <= ACCEPTED_RESIDUAL


def test_refine_dare_converges_quadratically_from_a_perturbed_solution():
    a, b, q = np.array([1.2, 0.9, -0.7]), np.array([1.0, 0.5, 2.0]), np.array([1.0, 2.0, 0.5])
    p = _scalar_dare(a, b**2, q)
    A, B, Q, R = np.diag(a), np.diag(b), np.diag(q), np.eye(3)
    start = np.diag(p * 1.01)
    refined, steps = refine_dare(A, B, Q, R, start)
    np.testing.assert_allclose(np.diag(refined), p, rtol=1e-13)
    assert 1 <= steps <= 6  # Newton: a handful of steps from 1 %
    assert dare_residual(A, B, Q, R, refined) < 1e-14


def test_refinement_keeps_a_wrong_solution_refused(monkeypatch):
    # a non-stabilizing root is not "repaired" into acceptance: A - B K(P) is unstable, so no Newton step
    A, B, Q, R = np.array([[2.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]])
    c = 1.0 - 4.0 - 1.0
    wrong = np.array([[(-c - np.sqrt(c**2 + 4.0)) / 2.0]])  # the negative root of the scalar DARE
    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", lambda *args, **kwargs: wrong)
    with pytest.raises(np.linalg.LinAlgError, match="not positive semidefinite"):
        solve_dare(A, B, Q, R)


# --- the game DARE of the minimax tracker ----------------------------------------------------------


@pytest.mark.parametrize("d", ILL_SCALES)
def test_ill_scaled_game_dare_is_accepted_with_the_exact_solution(d):
    # disturbance through e2 as well: B_bar^T X A = 0, so X = diag(1, 1 + d^2) solves the game DARE for
    # any gamma with gamma^2 R_d > B_d^T X B_d
    A, B, Q, R_u, X = _nilpotent(d)
    B_d, R_d = np.array([[0.0], [0.5]]), np.eye(1)
    gamma = 2.0 * np.sqrt(1.0 + d * d)
    solution, reason = solve_game_dare(A, B, B_d, Q, R_u, R_d, gamma)
    assert solution is not None, reason  # d = 1e4, 1e6 were refused ("residual 1.93e-06", "0.000604")
    _assert_close(solution.P, X, 1e-12)
    np.testing.assert_allclose(solution.K_x2, 0.0, atol=1e-12)
    assert solution.game_margin == pytest.approx(gamma**2 - 0.25 * (1.0 + d * d), rel=1e-12)


def _scalar_game_problem(gamma: float) -> tuple[np.ndarray, ...]:
    """Decoupled scalar games mixed by a rotation; the effective s = b^2 / r_u - b_d^2 / (gamma^2 r_d)."""
    a, b, b_d, q = np.array([1.2, 0.9, -0.7]), np.array([1.0, 0.5, 2.0]), np.array([0.3, 0.2, 0.4]), np.ones(3)
    p = _scalar_dare(a, b**2 - b_d**2 / gamma**2, q)
    U = _rotation(3)
    return U @ np.diag(a) @ U.T, U @ np.diag(b), U @ np.diag(b_d), U @ np.diag(q) @ U.T, U @ np.diag(p) @ U.T


@pytest.mark.parametrize("scale", POWER_OF_TWO_SCALES, ids=("up-to-2^20", "2^20-to-2^-10"))
def test_rescaled_game_dare_gives_the_transformed_exact_solution(scale):
    gamma = 5.0
    Phi, B, B_d, Q, P_exact = _scalar_game_problem(gamma)
    T, T_inv = np.diag(scale), np.diag(1.0 / scale)
    solution, reason = solve_game_dare(T_inv @ Phi @ T, T_inv @ B, T_inv @ B_d, T @ Q @ T, np.eye(3), np.eye(3),
                                       gamma)
    assert solution is not None, reason
    _assert_close(T_inv @ solution.P @ T_inv, P_exact, 1e-9)
    assert solution.residual <= 1e-12


def test_game_newton_refinement_repairs_an_inaccurate_solver_result(monkeypatch):
    A, B, Q, R_u, X = _nilpotent(1e3)
    B_d, R_d, gamma = np.array([[0.0], [0.5]]), np.eye(1), 2.0 * np.sqrt(1.0 + 1e6)
    perturbation = np.array([[1.0, 0.5], [0.5, -1.0]]) * 1e-4
    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", lambda *args, **kwargs: X * (1.0 + perturbation))
    solution, reason = solve_game_dare(A, B, B_d, Q, R_u, R_d, gamma)
    assert solution is not None, reason
    assert solution.newton_steps >= 1
    _assert_close(solution.P, X, 1e-12)
