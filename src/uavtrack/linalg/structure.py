"""Structural tests of linear systems: stability, reachability and the PBH rank tests.

All functions are for discrete time unless their name says otherwise; a discrete mode is
"unstable or marginal" when ``|lambda| >= 1 - SCHUR_MARGIN``.
"""

from __future__ import annotations

import numpy as np

from .._types import ComplexArray, FloatArray
from ..conventions import RANK_RTOL, SCHUR_MARGIN


def spectral_radius(A: FloatArray) -> float:
    """Largest eigenvalue modulus of ``A`` (``A`` may be a stack ``(..., n, n)``: the max over all)."""
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if np.size(A) else 0.0


def is_schur_stable(A: FloatArray, margin: float = SCHUR_MARGIN) -> bool:
    """True when every eigenvalue of ``A`` lies strictly inside the unit circle (by ``margin``)."""
    return spectral_radius(A) < 1.0 - margin


def matrix_rank(M: FloatArray, rtol: float = RANK_RTOL) -> int:
    """Numerical rank: singular values above ``rtol`` times the largest one (and above tiny)."""
    if M.size == 0:
        return 0
    singular_values = np.linalg.svd(M, compute_uv=False)
    threshold = max(rtol * float(singular_values[0]), np.finfo(float).tiny)
    return int(np.sum(singular_values > threshold))


def reachability_matrix(A: FloatArray, B: FloatArray) -> FloatArray:
    """Kalman reachability matrix ``[B, A B, ..., A^(n-1) B]`` (thesis eq. 2.27)."""
    n = A.shape[0]
    blocks = [B]
    for _ in range(n - 1):
        blocks.append(A @ blocks[-1])
    return np.hstack(blocks)


def is_reachable(A: FloatArray, B: FloatArray) -> bool:
    """Kalman rank test. Prefer the PBH tests for badly scaled systems."""
    return not pbh_uncontrollable_modes(A, B, only_unstable=False).size


def pbh_uncontrollable_modes(
    A: FloatArray, B: FloatArray, *, only_unstable: bool = True, margin: float = SCHUR_MARGIN
) -> ComplexArray:
    """Eigenvalues ``lambda`` of ``A`` with ``rank([A - lambda I, B]) < n`` (PBH test).

    With ``only_unstable`` only the modes with ``|lambda| >= 1 - margin`` are tested, so an empty
    result means ``(A, B)`` is stabilizable.
    """
    n = A.shape[0]
    found = []
    for eigenvalue in _distinct(np.linalg.eigvals(A)):
        if only_unstable and abs(eigenvalue) < 1.0 - margin:
            continue
        test = np.hstack([A - eigenvalue * np.eye(n), B.astype(complex)])
        if matrix_rank(test) < n:
            found.append(eigenvalue)
    return np.array(found, dtype=complex)


def pbh_unobservable_modes(
    A: FloatArray, C: FloatArray, *, eigenvalues: ComplexArray | None = None
) -> ComplexArray:
    """Eigenvalues ``lambda`` (of ``A``, or the given subset) with ``rank([A - lambda I; C]) < n``.

    This is the observability test of thesis eq. 2.29 with ``C = Q^(1/2)``.
    """
    n = A.shape[0]
    candidates = _distinct(np.linalg.eigvals(A) if eigenvalues is None else np.asarray(eigenvalues))
    found = []
    for eigenvalue in candidates:
        test = np.vstack([A - eigenvalue * np.eye(n), C.astype(complex)])
        if matrix_rank(test) < n:
            found.append(eigenvalue)
    return np.array(found, dtype=complex)


def is_stabilizable(A: FloatArray, B: FloatArray) -> bool:
    """True when every unstable or marginal mode of ``A`` is reachable from ``B``."""
    return pbh_uncontrollable_modes(A, B, only_unstable=True).size == 0


def _distinct(values: ComplexArray, tol: float = 1e-7) -> list[complex]:
    """Eigenvalues with near-duplicates (within ``tol`` relative) merged, in input order."""
    kept: list[complex] = []
    for value in np.asarray(values, dtype=complex):
        if all(abs(value - other) > tol * max(1.0, abs(other)) for other in kept):
            kept.append(complex(value))
    return kept
