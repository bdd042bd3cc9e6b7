"""Maciejowski's stacked prediction matrices (``Psi``, ``Upsilon``, ``Theta``, the disturbance term
``Omega``) and the loop matrix of the static-gain law on ``[x, u[k-1]]`` (the package docstring)."""

from __future__ import annotations

import numpy as np

from ...._types import FloatArray
from ....errors import InvalidValueError
from ....linalg import is_schur_stable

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


def reference_maps(slope: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``Lambda_1``, ``Lambda_2`` with ``T = Lambda_1 r[k+1] - Lambda_2 r[k]`` for the predicted samples.

    ``slope[i]`` is the extrapolation factor of sample ``i`` (``T_i = r[k+1] + slope_i (r[k+1] - r[k])``);
    the references ``[phi_ref, r_bar_ref]`` map onto the controlled outputs ``[p, phi, r_bar]``.
    """
    selector = np.zeros((3, 2))  # [phi_ref, r_bar_ref] -> [0, phi_ref, r_bar_ref]
    selector[1, 0] = selector[2, 1] = 1.0
    return np.kron((1.0 + slope)[:, None], selector), np.kron(slope[:, None], selector)


def static_gains(A: FloatArray, B: FloatArray, M1: FloatArray, N1: FloatArray, Psi: FloatArray,
                 Upsilon: FloatArray, Lambda_1: FloatArray, Lambda_2: FloatArray, S_w: FloatArray,
                 loop: str) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Collapse the first move into ``K_x, K_u, K_r1, K_r2`` and check the loop on ``(A, B)``.

    Returns the gains and the closed-loop eigenvalues. Raises :class:`InvalidValueError` (its message
    starts with ``loop``, e.g. ``"the MPC loop on the design model ... on [x, u[k-1]]"`` plus the
    horizons) when the loop is not Schur stable.
    """
    m = B.shape[1]
    K_x = M1 @ Psi
    K_u = np.eye(m) - M1 @ Upsilon - N1
    K_r1 = M1 @ Lambda_1
    K_r2 = M1 @ Lambda_2
    closed = _closed_loop(A, B, K_x, K_u)
    finite = bool(np.all(np.isfinite(closed)))
    eigenvalues = np.linalg.eigvals(closed) if finite else np.full(closed.shape[0], np.nan, dtype=complex)
    if not finite or not is_schur_stable(closed):
        radius = float(np.max(np.abs(eigenvalues))) if finite else float("nan")
        hint = "increase R (slower moves), lengthen horizon_prediction, or change the Q and S weights"
        if not np.any(S_w):
            hint = ("give S > 0 (without an input-level weight the cost cannot see a steady yaw-rate trim, which "
                    "leaves an eigenvalue at 1), or " + hint)
        raise InvalidValueError(loop.format(radius=radius) + f"; {hint}")
    return K_x, K_u, K_r1, K_r2, np.asarray(eigenvalues, dtype=complex)
