"""The thesis' own robustness measures of the LQ tracker: PI_design and the steady-state gains (spec §2.2-§2.3).

Per corner, the 8-state design model of thesis eq. (1.7) is rebuilt with the corner's derivatives and delay
(``A_i, B_i``: airframe, 2nd-order Padé of ``T_d,i`` in the package's fixed realisation, washout of r), for all
corners at once, and closed with the nominal gain: ``Φ1i = A_i − B_i K_x``. Then (eq. 5.2)

    Gr = C_r (I − Φ1i)⁻¹ B_i K̄_r,    Ge = −C_r (I − Φ1i)⁻¹ B_i K_x,    K̄_r = K_r (the constant-reference gain)

with ideal values Gr = diag(1, 0) (r̄ is washed out) and Ge = 0. ``PI_design`` counts the corners with
ρ(Φ1i) ≥ 1 (the thesis' stability measure; it varies only what the design model contains).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.linalg import expm

from ..._types import FloatArray
from ...models.ultrastick import SAMPLE_TIME, WASHOUT_CORNER

__all__ = ["design_models", "thesis_form_gains"]

_N = 8


def design_models(values: Mapping[str, FloatArray], dt: float = SAMPLE_TIME) -> tuple[FloatArray, FloatArray]:
    """ZOH design models ``A_i (N, 8, 8)``, ``B_i (N, 8, 2)`` of the corners, states as
    :func:`uavtrack.models.ultrastick.design_model`: ``[p, r, φ, δa_z1, δa_z2, δr_z1, δr_z2, r_washout]``."""
    n = np.size(values["Lp"])
    A = np.zeros((n, _N, _N))
    B = np.zeros((n, _N, 2))
    A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1] = values["Lp"], values["Lr"], values["Np"], values["Nr"]
    A[:, 2, 0] = 1.0
    delay = np.asarray(values["T_d"], dtype=float)
    gain = 12.0 / delay**2
    control = ((values["Lda"], values["Nda"]), (values["Ldr"], values["Ndr"]))
    for i, z1 in enumerate((3, 5)):
        # Padé 1 - T s / den(s): z1' = z2, z2' = g (u - z1) - g T/2 z2, output u - T z2
        A[:, z1, z1 + 1] = 1.0
        A[:, z1 + 1, z1] = -gain
        A[:, z1 + 1, z1 + 1] = -gain * delay / 2.0
        B[:, z1 + 1, i] = gain
        roll, yaw = control[i]
        A[:, 0, z1 + 1] = -np.asarray(roll) * delay
        A[:, 1, z1 + 1] = -np.asarray(yaw) * delay
        B[:, 0, i] = roll
        B[:, 1, i] = yaw
    A[:, 7, 1] = 1.0  # washout x_F' = -a x_F + r
    A[:, 7, 7] = -WASHOUT_CORNER
    block = np.zeros((n, _N + 2, _N + 2))
    block[:, :_N, :_N] = A
    block[:, :_N, _N:] = B
    discrete = expm(block * dt)
    return discrete[:, :_N, :_N], discrete[:, :_N, _N:]


def thesis_form_gains(values: Mapping[str, FloatArray], K_x: FloatArray, K_r: FloatArray,
                      dt: float = SAMPLE_TIME) -> dict[str, FloatArray]:
    """``rho_design (N,)``, ``Gr (N, 2, 2)``, ``sigma_Ge (N,)`` and ``sigma_Ge_states (N,)`` (the p, r, φ columns).

    Gains are NaN where ``Φ1i`` is not stable.
    """
    A, B = design_models(values, dt)
    Phi = A - np.einsum("nij,jk->nik", B, K_x)
    rho = np.abs(np.linalg.eigvals(Phi)).max(axis=-1)
    n = rho.size
    C_r = np.zeros((2, _N))
    C_r[0, 2] = 1.0
    C_r[1, 1], C_r[1, 7] = 1.0, -WASHOUT_CORNER
    out = {"rho_design": rho, "Gr": np.full((n, 2, 2), np.nan), "sigma_Ge": np.full(n, np.nan),
           "sigma_Ge_states": np.full(n, np.nan)}
    stable = np.flatnonzero(rho < 1.0)
    if stable.size:
        solved = np.linalg.solve(np.eye(_N) - Phi[stable], B[stable])  # (I - Φ1i)⁻¹ B_i
        response = np.einsum("ij,njk->nik", C_r, solved)
        out["Gr"][stable] = np.einsum("nij,jk->nik", response, K_r)
        Ge = -np.einsum("nij,jk->nik", response, K_x)
        out["sigma_Ge"][stable] = np.linalg.svd(Ge, compute_uv=False)[:, 0]
        out["sigma_Ge_states"][stable] = np.linalg.svd(Ge[:, :, :3], compute_uv=False)[:, 0]
    return out
