"""Finite-horizon LQ output tracker in the Lewis-Syrmos form (quadrotor paper eqs. 8-9).

See docs/theory/quadrotor-experiments.md (LQ tracking).

Cost ``J = 1/2 e_N^T Q_f e_N + 1/2 sum_(k<N) (e_k^T Q_y e_k + x_k^T Q_aux x_k + du_k^T R du_k)`` with
``e_k = C x_k - r_k``. Backward pass (offline, it needs every reference in advance)::

    P_N = C^T Q_f C,  s_N = C^T Q_f r_N,  c_N = 1/2 r_N^T Q_f r_N,  Q_x = C^T Q_y C + Q_aux
    L_k = (R + B^T P_(k+1) B)^-1,  K_k = L_k B^T P_(k+1) A,  ff_k = L_k B^T s_(k+1)
    P_k = Q_x + A^T P_(k+1) (A - B K_k),   s_k = (A - B K_k)^T s_(k+1) + C^T Q_y r_k
    c_k = c_(k+1) + 1/2 r_k^T Q_y r_k - 1/2 s_(k+1)^T B L_k B^T s_(k+1)
    du_k = -K_k x_k + ff_k,   J* = 1/2 x_0^T P_0 x_0 - s_0^T x_0 + c_0

This is the recursion of thesis eqs. 2.2-2.5 (:func:`uavtrack.design.finite_horizon_lq_tracker`) in
output form, with the terminal weight ``Q_f`` on the output error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray
from .._validation import as_matrix, readonly, weight_matrix
from ..errors import DimensionError, InvalidValueError
from ..models.linear import LinearSystem
from .finite_horizon import TimeVaryingLaw


@dataclass(frozen=True, eq=False)
class OutputTracker(TimeVaryingLaw):
    """Gains, forcing terms and cost-to-go constants of the output tracker for one reference.

    ``control(k, x)`` gives ``du_k = -K_k x + ff_k``.
    """

    system: LinearSystem
    reference: FloatArray
    P: FloatArray
    K: FloatArray
    s: FloatArray
    c: FloatArray
    feedforward: FloatArray

    def optimal_cost(self, x0: ArrayLike) -> float:
        """``J* = 1/2 x0^T P_0 x0 - s_0^T x0 + c_0``."""
        x = np.asarray(x0, dtype=float)
        return float(0.5 * x @ self.P[0] @ x - self.s[0] @ x + self.c[0])


def finite_horizon_output_tracker(system: LinearSystem, *, Q_y: ArrayLike, R: ArrayLike, Q_f: ArrayLike,
                                  reference: ArrayLike, Q_aux: ArrayLike | None = None) -> OutputTracker:
    """Design the preview output tracker (quadrotor paper eqs. 8-9; docs/theory/quadrotor-experiments.md).

    Parameters
    ----------
    system
        Discrete model; ``system.C`` is the tracked-output matrix ``C`` (``p x n``).
    Q_y, Q_f
        ``(p, p)`` PSD weights of the output error (stage and terminal).
    R
        ``(m, m)`` PD input weight.
    reference
        ``(N + 1, p)`` references ``r_0 .. r_N``.
    Q_aux
        Optional ``(n, n)`` PSD state weight (penalizes e.g. tilt); default zero.
    """
    if not isinstance(system, LinearSystem) or not system.is_discrete:
        raise InvalidValueError("system must be a discrete LinearSystem (dt set)")
    n, m, p = system.n, system.m, system.p
    W_y = weight_matrix("Q_y", Q_y, p, f"(p, p) = ({p}, {p}) for {p} tracked outputs", definite=False)
    W_f = weight_matrix("Q_f", Q_f, p, f"(p, p) = ({p}, {p}) for {p} tracked outputs", definite=False)
    W_u = weight_matrix("R", R, m, f"(m, m) = ({m}, {m}) for {m} inputs", definite=True)
    W_aux = np.zeros((n, n)) if Q_aux is None else weight_matrix("Q_aux", Q_aux, n, f"(n, n) = ({n}, {n})",
                                                                 definite=False)
    ref = as_matrix("reference", reference, (None, p), f"(N + 1, p) with p = {p} tracked outputs")
    if ref.shape[0] < 2:
        raise DimensionError(f"reference must hold at least 2 samples (N + 1 with N >= 1); got {ref.shape[0]}")
    A, B, C = system.A, system.B, system.C
    steps = ref.shape[0] - 1
    Q_x = C.T @ W_y @ C + W_aux
    P = np.empty((steps + 1, n, n))
    K = np.empty((steps, m, n))
    s = np.empty((steps + 1, n))
    c = np.empty(steps + 1)
    ff = np.empty((steps, m))
    P[steps] = C.T @ W_f @ C
    s[steps] = C.T @ W_f @ ref[steps]
    c[steps] = 0.5 * ref[steps] @ W_f @ ref[steps]
    for k in range(steps - 1, -1, -1):
        L = np.linalg.inv(W_u + B.T @ P[k + 1] @ B)
        K[k] = L @ B.T @ P[k + 1] @ A
        ff[k] = L @ B.T @ s[k + 1]
        P_k = Q_x + A.T @ P[k + 1] @ (A - B @ K[k])
        P[k] = 0.5 * (P_k + P_k.T)
        s[k] = (A - B @ K[k]).T @ s[k + 1] + C.T @ W_y @ ref[k]
        c[k] = c[k + 1] + 0.5 * ref[k] @ W_y @ ref[k] - 0.5 * s[k + 1] @ B @ L @ B.T @ s[k + 1]
    return OutputTracker(system=system, reference=readonly(ref), P=readonly(P), K=readonly(K), s=readonly(s),
                         c=readonly(c), feedforward=readonly(ff))
