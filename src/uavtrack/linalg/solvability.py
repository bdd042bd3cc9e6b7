"""DARE solvability diagnosis (thesis Section 2.3, Theorem 1).

Without pre-stabilization the DARE ``P = Q + A^T P A - A^T P B (B^T P B + R)^-1 B^T P A`` has a
stabilizing solution when (1) ``(A, B R^-1/2)`` is stabilizable, which holds whenever ``(A, B)``
is, and (2) ``(Q^1/2, A)`` has no unobservable mode on the unit circle, checked per unit-circle
eigenvalue ``lambda`` by ``rank([A - lambda I; Q^1/2]) = n`` (eq. 2.29).

Theorem 1 adds a sufficient weighting: when every linearly dependent column of ``C_r`` is zero
(``C_r = [V 0]`` after a permutation, ``M = 0`` in eq. 2.25), ``Q2 > 0`` and a diagonal ``Q1 > 0``
make ``Q = C_bar^T Q1 C_bar + C_r^T Q2 C_r`` positive definite. (With a full positive definite
``Q1`` the weight ``Q`` is positive definite for any ``C_r``, since ``C_r x = 0`` and
``C_bar x = 0`` force ``x = 0``; the structure matters when, as the thesis' remark suggests, the
entries of ``Q1`` on the states seen by ``C_r`` are left at zero.)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space

from .._types import FloatArray
from ..conventions import RANK_RTOL, UNIT_CIRCLE_TOL
from .structure import _distinct, matrix_rank, pbh_uncontrollable_modes


@dataclass(frozen=True)
class UnitCircleMode:
    """One eigenvalue of ``A`` on the unit circle and its observability through ``Q^1/2``."""

    eigenvalue: complex
    observable: bool
    unseen_states: tuple[str, ...]
    """States carrying the unobservable eigenvector (empty when observable): weight one of them."""


@dataclass(frozen=True)
class OutputStructure:
    """Column structure of the tracked-output matrix ``C_r`` (thesis eq. 2.25)."""

    rank: int
    nonzero_columns: tuple[int, ...]
    m_is_zero: bool
    """True when the nonzero columns are exactly ``r`` independent ones (``C_r = [V 0]``)."""


@dataclass(frozen=True)
class DareDiagnosis:
    """Report of :func:`diagnose_dare`. ``str(report)`` gives the plain-language text."""

    n: int
    stabilizable: bool
    unreachable_unstable_modes: tuple[complex, ...]
    unit_circle_modes: tuple[UnitCircleMode, ...]
    q_min_eigenvalue: float
    q_positive_definite: bool
    output_structure: OutputStructure | None
    theorem1_applies: bool | None
    """``None`` when ``C_r``, ``Q1`` and ``Q2`` were not given."""
    suggestion: str
    numerical_failure: str = ""
    """What a solver's computed solution failed (residual, closed-loop radius...), when it was refused."""

    @property
    def solvable(self) -> bool:
        """Both conditions of Section 2.3 hold, so a stabilizing solution exists (in exact arithmetic)."""
        return self.stabilizable and all(mode.observable for mode in self.unit_circle_modes)

    def __str__(self) -> str:
        lines = ["DARE solvability diagnosis (thesis Section 2.3):"]
        if self.stabilizable:
            lines.append("  condition 1: (A, B) is stabilizable")
        else:
            modes = ", ".join(_format_complex(z) for z in self.unreachable_unstable_modes)
            lines.append(f"  condition 1 FAILS: unstable or marginal modes not reachable: {modes}")
        if not self.unit_circle_modes:
            lines.append("  condition 2: A has no eigenvalue on the unit circle")
        for mode in self.unit_circle_modes:
            verdict = "observable through Q^1/2" if mode.observable else (
                "UNOBSERVABLE through Q^1/2 (condition 2 fails); it lives on states "
                + ", ".join(mode.unseen_states)
            )
            lines.append(f"  condition 2: unit-circle eigenvalue {_format_complex(mode.eigenvalue)}: {verdict}")
        definiteness = "positive definite" if self.q_positive_definite else "only semidefinite"
        lines.append(f"  Q is {definiteness} (smallest eigenvalue {self.q_min_eigenvalue:.3g})")
        if self.output_structure is not None:
            structure = self.output_structure
            form = "[V 0] (M = 0)" if structure.m_is_zero else "[V VM] with M != 0"
            lines.append(
                f"  C_r has rank {structure.rank}, nonzero columns {list(structure.nonzero_columns)}: "
                f"form {form}"
            )
        if self.theorem1_applies is not None:
            verdict = "applies" if self.theorem1_applies else "does not apply"
            lines.append(f"  Theorem 1 (sufficient weighting) {verdict}")
        lines.append(f"  suggestion: {self.suggestion}")
        return "\n".join(lines)


def _format_complex(value: complex) -> str:
    if abs(value.imag) < 1e-12:
        return f"{value.real:.6g}"
    return f"{value.real:.6g}{value.imag:+.6g}j"


def matrix_sqrt_psd(Q: FloatArray) -> FloatArray:
    """Symmetric square root of a positive semidefinite matrix (negative rounding clipped)."""
    eigenvalues, vectors = np.linalg.eigh(0.5 * (Q + Q.T))
    return (vectors * np.sqrt(np.clip(eigenvalues, 0.0, None))) @ vectors.T


def output_structure(C_r: FloatArray) -> OutputStructure:
    """Rank and column structure of ``C_r``: is it ``[V 0]`` after a permutation?"""
    scale = max(float(np.max(np.abs(C_r))), np.finfo(float).tiny)
    nonzero = tuple(int(j) for j in np.flatnonzero(np.max(np.abs(C_r), axis=0) > RANK_RTOL * scale))
    rank = matrix_rank(C_r)
    return OutputStructure(rank=rank, nonzero_columns=nonzero, m_is_zero=len(nonzero) == rank == C_r.shape[0])


def diagnose_dare(
    A: FloatArray,
    B: FloatArray,
    Q: FloatArray,
    R: FloatArray,
    *,
    C_r: FloatArray | None = None,
    Q1: FloatArray | None = None,
    Q2: FloatArray | None = None,
    state_names: Sequence[str] | None = None,
    failure: str = "",
) -> DareDiagnosis:
    """Diagnose the solvability of the DARE for ``(A, B, Q, R)`` (thesis Section 2.3, Theorem 1).

    Parameters
    ----------
    A, B, Q, R
        The DARE data (discrete time), ``Q`` positive semidefinite, ``R`` positive definite.
    C_r, Q1, Q2
        Optional tracked-output matrix and the two weights that built ``Q``; with all three the
        report says whether Theorem 1's sufficient weighting applies.
    state_names
        Names used in the report (default ``x0, x1, ...``).
    failure
        What a solver's computed solution failed numerically (e.g. its residual or the closed-loop
        spectral radius), when one was refused; when both conditions hold the suggestion then says
        that the solution exists but was not computed reliably, instead of only that it exists.

    Returns
    -------
    DareDiagnosis
        Condition 1 (PBH stabilizability per unstable or marginal eigenvalue), condition 2 per
        unit-circle eigenvalue (eq. 2.29), definiteness of ``Q``, the ``C_r`` structure and a
        suggestion. Also put into every :class:`~uavtrack.errors.RiccatiError`.
    """
    n = A.shape[0]
    names = tuple(state_names) if state_names is not None else tuple(f"x{i}" for i in range(n))
    unreachable = tuple(complex(z) for z in pbh_uncontrollable_modes(A, B, only_unstable=True))
    q_root = matrix_sqrt_psd(Q)
    modes = []
    for eigenvalue in _distinct(np.linalg.eigvals(A)):
        if abs(abs(eigenvalue) - 1.0) > UNIT_CIRCLE_TOL:
            continue
        stacked = np.vstack([A - eigenvalue * np.eye(n), q_root.astype(complex)])
        observable = matrix_rank(stacked) == n
        unseen: tuple[str, ...] = ()
        if not observable:
            vectors = null_space(stacked, rcond=RANK_RTOL)
            weight = np.max(np.abs(vectors), axis=1)
            unseen = tuple(names[i] for i in np.flatnonzero(weight > 1e-6 * np.max(weight)))
        modes.append(UnitCircleMode(complex(eigenvalue), observable, unseen))
    q_eigenvalues = np.linalg.eigvalsh(0.5 * (Q + Q.T))
    q_scale = max(float(np.max(np.abs(q_eigenvalues))), np.finfo(float).tiny)
    q_pd = bool(q_eigenvalues[0] > 1e-12 * q_scale)
    structure = output_structure(C_r) if C_r is not None else None
    theorem1: bool | None = None
    if structure is not None and Q1 is not None and Q2 is not None:
        q1_diagonal_pd = bool(np.allclose(Q1, np.diag(np.diag(Q1))) and np.all(np.diag(Q1) > 0))
        q2_pd = bool(np.linalg.eigvalsh(0.5 * (Q2 + Q2.T))[0] > 0)
        theorem1 = structure.m_is_zero and q1_diagonal_pd and q2_pd and not unreachable
    suggestion = _suggest(unreachable, modes, failure)
    return DareDiagnosis(
        n=n,
        stabilizable=not unreachable,
        unreachable_unstable_modes=unreachable,
        unit_circle_modes=tuple(modes),
        q_min_eigenvalue=float(q_eigenvalues[0]),
        q_positive_definite=q_pd,
        output_structure=structure,
        theorem1_applies=theorem1,
        suggestion=suggestion,
        numerical_failure=failure,
    )


def _suggest(unreachable: tuple[complex, ...], modes: list[UnitCircleMode], failure: str = "") -> str:
    if unreachable:
        listed = ", ".join(_format_complex(z) for z in unreachable)
        return (
            f"no input reaches the mode(s) {listed}: no weighting helps; change the inputs "
            "(B) or the model"
        )
    hidden = [mode for mode in modes if not mode.observable]
    if hidden:
        parts = [
            f"weight {' or '.join(mode.unseen_states)} (through Q1, or Q2 if tracked) so that "
            f"the mode {_format_complex(mode.eigenvalue)} is seen"
            for mode in hidden
        ]
        return "; ".join(parts) + "; or pre-stabilize so that no eigenvalue is on the unit circle"
    if failure:
        return (
            "both conditions hold, so a stabilizing solution exists in exact arithmetic, but the computed one "
            f"failed numerically: {failure}; the problem is badly conditioned: rescale the states, bring the "
            "weights closer in size, or keep closed-loop modes away from the unit circle"
        )
    return "both conditions hold: a stabilizing solution exists"
