"""Square-root balanced truncation of the stable part of a discrete controller."""

from __future__ import annotations

import numpy as np
from scipy.linalg import schur, solve_discrete_lyapunov, solve_sylvester

from ...._types import FloatArray


def _psd_factor(P: FloatArray) -> FloatArray:
    """``L`` with ``L L^T = P`` for a symmetric PSD ``P`` (eigenvalues clipped at zero)."""
    values, vectors = np.linalg.eigh(0.5 * (P + P.T))
    return vectors * np.sqrt(np.clip(values, 0.0, None))


def _balanced_truncation(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray,
                         order: int) -> tuple[tuple[FloatArray, FloatArray, FloatArray, FloatArray], FloatArray]:
    """Square-root balanced truncation of the stable part of a discrete system to ``order`` states.

    The modes with ``|lambda| >= 1`` (if any) are separated by an ordered Schur form and a
    Sylvester equation and kept unchanged. Returns the reduced ``(A, B, C, D)`` and the Hankel
    singular values of the stable part.
    """
    n = A.shape[0]
    T, Z, n_stable = schur(A, output="real", sort="iuc")
    n_unstable = n - n_stable
    if n_unstable:
        T11, T12, T22 = T[:n_stable, :n_stable], T[:n_stable, n_stable:], T[n_stable:, n_stable:]
        # [I X; 0 I] block-diagonalizes T when T11 X - X T22 = -T12
        X = solve_sylvester(T11, -T22, -T12)
        left = np.block([[np.eye(n_stable), -X], [np.zeros((n_unstable, n_stable)), np.eye(n_unstable)]])
        right = np.block([[np.eye(n_stable), X], [np.zeros((n_unstable, n_stable)), np.eye(n_unstable)]])
        Bt, Ct = left @ Z.T @ B, C @ Z @ right
        As, Bs, Cs = T11, Bt[:n_stable], Ct[:, :n_stable]
        Au, Bu, Cu = T22, Bt[n_stable:], Ct[:, n_stable:]
    else:
        As, Bs, Cs = A, B, C
        Au, Bu, Cu = np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0))
    keep = max(0, min(order - n_unstable, n_stable))
    if n_stable == 0:
        return (A, B, C, D), np.zeros(0)
    P = solve_discrete_lyapunov(As, Bs @ Bs.T)
    Q = solve_discrete_lyapunov(As.T, Cs.T @ Cs)
    Lc, Lo = _psd_factor(P), _psd_factor(Q)
    U, s, Vt = np.linalg.svd(Lo.T @ Lc)
    hsv = np.array(s)
    positive = int(np.sum(s > s[0] * 1e-12)) if s.size and s[0] > 0 else 0
    keep = min(keep, positive)
    scale = 1.0 / np.sqrt(s[:keep])
    left = (U[:, :keep] * scale).T @ Lo.T
    right = Lc @ (Vt[:keep].T * scale)
    Ar, Br, Cr = left @ As @ right, left @ Bs, Cs @ right
    A_out = np.block([[Ar, np.zeros((keep, n_unstable))], [np.zeros((n_unstable, keep)), Au]])
    return (A_out, np.vstack([Br, Bu]), np.hstack([Cr, Cu]), np.array(D)), hsv
