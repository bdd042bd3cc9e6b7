"""Maciejowski's stacked prediction matrices (``Psi``, ``Upsilon``, ``Theta``, the disturbance term
``Omega``) and the loop matrix of the static-gain law on ``[x, u[k-1]]`` (the package docstring)."""

from __future__ import annotations

import numpy as np

from ...._types import FloatArray

CONTROLLED_OUTPUTS = ("p", "phi", "r_bar")
"""Rows of ``C_z``."""


def prediction_matrices(A: FloatArray, B: FloatArray, C_z: FloatArray, horizon_prediction: int,
                        horizon_control: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Maciejowski's ``Psi``, ``Upsilon``, ``Theta`` for ``Z = [z[k+1]; ...; z[k+Hp]]``.

    Parameters
    ----------
    A, B
        ``(n, n)`` and ``(n, m)`` discrete model.
    C_z
        ``(nz, n)`` controlled outputs.
    horizon_prediction, horizon_control
        ``Hp >= Hu >= 1``.

    Returns
    -------
    Psi, Upsilon, Theta
        ``(nz Hp, n)``, ``(nz Hp, m)``, ``(nz Hp, m Hu)``.
    """
    n, m = B.shape
    nz = C_z.shape[0]
    Hp, Hu = horizon_prediction, horizon_control
    powers = [np.eye(n)]
    for _ in range(Hp):
        powers.append(A @ powers[-1])
    sums = [np.zeros((n, m))]  # sums[i] = E_i = sum_{l < i} A^l B
    for i in range(Hp):
        sums.append(sums[-1] + powers[i] @ B)
    Psi = np.vstack([C_z @ powers[i] for i in range(1, Hp + 1)])
    Upsilon = np.vstack([C_z @ sums[i] for i in range(1, Hp + 1)])
    Theta = np.zeros((nz * Hp, m * Hu))
    for i in range(1, Hp + 1):
        for j in range(min(i, Hu)):
            Theta[(i - 1) * nz : i * nz, j * m : (j + 1) * m] = C_z @ sums[i - j]
    return Psi, Upsilon, Theta


def _disturbance_prediction(A: FloatArray, G: FloatArray, C_z: FloatArray, horizon: int) -> FloatArray:
    """``Omega_i = C_z sum_(l<i) A^l G`` for ``i = 1..horizon`` (``d`` held: ``A_d = I``)."""
    rows, total, power = [], np.zeros_like(G), np.eye(A.shape[0])
    for _ in range(horizon):
        total = total + power @ G
        power = A @ power
        rows.append(C_z @ total)
    return np.vstack(rows)


def _closed_loop(A: FloatArray, B: FloatArray, K_x: FloatArray, K_u: FloatArray) -> FloatArray:
    return np.block([[A - B @ K_x, B @ K_u], [-K_x, K_u]])
