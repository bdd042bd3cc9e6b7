"""Steady-state linear Kalman filter (docs/theory/quadrotor-experiments.md, the LQG extension).

``Sigma = DARE(A^T, C^T, W, V)``, ``L = Sigma C^T (C Sigma C^T + V)^-1``; update
``x^_k = x^-_k + L (y_k - C x^-_k)``, predict ``x^-_(k+1) = A x^_k + B du_k`` with the input that was
applied (after saturation). Separation: the LQG spectrum is ``eig(A - B K) U eig(A - A L C)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray
from .._validation import as_matrix, readonly, weight_matrix
from ..linalg import solve_dare, spectral_radius


@dataclass(frozen=True, eq=False)
class SteadyKalman:
    """Steady-state gain ``L``, prior covariance ``Sigma``, posterior covariance and ``rho(A - A L C)``."""

    A: FloatArray
    C: FloatArray
    L: FloatArray
    Sigma: FloatArray
    posterior: FloatArray
    radius: float


def design_steady_kalman(A: ArrayLike, C: ArrayLike, W: ArrayLike, V: ArrayLike) -> SteadyKalman:
    """Design the steady-state filter for ``x+ = A x + B u + w``, ``y = C x + v`` (``W``, ``V`` covariances).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State transition matrix.
    C : array_like, shape (p, n)
        Measurement matrix.
    W : array_like, shape (n, n)
        Process-noise covariance (positive semidefinite).
    V : array_like, shape (p, p)
        Measurement-noise covariance (positive definite).

    Returns
    -------
    SteadyKalman
        The gain ``L`` (n, p), the prior and posterior covariances (n, n) and ``rho(A - A L C)``.

    Examples
    --------
    A scalar random walk measured directly, with unit noises: the prior variance is the golden ratio.

    >>> kf = design_steady_kalman([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(kf.Sigma[0, 0]), 6), round(float(kf.L[0, 0]), 6), round(kf.radius, 6)
    (1.618034, 0.618034, 0.381966)
    """
    A_m = as_matrix("A", A)
    n = A_m.shape[0]
    C_m = as_matrix("C", C, (None, n), f"(p, n) with n = {n} states")
    p = C_m.shape[0]
    W_m = weight_matrix("W", W, n, f"(n, n) = ({n}, {n})", definite=False)
    V_m = weight_matrix("V", V, p, f"(p, p) = ({p}, {p}) for {p} measurements", definite=True)
    Sigma = solve_dare(A_m.T, C_m.T, W_m, V_m, what="the Kalman filter DARE", R_name="V").P
    L = Sigma @ C_m.T @ np.linalg.inv(C_m @ Sigma @ C_m.T + V_m)
    posterior = (np.eye(n) - L @ C_m) @ Sigma
    return SteadyKalman(A=readonly(A_m), C=readonly(C_m), L=readonly(L), Sigma=readonly(Sigma),
                        posterior=readonly(0.5 * (posterior + posterior.T)),
                        radius=spectral_radius(A_m - A_m @ L @ C_m))


def kalman_update(kf: SteadyKalman, x_prior: FloatArray, y: FloatArray) -> FloatArray:
    """Measurement update ``x^ = x^- + L (y - C x^-)`` (broadcast over leading axes)."""
    return x_prior + (y - x_prior @ kf.C.T) @ kf.L.T


def kalman_predict(A: FloatArray, B: FloatArray, x_post: FloatArray, du_applied: FloatArray) -> FloatArray:
    """Time update ``x^-+ = A x^ + B du`` with the applied input."""
    return x_post @ A.T + du_applied @ B.T
