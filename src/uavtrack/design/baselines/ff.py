"""FF (state feedback with feedforward) and integral FF (thesis Section 2.5; docs/theory/baseline-controllers.md).

Franklin-Powell-Workman reference input: on the pre-stabilized ``Phi = A - B K_x1`` solve
``[[Phi - I, b_a], [c_phi, 0]] [N_x; N_u] = [0; 1]`` for the steady state ``x = N_x phi_ref``,
``delta_a = N_u phi_ref`` (the roll angle tracked with the aileron only, as the thesis did: with
``r_bar`` behind the washout the two-output block matrix is singular), then

- FF: ``u~ = -(K_x1 + K_x2) x + (K_x2 N_x + [N_u, 0]) phi_ref``;
- integral FF: ``u~ = -(K_x1 + K_x2) x + K_x2 N_x phi_ref - K_I x_I`` with
  ``x_I[k+1] = x_I[k] + dt (phi - phi_ref)``; the integral replaces ``N_u``.

``K_x2`` (and ``K_I``) by pole placement with real poles on ``(Phi, B)`` (augmented by the
integrator for the integral design).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..._types import FloatArray
from ...models.linear import LinearSystem
from ..prestabilize import PolePlacement, Prestabilization, prestabilizing_gain
from .state_feedback import (
    TRACKED_ROLL,
    StateFeedbackDesign,
    finish,
    require_discrete,
    roll_integrator_augmented,
)

AILERON = 0
"""Index of the aileron among the inputs."""


def reference_gains(Phi: FloatArray, system: LinearSystem) -> tuple[FloatArray, float]:
    """``(N_x, N_u)`` of the roll-angle / aileron block (Franklin-Powell-Workman)."""
    n = system.n
    block = np.zeros((n + 1, n + 1))
    block[:n, :n] = Phi - np.eye(n)
    block[:n, n] = system.B[:, AILERON]
    block[n, :n] = system.C[TRACKED_ROLL]
    rhs = np.zeros(n + 1)
    rhs[n] = 1.0
    solution = np.linalg.solve(block, rhs)
    return solution[:n], float(solution[n])


def _reference_matrix(system: LinearSystem, column: FloatArray) -> FloatArray:
    K_ref = np.zeros((system.m, system.p))
    K_ref[:, TRACKED_ROLL] = column
    return K_ref


def design_ff(system: LinearSystem, *, prestabilize: Prestabilization, poles: Sequence[float]) -> StateFeedbackDesign:
    """Design the FF baseline (thesis Section 2.5; docs/theory/baseline-controllers.md, FF).

    Parameters
    ----------
    system
        Discrete design model with tracked outputs ``[phi, r_bar]``.
    prestabilize
        How ``K_x1`` is found (the open loop has a unit eigenvalue).
    poles
        ``n`` real poles of ``Phi - B K_x2``.
    """
    require_discrete("ff", system)
    K_x1 = prestabilizing_gain(system.A, system.B, prestabilize)
    Phi = system.A - system.B @ K_x1
    K_x2 = prestabilizing_gain(Phi, system.B, PolePlacement(poles=tuple(poles)), argument="ff")
    N_x, N_u = reference_gains(Phi, system)
    feedforward = K_x2 @ N_x
    feedforward[AILERON] += N_u
    return finish("ff", system, K_x1 + K_x2, np.zeros((system.m, 0)), _reference_matrix(system, feedforward),
                  {"K_x1": K_x1, "K_x2": K_x2, "N_x": N_x[:, None], "N_u": np.array([[N_u]])})


def design_integral_ff(system: LinearSystem, *, prestabilize: Prestabilization,
                       poles: Sequence[float]) -> StateFeedbackDesign:
    """Design the integral-FF baseline (thesis Section 2.5; docs/theory/baseline-controllers.md, integral FF).

    ``poles`` holds ``n + 1`` real poles of the loop augmented with the roll-error integrator.
    """
    require_discrete("integral-ff", system)
    K_x1 = prestabilizing_gain(system.A, system.B, prestabilize)
    Phi = system.A - system.B @ K_x1
    A_a, B_a = roll_integrator_augmented(system, Phi)
    K_a = prestabilizing_gain(A_a, B_a, PolePlacement(poles=tuple(poles)), argument="integral-ff")
    n = system.n
    K_x2, K_I = K_a[:, :n], K_a[:, n:]
    N_x, _ = reference_gains(Phi, system)
    return finish("integral-ff", system, K_x1 + K_x2, K_I, _reference_matrix(system, K_x2 @ N_x),
                  {"K_x1": K_x1, "K_x2": K_x2, "N_x": N_x[:, None]})
