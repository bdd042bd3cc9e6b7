"""The covariance algebra of the attitude EKF: prediction, gated updates, hygiene (thesis eqs. 4.8-4.15).

See docs/theory/attitude-filters.md (prediction, gating and NIS, covariance hygiene, the MEKF variant).

These are the pieces every update of the filter step shares, written in the NumPy subset numba compiles;
:func:`build_updates` makes the NumPy and the compiled versions from the same source. ``x`` is the
``(7,)`` estimate ``(q, b)`` and ``P`` its covariance (``(7, 7)`` additive, ``(6, 6)`` MEKF), both updated in
place.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np

from .flags import StatusFlag
from .kernels import build_kernels

__all__ = ["INNOVATION_COLUMNS", "N_INNOVATION_COLUMNS", "build_updates"]

INNOVATION_COLUMNS = (
    "t_s", "sensor", "mode", "submode", "dof", "nu_0", "nu_1", "nu_2", "s_0", "s_1", "s_2",
    "nis", "test_ratio", "accepted", "recovery",
)
"""Columns of the innovation log (docs/theory/attitude-filters.md, gating and NIS): one row per update attempt."""

N_INNOVATION_COLUMNS = len(INNOVATION_COLUMNS)

F_RECOVERY = int(StatusFlag.RECOVERY)

_EYE4 = np.eye(4)
_EYE6 = np.eye(6)
_EYE7 = np.eye(7)


def build_updates(jit: Callable[[Callable[..., Any]], Callable[..., Any]]) -> SimpleNamespace:
    """Build the shared update algebra with ``jit`` (identity or ``numba.njit``), on the kernels built alike."""
    kernels = build_kernels(jit)
    heun_step = kernels.heun_step
    inverse_small = kernels.inverse_small
    rotation_ned_to_body = kernels.rotation_ned_to_body
    quaternion_product = kernels.quaternion_product
    quaternion_conjugate = kernels.quaternion_conjugate
    xi_matrix = kernels.xi_matrix

    @jit
    def log_innovation(
        innov: np.ndarray, row: int, t: float, sensor: int, mode: int, submode: int, nu: np.ndarray,
        S: np.ndarray, nis: float, ratio: float, accepted: bool, recovery: bool,
    ) -> int:
        """Write one row of the innovation log; returns the next free row."""
        m = nu.shape[0]
        innov[row, 0] = t
        innov[row, 1] = sensor
        innov[row, 2] = mode
        innov[row, 3] = submode
        innov[row, 4] = 2.0 if m == 3 else 1.0
        for j in range(3):
            innov[row, 5 + j] = nu[j] if j < m else np.nan
            innov[row, 8 + j] = S[j, j] if j < m else np.nan
        innov[row, 11] = nis
        innov[row, 12] = ratio
        innov[row, 13] = 1.0 if accepted else 0.0
        innov[row, 14] = 1.0 if recovery else 0.0
        return row + 1

    @jit
    def after_attempt(accepted: bool, recovery: bool, rejected_since: float, t: float, rejected_flag: int
                      ) -> tuple[int, float]:
        """Flags of an update attempt and the new start of its continuous rejection (lockout recovery)."""
        flags = 0
        since = np.nan
        if not accepted:
            flags |= rejected_flag
            since = t if math.isnan(rejected_since) else rejected_since
        if recovery:
            flags |= F_RECOVERY
            since = np.nan
        return flags, since

    @jit
    def inflate_attitude(P: np.ndarray, q: np.ndarray, sigma: float) -> None:
        """Add ``sigma²`` per attitude axis mapped through ``½Ξ(q)`` (lockout recovery, initial covariance)."""
        half_xi = 0.5 * xi_matrix(q)
        P[:4, :4] += (sigma * sigma) * (half_xi @ half_xi.T)

    @jit
    def normalize_and_project(x: np.ndarray, P: np.ndarray) -> None:
        """Normalize q and project the quaternion block, ``P ← J P Jᵀ``, ``J = (I − q̂q̂ᵀ)/|q|`` (covariance hygiene)."""
        q = x[:4].copy()
        norm = math.sqrt(q @ q)
        q /= norm
        x[:4] = q
        J = (_EYE4 - q.reshape(4, 1) * q.reshape(1, 4)) / norm
        P[:4, :] = J @ P[:4, :]
        P[:, :4] = np.ascontiguousarray(P[:, :4]) @ J

    @jit
    def covariance_hygiene(P: np.ndarray, q: np.ndarray, fixed_yaw_bias: bool) -> None:
        """Floor the tangent eigenvalues at 1e-12 when ``P + blockdiag(q̂q̂ᵀ, ·)`` is not definite (hygiene)."""
        completed = P.copy()
        completed[:4, :4] += np.outer(q, q)
        if fixed_yaw_bias:
            completed[6, 6] += 1.0
        values, vectors = np.linalg.eigh(completed)
        if values.min() > 1e-12:
            return
        values = np.maximum(values, 1e-12)
        repaired = (vectors * values) @ vectors.T
        repaired[:4, :4] -= np.outer(q, q)
        if fixed_yaw_bias:
            repaired[6, :] = 0.0
            repaired[:, 6] = 0.0
        P[:, :] = 0.5 * (repaired + repaired.T)

    @jit
    def innovation_test(
        H: np.ndarray, PHt: np.ndarray, nu: np.ndarray, R: np.ndarray, gate: float, force: bool,
    ) -> tuple[Any, Any, float, float, bool]:
        """``S = H P Hᵀ + R``, its inverse, the NIS and the gate test; ``force`` accepts any finite ratio."""
        S = H @ PHt + R
        S_inv = inverse_small(S)
        nis = nu @ S_inv @ nu
        ratio = nis / gate
        accept = math.isfinite(ratio) and (ratio <= 1.0 or force)
        return S, S_inv, nis, ratio, accept

    @jit
    def gated_update(
        x: np.ndarray, P: np.ndarray, H4: np.ndarray, nu: np.ndarray, R: np.ndarray, gate: float, force: bool,
    ) -> tuple[bool, float, float, Any]:
        """Gated Joseph-form update of the additive state with a measurement of q only (thesis eq. 4.15).

        Returns ``(accepted, nis, test_ratio, S)``. With ``force`` the sample is applied whatever its
        test ratio (lockout recovery).
        """
        PHt = np.ascontiguousarray(P[:, :4]) @ np.ascontiguousarray(H4.T)
        S, S_inv, nis, ratio, accept = innovation_test(H4, np.ascontiguousarray(PHt[:4, :]), nu, R, gate, force)
        if not accept:
            return False, nis, ratio, S
        K = PHt @ S_inv
        x += K @ nu
        A = _EYE7.copy()
        A[:, :4] -= K @ H4
        P[:, :] = A @ P @ np.ascontiguousarray(A.T) + K @ R @ np.ascontiguousarray(K.T)
        normalize_and_project(x, P)
        P[:, :] = 0.5 * (P + P.T)
        return True, nis, ratio, S

    @jit
    def gated_update_mekf(
        x: np.ndarray, P: np.ndarray, H4: np.ndarray, nu: np.ndarray, R: np.ndarray, gate: float, force: bool,
    ) -> tuple[bool, float, float, Any]:
        """Gated Joseph-form update of the MEKF error state ``(δθ, δb)`` (MEKF variant), then the reset.

        ``H_θ = H_q · ½Ξ(q̂)``; after the update ``q̂ ← normalize(q̂ ⊗ (1, ½δθ))`` and ``b ← b + δb``.
        """
        H = np.zeros((H4.shape[0], 6))
        H[:, :3] = H4 @ (0.5 * xi_matrix(x[:4]))
        PHt = P @ np.ascontiguousarray(H.T)
        S, S_inv, nis, ratio, accept = innovation_test(H, PHt, nu, R, gate, force)
        if not accept:
            return False, nis, ratio, S
        K = PHt @ S_inv
        dx = K @ nu
        A = _EYE6 - K @ H
        P[:, :] = A @ P @ np.ascontiguousarray(A.T) + K @ R @ np.ascontiguousarray(K.T)
        P[:, :] = 0.5 * (P + P.T)
        half = np.empty(4)
        half[0] = 1.0
        half[1], half[2], half[3] = 0.5 * dx[0], 0.5 * dx[1], 0.5 * dx[2]
        q = quaternion_product(x[:4], half)
        x[:4] = q / math.sqrt(q @ q)
        x[4:] += dx[3:]
        return True, nis, ratio, S

    @jit
    def update(
        x: np.ndarray, P: np.ndarray, H4: np.ndarray, nu: np.ndarray, R: np.ndarray, gate: float, force: bool,
        mekf: bool,
    ) -> tuple[bool, float, float, Any]:
        """The gated update of the variant in use."""
        if mekf:
            return gated_update_mekf(x, P, H4, nu, R, gate, force)
        return gated_update(x, P, H4, nu, R, gate, force)

    @jit
    def inflate(P: np.ndarray, q: np.ndarray, sigma: float, mekf: bool) -> None:
        """Add ``sigma²`` per attitude axis (lockout recovery, P0)."""
        if mekf:
            for j in range(3):
                P[j, j] += sigma * sigma
        else:
            inflate_attitude(P, q, sigma)

    @jit
    def mekf_transition(q: np.ndarray, w_k: np.ndarray, w_k1: np.ndarray, dt: float) -> tuple[Any, Any, Any]:
        """MEKF transition of the error state ``(δθ, δb)`` over one Heun step (MEKF variant).

        Returns the normalized ``q̂_{k+1}``, ``F = [[R(Δq)ᵀ, G_θ], [0, I]]`` with ``Δq = q̂_k* ⊗ q̂_{k+1}`` and the
        exact ``G_θ = 2 Ξ(q̂_{k+1})ᵀ G_k / |q_{k+1}|``.
        """
        q1, _, G = heun_step(q, w_k, w_k1, dt)
        norm = math.sqrt(q1 @ q1)
        q_next = q1 / norm
        delta = quaternion_product(quaternion_conjugate(q), q_next)
        F = _EYE6.copy()
        F[:3, :3] = rotation_ned_to_body(delta)
        G_theta = 2.0 * (np.ascontiguousarray(xi_matrix(q_next).T) @ G) / norm
        F[:3, 3:] = G_theta
        return q_next, F, G_theta

    @jit
    def predict(
        x: np.ndarray, P: np.ndarray, w0: np.ndarray, w1: np.ndarray, dt: float, sigma_g: float, rw: float,
        estimate_yaw_bias: bool, mekf: bool,
    ) -> None:
        """Heun step of q̂ and the covariance prediction of either variant (thesis eq. 4.11)."""
        q_prev = x[:4].copy()
        b = x[4:7]
        if mekf:
            q_next, F, G_theta = mekf_transition(q_prev, w0 - b, w1 - b, dt)
            P[:, :] = F @ P @ np.ascontiguousarray(F.T)
            P[:3, :3] += (sigma_g * sigma_g) * (G_theta @ np.ascontiguousarray(G_theta.T))
            P[3, 3] += rw
            P[4, 4] += rw
            if estimate_yaw_bias:
                P[5, 5] += rw
            P[:, :] = 0.5 * (P + P.T)
            x[:4] = q_next
            return
        q1, Phi, G = heun_step(q_prev, w0 - b, w1 - b, dt)
        F = _EYE7.copy()
        F[:4, :4] = Phi
        F[:4, 4:] = G
        P[:, :] = F @ P @ np.ascontiguousarray(F.T)
        P[:4, :4] += (sigma_g * sigma_g) * (G @ np.ascontiguousarray(G.T))
        P[4, 4] += rw
        P[5, 5] += rw
        if estimate_yaw_bias:
            P[6, 6] += rw
        x[:4] = q1
        normalize_and_project(x, P)
        P[:, :] = 0.5 * (P + P.T)

    @jit
    def hygiene(P: np.ndarray, q: np.ndarray, fixed_yaw_bias: bool, mekf: bool) -> None:
        """Eigenvalue floor of the covariance of either variant (covariance hygiene)."""
        if not mekf:
            covariance_hygiene(P, q, fixed_yaw_bias)
            return
        completed = P.copy()
        if fixed_yaw_bias:
            completed[5, 5] += 1.0
        values, vectors = np.linalg.eigh(completed)
        if values.min() > 1e-12:
            return
        repaired = (vectors * np.maximum(values, 1e-12)) @ vectors.T
        if fixed_yaw_bias:
            repaired[5, :] = 0.0
            repaired[:, 5] = 0.0
        P[:, :] = 0.5 * (repaired + repaired.T)

    @jit
    def store_covariance(out: np.ndarray, P: np.ndarray, mekf: bool) -> None:
        """Keep the attitude block (4×4 additive, 3×3 MEKF, flattened) and the bias variances of one step.

        The σ in body axes are formed from these after the loop, vectorized (:func:`covariance_sigmas`).
        """
        if mekf:
            out[:9] = P[:3, :3].ravel()
            out[16], out[17], out[18] = P[3, 3], P[4, 4], P[5, 5]
        else:
            out[:16] = P[:4, :4].ravel()
            out[16], out[17], out[18] = P[4, 4], P[5, 5], P[6, 6]

    @jit
    def quaternion_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``R_nb(q) v`` (body to NED)."""
        return rotation_ned_to_body(q).T @ v

    return SimpleNamespace(
        log_innovation=log_innovation,
        after_attempt=after_attempt,
        inflate_attitude=inflate_attitude,
        normalize_and_project=normalize_and_project,
        covariance_hygiene=covariance_hygiene,
        innovation_test=innovation_test,
        gated_update=gated_update,
        gated_update_mekf=gated_update_mekf,
        update=update,
        inflate=inflate,
        mekf_transition=mekf_transition,
        predict=predict,
        hygiene=hygiene,
        store_covariance=store_covariance,
        quaternion_rotate=quaternion_rotate,
        kernels=kernels,
    )
