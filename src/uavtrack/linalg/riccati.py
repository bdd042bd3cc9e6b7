"""Discrete algebraic Riccati equation (DARE): checked solution, residual, difference recursion."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .._types import ComplexArray, FloatArray
from ..conventions import (
    RICCATI_PSD_RTOL,
    RICCATI_REFINE_RESIDUAL,
    RICCATI_RESIDUAL_RTOL,
    RICCATI_SYMMETRY_RTOL,
    SCHUR_MARGIN,
)
from ..errors import DimensionError, InvalidValueError, RiccatiError
from .solvability import diagnose_dare
from .structure import spectral_radius

ACCEPTED_RESIDUAL = RICCATI_RESIDUAL_RTOL
"""Largest relative DARE residual (:func:`dare_residual`) a solution may have to be accepted.

The residual is relative to the size of the terms it balances, so rounding alone leaves it near
``n`` machine epsilons on any scaling; the Newton refinement brings a solver's ``P`` there. The value is
:data:`uavtrack.conventions.RICCATI_RESIDUAL_RTOL` (1e-8), shared with the game DARE."""

REFINE_RESIDUAL = RICCATI_REFINE_RESIDUAL
"""Above this relative residual the solver's ``P`` gets Newton (Kleinman / Hewer) refinement steps
(:data:`uavtrack.conventions.RICCATI_REFINE_RESIDUAL`, 1e-12)."""

NEWTON_STEPS = 8
"""Most Newton refinement steps taken on one solution (each must lower the residual to be kept)."""

NEGLIGIBLE_INPUT_WEIGHT = float(np.finfo(float).eps)
"""``R`` counts as lost to rounding when, along one of its eigenvectors ``v``, ``v^T R v`` is below this
fraction of ``v^T B^T P B v`` (machine epsilon, 2.2e-16): ``R + B^T P B`` does not see it there."""

GAIN_CONDITION_LIMIT = 1e12
"""Largest accepted condition number of ``R + B^T P B`` (diagonal scaled to 1), which every gain solves with."""


@dataclass(frozen=True)
class DareSolution:
    """Stabilizing solution of the DARE and the optimal gain ``K = (B^T P B + R)^-1 B^T P A``."""

    P: FloatArray
    K: FloatArray
    residual: float
    """Relative residual of :func:`dare_residual` (the residual over the size of the terms it balances)."""
    closed_loop_eigenvalues: ComplexArray
    newton_steps: int = 0
    """Newton refinement steps applied to the solver's ``P`` (0 when its residual was already small)."""


def _dare_terms(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray,
                P: FloatArray) -> tuple[FloatArray, float]:
    """The residual matrix and the sum of the Frobenius norms of the four terms it balances."""
    APA = A.T @ P @ A
    BPA = B.T @ P @ A
    gain_term = BPA.T @ np.linalg.solve(B.T @ P @ B + R, BPA)
    residual = Q + APA - gain_term - P
    scale = sum(float(np.linalg.norm(term)) for term in (Q, APA, gain_term, P))
    return residual, scale


def dare_residual_matrix(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> FloatArray:
    """``Q + A^T P A - A^T P B (B^T P B + R)^-1 B^T P A - P`` (zero at a solution; thesis eq. 2.26).

    ``R`` may be indefinite (the game DARE of :mod:`uavtrack.linalg.game_riccati`) as long as
    ``B^T P B + R`` is invertible; ``R^-1`` itself is never formed.
    """
    return _dare_terms(A, B, Q, R, P)[0]


def dare_residual(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> float:
    """Relative residual ``||DARE(P)||_F / (||Q|| + ||A^T P A|| + ||A^T P B (R + B^T P B)^-1 B^T P A|| + ||P||)``.

    The residual is measured against the size of the terms it balances, so that it reads the same
    for a problem and for the same problem with its states rescaled (``x -> T x``), and rounding in
    large terms is not taken for an error. 0 when every term is zero.
    """
    residual, scale = _dare_terms(A, B, Q, R, P)
    norm = float(np.linalg.norm(residual))
    return norm / scale if scale > 0.0 else norm


def lq_gain(A: FloatArray, B: FloatArray, R: FloatArray, P: FloatArray) -> FloatArray:
    """``(B^T P B + R)^-1 B^T P A``: the gain belonging to a Riccati matrix ``P``."""
    return np.linalg.solve(B.T @ P @ B + R, B.T @ P @ A)


def refine_dare(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray, *,
                steps: int = NEWTON_STEPS, target: float = REFINE_RESIDUAL) -> tuple[FloatArray, int]:
    """Newton (Kleinman / Hewer) refinement of an approximate stabilizing DARE solution ``P``.

    Each step solves the Stein equation ``A_K^T D A_K - D + DARE(P) = 0`` with the closed loop
    ``A_K = A - B K(P)`` and takes ``P + D`` (Newton's method on the DARE, whose derivative at ``P``
    is ``D -> A_K^T D A_K - D``). A step is kept only when it lowers the relative residual of
    :func:`dare_residual`; the refinement stops at ``target``, after ``steps`` steps, when ``A_K`` is
    not Schur stable, or when a step does not help (the residual is at rounding level). ``R`` may be
    indefinite (game DARE) as long as ``B^T P B + R`` is invertible.

    Returns
    -------
    (P, steps_taken)
        The refined symmetric matrix and the number of Newton steps kept.
    """
    best = 0.5 * (P + P.T)
    best_residual = dare_residual(A, B, Q, R, best)
    taken = 0
    for _ in range(steps):
        if not best_residual > target:
            break
        try:
            closed = A - B @ lq_gain(A, B, R, best)
            if spectral_radius(closed) >= 1.0 - SCHUR_MARGIN:
                break
            with warnings.catch_warnings():
                # an ill-conditioned Stein solve is judged by the residual it leaves, not by its warning
                warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
                step = scipy.linalg.solve_discrete_lyapunov(closed.T, dare_residual_matrix(A, B, Q, R, best))
            candidate = best + 0.5 * (step + step.T)
            candidate_residual = dare_residual(A, B, Q, R, candidate)
        except (np.linalg.LinAlgError, ValueError):
            break
        if not (np.all(np.isfinite(candidate)) and candidate_residual < best_residual):
            break
        best, best_residual, taken = candidate, candidate_residual, taken + 1
    return best, taken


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
    R_name: str = "R",
) -> DareSolution:
    """Solve the DARE and accept the result only when it is a valid stabilizing solution.

    SciPy's solver can return a matrix without raising when the problem has no stabilizing
    solution; this function therefore checks the result itself: finite, symmetric, positive
    semidefinite, relative residual (:func:`dare_residual`, scaled by the terms it balances) below
    :data:`ACCEPTED_RESIDUAL`, an input weight that is not negligible next to ``B^T P B``, a
    well-conditioned ``R + B^T P B``, and ``A - B K`` Schur stable. Where the solver's residual is
    above :data:`REFINE_RESIDUAL`, Newton steps (:func:`refine_dare`) refine ``P`` first.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix.
    B : ndarray, shape (n, m)
        Input matrix.
    Q : ndarray, shape (n, n)
        Symmetric PSD state weight.
    R : ndarray, shape (m, m)
        Symmetric positive definite input weight.
    what : str, default "the DARE"
        Name of the equation in error messages.
    C_r : ndarray, shape (r, n), optional
        Tracked outputs, passed on to :func:`~uavtrack.linalg.diagnose_dare` for the report of a failure.
    Q1 : ndarray, shape (n, n), optional
        Weight of the states outside ``y_r``, passed on to the failure report.
    Q2 : ndarray, shape (r, r), optional
        Tracking-error weight, passed on to the failure report.
    state_names : sequence of str, length n, optional
        State names used in the failure report.
    R_name : str, default "R"
        Name of ``R`` in error messages (the argument the caller's user set).

    Returns
    -------
    DareSolution
        ``P`` ``(n, n)``, ``K`` ``(m, n)``, the relative residual and the eigenvalues of ``A - B K``.

    Raises
    ------
    RiccatiError
        When any check fails. The message and ``error.report`` hold the
        :func:`~uavtrack.linalg.diagnose_dare` report (``C_r``, ``Q1``, ``Q2`` and
        ``state_names`` are passed on to it); a negligible ``R`` or an ill-conditioned
        ``R + B^T P B`` gives a one-line message naming ``R_name`` and the numbers.

    Examples
    --------
    A sampled double integrator (``dt = 0.1`` s):

    >>> import numpy as np
    >>> from uavtrack.linalg import solve_dare
    >>> A = np.array([[1.0, 0.1], [0.0, 1.0]])
    >>> B = np.array([[0.005], [0.1]])
    >>> solution = solve_dare(A, B, np.eye(2), np.eye(1))
    >>> solution.P.shape, solution.K.shape
    ((2, 2), (1, 2))
    >>> bool(solution.residual < 1e-12)
    True
    >>> bool(np.all(np.abs(solution.closed_loop_eigenvalues) < 1.0))  # A - B K is Schur stable
    True
    >>> bool(np.all(np.linalg.eigvalsh(solution.P) > 0.0))
    True

    With ``Q = 0`` the unit-circle modes are not detectable, so no stabilizing solution exists:

    >>> from uavtrack.errors import RiccatiError
    >>> try:
    ...     solve_dare(A, B, np.zeros((2, 2)), np.eye(1))
    ... except RiccatiError:
    ...     print("no stabilizing solution")
    no stabilizing solution
    """
    _check_dare_shapes(A, B, Q, R)
    problem = ""
    P = None
    steps = 0
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        problem = f"the solver failed ({exc})"
    if P is not None:
        problem = _invalid_raw_solution(P)
    if P is not None and not problem:
        P = 0.5 * (P + P.T)
        try:
            if dare_residual(A, B, Q, R, P) > REFINE_RESIDUAL:
                P, steps = refine_dare(A, B, Q, R, P)
            problem = _invalid_solution(A, B, Q, R, P)
        except np.linalg.LinAlgError as exc:
            problem = f"R + B^T P B is singular at the returned P ({exc})"
    if problem or P is None:
        report = diagnose_dare(A, B, Q, R, C_r=C_r, Q1=Q1, Q2=Q2, state_names=state_names, failure=problem)
        raise RiccatiError(f"{what} has no valid stabilizing solution: {problem}.\n{report}", report)
    weight_problem = input_weight_problem(B, R, P, R_name)
    if weight_problem:
        report = diagnose_dare(A, B, Q, R, C_r=C_r, Q1=Q1, Q2=Q2, state_names=state_names, failure=weight_problem)
        raise RiccatiError(f"{what} cannot be solved reliably: {weight_problem}", report)
    radius = spectral_radius(A - B @ lq_gain(A, B, R, P))
    if radius >= 1.0 - SCHUR_MARGIN:
        problem = (f"the closed loop A - B K of the computed solution is not Schur stable (spectral radius "
                   f"{radius:.10g} = 1 - {1.0 - radius:.3g}, not below 1 - {SCHUR_MARGIN:g})")
        report = diagnose_dare(A, B, Q, R, C_r=C_r, Q1=Q1, Q2=Q2, state_names=state_names, failure=problem)
        raise RiccatiError(f"{what} has no valid stabilizing solution: {problem}.\n{report}", report)
    K = lq_gain(A, B, R, P)
    return DareSolution(
        P=P,
        K=K,
        residual=dare_residual(A, B, Q, R, P),
        closed_loop_eigenvalues=np.linalg.eigvals(A - B @ K),
        newton_steps=steps,
    )


def input_weight_problem(B: FloatArray, R: FloatArray, P: FloatArray, R_name: str = "R") -> str:
    """Why ``R + B^T P B`` cannot be trusted for the gains (empty when it can).

    ``R`` (positive definite) is lost to rounding when along one of its eigenvectors ``v`` its
    weight ``v^T R v`` is below :data:`NEGLIGIBLE_INPUT_WEIGHT` times ``v^T B^T P B v``: the sum
    ``R + B^T P B`` then does not see it, and the design would not depend on it. ``R + B^T P B`` is
    ill-conditioned when its condition number, after scaling its diagonal to 1 (so that input units
    do not count), exceeds :data:`GAIN_CONDITION_LIMIT`.
    """
    BPB = B.T @ P @ B
    BPB = 0.5 * (BPB + BPB.T)
    gain_matrix = R + BPB
    weights, vectors = np.linalg.eigh(0.5 * (R + R.T))
    along = np.einsum("ij,ik,kj->j", vectors, BPB, vectors)
    ratios = weights / np.maximum(np.abs(along), np.finfo(float).tiny)
    worst = int(np.argmin(ratios))
    diagonal = np.sqrt(np.abs(np.diag(gain_matrix)))
    scaled = gain_matrix / np.outer(diagonal, diagonal) if np.all(diagonal > 0.0) else gain_matrix
    condition = float(np.linalg.cond(scaled))
    if ratios[worst] < NEGLIGIBLE_INPUT_WEIGHT:
        vector = vectors[:, worst]
        axis = np.flatnonzero(np.abs(vector) > 1e-12)
        direction = ("" if R.shape[0] == 1 else f" in {R_name}[{axis[0]}, {axis[0]}]" if axis.size == 1 else
                     f" along its eigenvector {np.array2string(vector, precision=3, separator=', ')}")
        return (f"the input weight {R_name} is lost to rounding next to B^T P B{direction} (eigenvalue of {R_name} "
                f"{weights[worst]:.3g}, against {along[worst]:.3g} from B^T P B: ratio {ratios[worst]:.3g}, below "
                f"machine epsilon {NEGLIGIBLE_INPUT_WEIGHT:.3g}; condition number of {R_name} + B^T P B "
                f"{condition:.3g}): the gains would not depend on it; raise {R_name} (e.g. above 1e-12 x "
                f"{along[worst]:.3g} = {1e-12 * along[worst]:.3g})")
    if not condition <= GAIN_CONDITION_LIMIT:
        return (f"{R_name} + B^T P B is nearly singular (condition number {condition:.3g} with its diagonal scaled to "
                f"1, above {GAIN_CONDITION_LIMIT:g}): the gains cannot be computed reliably; change {R_name} or the "
                "inputs (B)")
    return ""


def _check_dare_shapes(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray) -> None:
    n = A.shape[0] if np.ndim(A) == 2 else -1
    m = B.shape[1] if np.ndim(B) == 2 else -1
    checks = (("A", A, (n, n), "(n, n)"), ("B", B, (n, m), f"(n, m) with n = {n}"),
              ("Q", Q, (n, n), f"(n, n) = ({n}, {n})"), ("R", R, (m, m), f"(m, m) = ({m}, {m})"))
    for name, value, shape, meaning in checks:
        if np.shape(value) != shape or n < 1 or m < 1:
            raise DimensionError(f"{name} must be {meaning}; got shape {np.shape(value)}")
        if np.iscomplexobj(value):
            raise InvalidValueError(f"{name} must be real; got an array of dtype {np.asarray(value).dtype}")
        if not np.all(np.isfinite(value)):
            raise InvalidValueError(f"{name} must have only finite entries")


def _not_psd(P: FloatArray) -> bool:
    scale = max(1.0, float(np.linalg.norm(P)))
    return bool(np.linalg.eigvalsh(0.5 * (P + P.T))[0] < -RICCATI_PSD_RTOL * scale)


def _invalid_raw_solution(P: FloatArray) -> str:
    if not np.all(np.isfinite(P)):
        return "the solver returned non-finite entries"
    scale = max(1.0, float(np.linalg.norm(P)))
    if np.linalg.norm(P - P.T) > RICCATI_SYMMETRY_RTOL * scale:
        return "the returned P is not symmetric"
    if _not_psd(P):
        return "the returned P is not positive semidefinite"
    return ""


def _invalid_solution(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray) -> str:
    if _not_psd(P):
        return "the refined P is not positive semidefinite"
    residual = dare_residual(A, B, Q, R, P)
    if residual > ACCEPTED_RESIDUAL:
        return f"the returned P has relative residual {residual:.3g} (accepted up to {ACCEPTED_RESIDUAL:g})"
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

    The steady-state gain of the finite-horizon LQR (quadrotor paper eq. 5; docs/theory/quadrotor-experiments.md,
    steady LQR); the count ``j`` is the number of iterations at the first step that meets the test.

    Raises
    ------
    RiccatiError
        When the iteration has not converged after ``max_iter`` steps (e.g. a mode on the unit circle
        that ``Q`` does not see).
    """
    _check_dare_shapes(A, B, Q, R)
    P = np.array(P0, dtype=float)
    P_next = P_previous = P
    for iteration in range(1, max_iter + 1):
        K = lq_gain(A, B, R, P)
        P_next = Q + A.T @ P @ (A - B @ K)
        P_next = 0.5 * (P_next + P_next.T)
        if np.max(np.abs(P_next - P)) <= rtol * np.max(np.abs(P_next)):
            return RiccatiIteration(P=P_next, K=lq_gain(A, B, R, P_next), iterations=iteration)
        P_previous, P = P, P_next
    change = float(np.max(np.abs(P_next - P_previous))) / max(float(np.max(np.abs(P_next))), np.finfo(float).tiny)
    failure = (f"the Riccati iteration did not converge in {max_iter} steps (last relative change {change:.3g}, "
               f"tolerance {rtol:g})")
    report = diagnose_dare(A, B, Q, R, failure=failure)
    raise RiccatiError(f"{failure}.\n{report}", report)
