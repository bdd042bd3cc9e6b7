"""The tracking weights ``Q = C_bar^T Q1 C_bar + C_r^T Q2 C_r`` (thesis eq. 2.24, Theorem 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray
from .._validation import as_matrix, readonly, weight_matrix
from ..errors import InvalidValueError
from ..linalg import matrix_rank


@dataclass(frozen=True, eq=False)
class TrackingWeights:
    """Validated weights and the helper matrices ``H = C_r^T (C_r C_r^T)^-1``, ``C_bar = I - H C_r``."""

    C_r: FloatArray
    Q1: FloatArray
    Q2: FloatArray
    R: FloatArray
    H: FloatArray
    C_bar: FloatArray
    Q: FloatArray


def tracking_weights(C_r: ArrayLike, m: int, *, Q1: ArrayLike, Q2: ArrayLike, R: ArrayLike) -> TrackingWeights:
    """Validate ``Q1`` (n x n PSD), ``Q2`` (r x r PD) and ``R`` (m x m PD) and build ``Q`` (eq. 2.24).

    A 1-D weight is taken as the diagonal.
    """
    C = as_matrix("C_r", C_r)
    r, n = C.shape
    if matrix_rank(C) < r:
        raise InvalidValueError(
            f"C_r must have full row rank r = {r} (independent tracked outputs); its rank is {matrix_rank(C)}"
        )
    W1 = weight_matrix("Q1", Q1, n, f"(n, n) = ({n}, {n}) for {n} states", definite=False)
    W2 = weight_matrix("Q2", Q2, r, f"(r, r) = ({r}, {r}) for {r} tracked outputs", definite=True)
    WR = weight_matrix("R", R, m, f"(m, m) = ({m}, {m}) for {m} inputs", definite=True)
    H = C.T @ np.linalg.inv(C @ C.T)
    C_bar = np.eye(n) - H @ C
    Q = C_bar.T @ W1 @ C_bar + C.T @ W2 @ C
    Q = 0.5 * (Q + Q.T)
    return TrackingWeights(*(readonly(a) for a in (C, W1, W2, WR, H, C_bar, Q)))
