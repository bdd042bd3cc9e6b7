"""The game (minimax) Riccati equation of the disturbance-attenuating tracker (thesis Chapter 3).

``P = Q + Phi^T P (I + B_bar R_bar^-1 B_bar^T P)^-1 Phi`` with ``B_bar = [B, B_d]`` and
``R_bar = blockdiag(R_u, -gamma^2 R_d)``. A solver's success alone proves nothing below the
critical gamma, so a solution is accepted only when it is *valid*: finite, symmetric, positive
semidefinite, with a small residual, the game condition ``gamma^2 R_d - B_d^T P B_d > 0`` and a
Schur-stable control-only loop ``Phi - B K_x2`` (docs/theory/minimax-tracker.md, gamma iteration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .._types import FloatArray
from ..conventions import (
    RICCATI_PSD_RTOL,
    RICCATI_REFINE_RESIDUAL,
    RICCATI_RESIDUAL_RTOL,
    RICCATI_SYMMETRY_RTOL,
    SCHUR_MARGIN,
)
from .riccati import dare_residual, input_weight_problem, refine_dare
from .structure import spectral_radius

GAME_RESIDUAL_RTOL = RICCATI_RESIDUAL_RTOL
"""Largest relative residual (:func:`game_dare_residual`) of an accepted game-DARE solution
(:data:`uavtrack.conventions.RICCATI_RESIDUAL_RTOL`, 1e-8, as for the DARE)."""

GAME_REFINE_RESIDUAL = RICCATI_REFINE_RESIDUAL
"""Above this relative residual the solver's ``P`` gets Newton refinement steps
(:data:`uavtrack.conventions.RICCATI_REFINE_RESIDUAL`, 1e-12, as for the DARE)."""


@dataclass(frozen=True)
class GameDareSolution:
    """A valid solution: ``P``, the control gain ``K_x2`` and the game-condition margin."""

    P: FloatArray
    K_x2: FloatArray
    residual: float
    game_margin: float
    """Smallest eigenvalue of ``gamma^2 R_d - B_d^T P B_d`` (positive for a valid solution)."""
    control_only_radius: float
    newton_steps: int = 0
    """Newton refinement steps applied to the solver's ``P``."""


def game_dare_residual(Phi: FloatArray, B_bar: FloatArray, Q: FloatArray, R_bar: FloatArray, P: FloatArray) -> float:
    """Relative residual of ``P = Q + Phi^T P (I + B_bar R_bar^-1 B_bar^T P)^-1 Phi``.

    Computed in the equivalent form ``Q + Phi^T P Phi - Phi^T P B_bar (R_bar + B_bar^T P B_bar)^-1 B_bar^T P Phi - P``
    (no ``R_bar^-1``, so a small ``R_u`` does not spoil it) and divided by the sum of the norms of
    these four terms (:func:`uavtrack.linalg.dare_residual`), so that rescaled states read the same.
    """
    return dare_residual(Phi, B_bar, Q, R_bar, P)


def solve_game_dare(Phi: FloatArray, B: FloatArray, B_d: FloatArray, Q: FloatArray, R_u: FloatArray,
                    R_d: FloatArray, gamma: float) -> tuple[GameDareSolution | None, str]:
    """Solve the game DARE at ``gamma``; ``(solution, "")`` when valid, ``(None, reason)`` otherwise.

    Where the solver's relative residual is above :data:`GAME_REFINE_RESIDUAL`, Newton steps
    (:func:`uavtrack.linalg.riccati.refine_dare`, with the indefinite ``R_bar``) refine it first.
    """
    m, k = B.shape[1], B_d.shape[1]
    B_bar = np.hstack([B, B_d])
    R_bar = np.block([[R_u, np.zeros((m, k))], [np.zeros((k, m)), -gamma**2 * R_d]])
    try:
        P = scipy.linalg.solve_discrete_are(Phi, B_bar, Q, R_bar)
    except (np.linalg.LinAlgError, ValueError) as exc:
        return None, f"no solution ({exc})"
    if not np.all(np.isfinite(P)):
        return None, "non-finite solution"
    scale = max(1.0, float(np.linalg.norm(P)))
    if np.linalg.norm(P - P.T) > RICCATI_SYMMETRY_RTOL * scale:
        return None, "P not symmetric"
    P = 0.5 * (P + P.T)
    if np.linalg.eigvalsh(P)[0] < -RICCATI_PSD_RTOL * scale:
        return None, "P not positive semidefinite"
    steps = 0
    try:
        residual = game_dare_residual(Phi, B_bar, Q, R_bar, P)
        if residual > GAME_REFINE_RESIDUAL:
            P, steps = refine_dare(Phi, B_bar, Q, R_bar, P, target=GAME_REFINE_RESIDUAL)
            residual = game_dare_residual(Phi, B_bar, Q, R_bar, P)
    except np.linalg.LinAlgError as exc:
        return None, f"R_bar + B_bar^T P B_bar is singular ({exc})"
    if steps and np.linalg.eigvalsh(P)[0] < -RICCATI_PSD_RTOL * max(1.0, float(np.linalg.norm(P))):
        return None, "refined P not positive semidefinite"
    if residual > GAME_RESIDUAL_RTOL:
        return None, f"residual {residual:.3g}"
    margin = float(np.linalg.eigvalsh(gamma**2 * R_d - B_d.T @ P @ B_d)[0])
    if margin <= 0.0:
        return None, f"game condition gamma^2 R_d - B_d^T P B_d > 0 violated ({margin:.3g})"
    weight_problem = input_weight_problem(B, R_u, P, "R")
    if weight_problem:
        return None, weight_problem
    gain = np.linalg.solve(R_bar + B_bar.T @ P @ B_bar, B_bar.T @ P @ Phi)[:m]
    radius = spectral_radius(Phi - B @ gain)
    if radius >= 1.0 - SCHUR_MARGIN:
        return None, f"control-only loop Phi - B K_x2 not Schur stable (radius {radius:.6g})"
    return GameDareSolution(P=P, K_x2=gain, residual=residual, game_margin=margin, control_only_radius=radius,
                            newton_steps=steps), ""
