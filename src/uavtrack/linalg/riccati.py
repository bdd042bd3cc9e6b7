"""Discrete algebraic Riccati equation (DARE): checked solution, residual, difference recursion."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .._types import ComplexArray, FloatArray
from ..conventions import SCHUR_MARGIN
from ..errors import DimensionError, InvalidValueError, RiccatiError
from .solvability import diagnose_dare
from .structure import spectral_radius

ACCEPTED_RESIDUAL = 1e-6
"""Largest relative DARE residual ``||res|| / max(1, ||Q||)`` a solution may have to be accepted."""


@dataclass(frozen=True)
class DareSolution:
    """Stabilizing solution of the DARE and the optimal gain ``K = (B^T P B + R)^-1 B^T P A``."""

    P: FloatArray
    K: FloatArray
    residual: float
    """``||DARE(P)||_F / max(1, ||Q||_F)``."""
    closed_loop_eigenvalues: ComplexArray


def dare_residual_matrix(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> FloatArray:
    """``Q + A^T P A - A^T P B (B^T P B + R)^-1 B^T P A - P`` (zero at a solution; thesis eq. 2.26)."""
    gain_term = np.linalg.solve(B.T @ P @ B + R, B.T @ P @ A)
    return Q + A.T @ P @ A - A.T @ P @ B @ gain_term - P


def dare_residual(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> float:
    """Relative residual ``||DARE(P)||_F / max(1, ||Q||_F)``."""
    scale = max(1.0, float(np.linalg.norm(Q)))
    return float(np.linalg.norm(dare_residual_matrix(A, B, Q, R, P))) / scale


def lq_gain(A: FloatArray, B: FloatArray, R: FloatArray, P: FloatArray) -> FloatArray:
    """``(B^T P B + R)^-1 B^T P A``: the gain belonging to a Riccati matrix ``P``."""
    return np.linalg.solve(B.T @ P @ B + R, B.T @ P @ A)


def solve_dare(
    A: FloatArray,
    B: FloatArray,
    Q: FloatArray,
    R: FloatArray,
    *,
    what: str = "the DARE",
    C_r: FloatArray | None = None,
    Q1: FloatArray | None = None,
    Q2: FloatArray | None = None,
    state_names: Sequence[str] | None = None,
) -> DareSolution:
    """Solve the DARE and accept the result only when it is a valid stabilizing solution.

    SciPy's solver can return a matrix without raising when the problem has no stabilizing
    solution; this function therefore checks the result itself: finite, symmetric, positive
    semidefinite, relative residual below :data:`ACCEPTED_RESIDUAL`, and ``A - B K`` Schur stable.

    Raises
    ------
    RiccatiError
        When any check fails. The message and ``error.report`` hold the
        :func:`~uavtrack.linalg.diagnose_dare` report (``C_r``, ``Q1``, ``Q2`` and
        ``state_names`` are passed on to it).
    """
    _check_dare_shapes(A, B, Q, R)
    problem = ""
    P = None
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        problem = f"the solver failed ({exc})"
    if P is not None:
        problem = _invalid_solution(A, B, Q, R, P)
    if problem or P is None:
        report = diagnose_dare(A, B, Q, R, C_r=C_r, Q1=Q1, Q2=Q2, state_names=state_names)
        raise RiccatiError(f"{what} has no valid stabilizing solution: {problem}.\n{report}", report)
    P = 0.5 * (P + P.T)
    K = lq_gain(A, B, R, P)
    return DareSolution(
        P=P,
        K=K,
        residual=dare_residual(A, B, Q, R, P),
        closed_loop_eigenvalues=np.linalg.eigvals(A - B @ K),
    )


def _check_dare_shapes(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray) -> None:
    n = A.shape[0] if np.ndim(A) == 2 else -1
    m = B.shape[1] if np.ndim(B) == 2 else -1
    checks = (("A", A, (n, n), "(n, n)"), ("B", B, (n, m), f"(n, m) with n = {n}"),
              ("Q", Q, (n, n), f"(n, n) = ({n}, {n})"), ("R", R, (m, m), f"(m, m) = ({m}, {m})"))
    for name, value, shape, meaning in checks:
        if np.shape(value) != shape or n < 1 or m < 1:
            raise DimensionError(f"{name} must be {meaning}; got shape {np.shape(value)}")
        if not np.all(np.isfinite(value)):
            raise InvalidValueError(f"{name} must have only finite entries")


def _invalid_solution(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> str:
    if not np.all(np.isfinite(P)):
        return "the solver returned non-finite entries"
    scale = max(1.0, float(np.linalg.norm(P)))
    if np.linalg.norm(P - P.T) > 1e-8 * scale:
        return "the returned P is not symmetric"
    if np.linalg.eigvalsh(0.5 * (P + P.T))[0] < -1e-8 * scale:
        return "the returned P is not positive semidefinite"
    residual = dare_residual(A, B, Q, R, P)
    if residual > ACCEPTED_RESIDUAL:
        return f"the returned P has relative residual {residual:.3g}"
    radius = spectral_radius(A - B @ lq_gain(A, B, R, P))
    if radius >= 1.0 - SCHUR_MARGIN:
        return f"the closed loop A - B K is not Schur stable (spectral radius {radius:.6g})"
    return ""


def riccati_recursion(
    A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P_terminal: FloatArray, steps: int
) -> tuple[FloatArray, FloatArray]:
    """Backward Riccati difference recursion (thesis eq. 2.3).

    ``P[N] = P_terminal``, ``K[k] = (B^T P[k+1] B + R)^-1 B^T P[k+1] A`` and
    ``P[k] = Q + A^T P[k+1] (A - B K[k])`` for ``k = N-1, ..., 0``, with ``N = steps``.

    Returns
    -------
    (P, K) of shapes ``(N + 1, n, n)`` and ``(N, m, n)``.
    """
    n, m = B.shape
    P = np.empty((steps + 1, n, n))
    K = np.empty((steps, m, n))
    P[steps] = P_terminal
    for k in range(steps - 1, -1, -1):
        K[k] = lq_gain(A, B, R, P[k + 1])
        P_next = Q + A.T @ P[k + 1] @ (A - B @ K[k])
        P[k] = 0.5 * (P_next + P_next.T)
    return P, K


@dataclass(frozen=True)
class RiccatiIteration:
    """Steady state of the Riccati difference map reached by iteration, and the iteration count."""

    P: FloatArray
    K: FloatArray
    iterations: int


def iterate_riccati(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P0: FloatArray, *,
                    rtol: float = 1e-12, max_iter: int = 100000) -> RiccatiIteration:
    """Iterate ``P <- Q + A^T P (A - B K(P))`` from ``P0`` until ``max|P_j - P_(j-1)| <= rtol max|P_j|``.

    The steady-state gain of the finite-horizon LQR (``quadrotor.md`` section 5.2); the count ``j`` is
    the number of iterations at the first step that meets the test.

    Raises
    ------
    RiccatiError
        When the iteration has not converged after ``max_iter`` steps (e.g. a mode on the unit circle
        that ``Q`` does not see).
    """
    _check_dare_shapes(A, B, Q, R)
    P = np.array(P0, dtype=float)
    for iteration in range(1, max_iter + 1):
        K = lq_gain(A, B, R, P)
        P_next = Q + A.T @ P @ (A - B @ K)
        P_next = 0.5 * (P_next + P_next.T)
        if np.max(np.abs(P_next - P)) <= rtol * np.max(np.abs(P_next)):
            return RiccatiIteration(P=P_next, K=lq_gain(A, B, R, P_next), iterations=iteration)
        P = P_next
    report = diagnose_dare(A, B, Q, R)
    raise RiccatiError(f"the Riccati iteration did not converge in {max_iter} steps.\n{report}", report)
