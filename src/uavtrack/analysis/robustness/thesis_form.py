"""The thesis' own robustness measures of the LQ tracker: PI_design and the steady-state gains (thesis eqs. 5.2-5.5).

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
from ...models.ultrastick import SAMPLE_TIME
from ...sim.robust.corner_plants import DEFAULT_LAYOUT, CornerLayout

__all__ = ["design_models", "minimax_thesis_form", "thesis_form_gains"]

_N = 8
_WASHOUT = 7  # the washout state of the design model (after the airframe and the two Padé pairs)


def design_models(values: Mapping[str, FloatArray], dt: float = SAMPLE_TIME,
                  with_disturbance: bool = False, layout: CornerLayout = DEFAULT_LAYOUT) -> tuple[FloatArray, ...]:
    """ZOH design models ``A_i (N, 8, 8)``, ``B_i (N, 8, 2)`` (and ``G_i (N, 8, 2)``) of the corners, states as
    :func:`uavtrack.models.ultrastick.design_model`: ``[p, r, φ, δa_z1, δa_z2, δr_z1, δr_z2, r_washout]``.

    ``G_i`` maps ``[d_L, d_N]`` through the corner's inertias when ``Ix, Ixz, Iz`` are given, else the layout's
    disturbance block. The airframe states, the derivatives set, the washout corner and that block come from
    ``layout`` (default the Ultrastick 25e's, :data:`~uavtrack.sim.robust.corner_plants.DEFAULT_LAYOUT`).
    """
    first = layout.derivatives[0] if layout.derivatives else "T_d"
    n = np.size(values[first])
    A = np.zeros((n, _N, _N))
    B = np.zeros((n, _N, 2))
    ip, ir, iphi = layout.p, layout.r, layout.phi
    for name in layout.derivatives:
        if name[1:] in ("p", "r"):
            row, column = layout.position(name)
            A[:, row, column] = values[name]
    A[:, iphi, ip] = 1.0
    delay = np.asarray(values["T_d"], dtype=float)
    gain = 12.0 / delay**2
    zero = np.zeros(n)
    control = ((values.get("Lda", zero), values.get("Nda", zero)), (values.get("Ldr", zero), values.get("Ndr", zero)))
    for i, z1 in enumerate((3, 5)):
        # Padé 1 - T s / den(s): z1' = z2, z2' = g (u - z1) - g T/2 z2, output u - T z2
        A[:, z1, z1 + 1] = 1.0
        A[:, z1 + 1, z1] = -gain
        A[:, z1 + 1, z1 + 1] = -gain * delay / 2.0
        B[:, z1 + 1, i] = gain
        roll, yaw = control[i]
        A[:, ip, z1 + 1] = -np.asarray(roll) * delay
        A[:, ir, z1 + 1] = -np.asarray(yaw) * delay
        B[:, ip, i] = roll
        B[:, ir, i] = yaw
    A[:, _WASHOUT, ir] = 1.0  # washout x_F' = -a x_F + r
    A[:, _WASHOUT, _WASHOUT] = -layout.washout_corner
    G = np.zeros((n, _N, 2))
    if {"Ix", "Ixz", "Iz"} <= set(values):
        Ix, Ixz, Iz = (np.asarray(values[k], dtype=float) for k in ("Ix", "Ixz", "Iz"))
        det = Ix * Iz - Ixz * Ixz
        G[:, ip, 0], G[:, ip, 1], G[:, ir, 0], G[:, ir, 1] = Iz / det, Ixz / det, Ixz / det, Ix / det
    else:
        G[:, ip, :], G[:, ir, :] = layout.disturbance()
    block = np.zeros((n, _N + 4, _N + 4))
    block[:, :_N, :_N] = A
    block[:, :_N, _N:_N + 2] = B
    block[:, :_N, _N + 2:] = G
    discrete = expm(block * dt)
    if with_disturbance:
        return discrete[:, :_N, :_N], discrete[:, :_N, _N:_N + 2], discrete[:, :_N, _N + 2:]
    return discrete[:, :_N, :_N], discrete[:, :_N, _N:_N + 2]


def _tracked_outputs(layout: CornerLayout) -> FloatArray:
    """``C_r`` of the design model: ``[phi, r_bar]`` with ``r_bar = r - a x_F`` (the washed-out yaw rate)."""
    C_r = np.zeros((2, _N))
    C_r[0, layout.phi] = 1.0
    C_r[1, layout.r], C_r[1, _WASHOUT] = 1.0, -layout.washout_corner
    return C_r


def thesis_form_gains(values: Mapping[str, FloatArray], K_x: FloatArray, K_r: FloatArray,
                      dt: float = SAMPLE_TIME, layout: CornerLayout = DEFAULT_LAYOUT) -> dict[str, FloatArray]:
    """``rho_design (N,)``, ``Gr (N, 2, 2)``, ``sigma_Ge (N,)`` and ``sigma_Ge_states (N,)`` (the p, r, φ columns).

    Gains are NaN where ``Φ1i`` is not stable; ``layout`` as in :func:`design_models`.
    """
    A, B = design_models(values, dt, layout=layout)
    Phi = A - np.einsum("nij,jk->nik", B, K_x)
    rho = np.abs(np.linalg.eigvals(Phi)).max(axis=-1)
    n = rho.size
    C_r = _tracked_outputs(layout)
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


def _sigma_max(matrices: FloatArray) -> FloatArray:
    return np.linalg.svd(matrices, compute_uv=False)[:, 0]


def minimax_thesis_form(values: Mapping[str, FloatArray], A: FloatArray, B: FloatArray, G: FloatArray,
                        K_x: FloatArray, K_r: FloatArray, K_d: FloatArray, dt: float = SAMPLE_TIME,
                        layout: CornerLayout = DEFAULT_LAYOUT) -> dict[str, FloatArray]:
    """The minimax tracker's thesis form (eqs. 5.3-5.5) with a perfect-measurement UDE, per corner.

    ``A, B, G`` are the nominal design model; ``M = (C G)⁻¹`` with ``C`` selecting ``p, r``. The loop state is
    ``[x, d̂]`` with ``A_a = [[Φ1i, B_i K_d], [M C (Φ1i − Φ1), M C (B_i − B) K_d]]``. Returns ``rho_design``,
    ``Gr = C_r G^r_x`` and ``Gd = G^d_d`` (N, 2, 2), and the σ_max of ``C_r G^e_x`` (all and p, r, φ columns),
    ``G^e_d``, ``C_r G^d_x`` and ``G^r_d``; NaN where ``A_a`` is not stable. ``layout`` as in :func:`design_models`.
    """
    A_i, B_i, G_i = design_models(values, dt, with_disturbance=True, layout=layout)
    n = A_i.shape[0]
    C = np.zeros((2, _N))
    C[0, layout.p], C[1, layout.r] = 1.0, 1.0
    MC = np.linalg.solve(C @ G, C)
    C_r = _tracked_outputs(layout)
    Phi_i = A_i - np.einsum("nij,jk->nik", B_i, K_x)
    Phi = A - B @ K_x
    dB = B_i - B
    A_a = np.zeros((n, _N + 2, _N + 2))
    A_a[:, :_N, :_N] = Phi_i
    A_a[:, :_N, _N:] = np.einsum("nij,jk->nik", B_i, K_d)
    A_a[:, _N:, :_N] = np.einsum("ij,njk->nik", MC, Phi_i - Phi)
    A_a[:, _N:, _N:] = np.einsum("ij,njk,kl->nil", MC, dB, K_d)
    rho = np.abs(np.linalg.eigvals(A_a)).max(axis=-1)
    nan2 = np.full((n, 2, 2), np.nan)
    out = {"rho_design": rho, "Gr": nan2.copy(), "Gd": nan2.copy()}
    for key in ("sigma_Ge", "sigma_Ge_states", "sigma_Ged", "sigma_Gdx", "sigma_Grd"):
        out[key] = np.full(n, np.nan)
    stable = np.flatnonzero(rho < 1.0)
    if stable.size:
        Bs, dBs, Gs = B_i[stable], dB[stable], G_i[stable]
        rhs = np.concatenate([
            np.concatenate([np.einsum("nij,jk->nik", Bs, K_x), np.einsum("ij,njk,kl->nil", MC, dBs, K_x)], axis=1),
            np.concatenate([np.einsum("nij,jk->nik", Bs, K_r), np.einsum("ij,njk,kl->nil", MC, dBs, K_r)], axis=1),
            np.concatenate([Gs, np.einsum("ij,njk->nik", MC, Gs)], axis=1),
        ], axis=2)
        solved = np.linalg.solve(np.eye(_N + 2) - A_a[stable], rhs)
        e_x, e_d = -solved[:, :_N, :_N], -solved[:, _N:, :_N]
        r_x, r_d = solved[:, :_N, _N:_N + 2], solved[:, _N:, _N:_N + 2]
        d_x, d_d = solved[:, :_N, _N + 2:], solved[:, _N:, _N + 2:]
        Ge_x = np.einsum("ij,njk->nik", C_r, e_x)
        out["Gr"][stable] = np.einsum("ij,njk->nik", C_r, r_x)
        out["Gd"][stable] = d_d
        out["sigma_Ge"][stable] = _sigma_max(Ge_x)
        out["sigma_Ge_states"][stable] = _sigma_max(Ge_x[:, :, :3])
        out["sigma_Ged"][stable] = _sigma_max(e_d)
        out["sigma_Gdx"][stable] = _sigma_max(np.einsum("ij,njk->nik", C_r, d_x))
        out["sigma_Grd"][stable] = _sigma_max(r_d)
    return out
