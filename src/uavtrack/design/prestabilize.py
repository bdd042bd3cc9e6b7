"""Pre-stabilization ``K_x1`` of the causal trackers (thesis Section 2.2, step 1)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.signal import place_poles

from .._types import FloatArray
from .._validation import weight_matrix
from ..errors import InvalidValueError, NotStabilizableError
from ..linalg import is_schur_stable, pbh_uncontrollable_modes, solve_dare


@dataclass(frozen=True)
class PrestabilizeLQR:
    """Pre-stabilize with the LQR gain of weights ``Q`` (n x n, PSD) and ``R`` (m x m, PD)."""

    Q: ArrayLike
    R: ArrayLike


@dataclass(frozen=True)
class PolePlacement:
    """Pre-stabilize by placing the eigenvalues of ``A - B K_x1`` at ``poles`` (inside the unit circle)."""

    poles: tuple[complex, ...]


@dataclass(frozen=True)
class NoPrestabilization:
    """Use ``K_x1 = 0``; only valid when ``A`` is already Schur stable."""


Prestabilization = PrestabilizeLQR | PolePlacement | NoPrestabilization


def prestabilizing_gain(A: FloatArray, B: FloatArray, spec: Prestabilization, *,
                        argument: str = "prestabilize") -> FloatArray:
    """Gain ``K_x1`` making ``Phi = A - B K_x1`` Schur stable, by LQR or pole placement.

    ``argument`` is the name used in error messages (``prestabilize`` by default).

    Raises
    ------
    NotStabilizableError
        When an unstable or marginal mode of ``A`` is unreachable from ``B``.
    InvalidValueError
        For poles of the wrong count, outside the unit circle or with too high a multiplicity,
        or for ``NoPrestabilization`` on a system that is not Schur stable.
    """
    n, m = B.shape
    unreachable = pbh_uncontrollable_modes(A, B, only_unstable=True)
    if unreachable.size:
        raise NotStabilizableError(
            f"(A, B) is not stabilizable: the modes {np.round(unreachable, 6).tolist()} are on or "
            "outside the unit circle and no input reaches them; change the inputs or the model"
        )
    if isinstance(spec, NoPrestabilization):
        if not is_schur_stable(A):
            radius = float(np.max(np.abs(np.linalg.eigvals(A))))
            raise InvalidValueError(
                f"{argument}: A is not Schur stable (spectral radius {radius:.6g}); use "
                "PrestabilizeLQR(...) or PolePlacement(...)"
            )
        return np.zeros((m, n))
    if isinstance(spec, PrestabilizeLQR):
        Q = weight_matrix(f"{argument}.Q", spec.Q, n, f"(n, n) = ({n}, {n})", definite=False)
        R = weight_matrix(f"{argument}.R", spec.R, m, f"(m, m) = ({m}, {m})", definite=True)
        return solve_dare(A, B, Q, R, what="the pre-stabilizing LQR DARE", R_name=f"{argument}.R").K
    if isinstance(spec, PolePlacement):
        poles = np.asarray(spec.poles, dtype=complex)
        if poles.shape != (n,):
            raise InvalidValueError(f"{argument}.poles must hold n = {n} poles; got {poles.size}")
        if not np.all(np.isfinite(poles)) or np.any(np.abs(poles) >= 1.0):
            raise InvalidValueError(f"{argument}.poles must lie inside the unit circle; got {poles.tolist()}")
        values, counts = np.unique(np.round(poles, 12), return_counts=True)
        if np.any(counts > np.linalg.matrix_rank(B)):
            raise InvalidValueError(
                f"{argument}.poles: a pole may repeat at most rank(B) = {np.linalg.matrix_rank(B)} "
                f"times; got {dict(zip(values.tolist(), counts.tolist(), strict=True))}"
            )
        requested = poles.real if np.all(poles.imag == 0) else poles
        try:
            with warnings.catch_warnings():
                # the robustness iteration of place_poles may stop early; the placement is checked below
                warnings.simplefilter("ignore", UserWarning)
                gain = np.real(place_poles(A, B, requested).gain_matrix)
        except ValueError as exc:
            raise InvalidValueError(f"{argument}.poles could not be placed: {exc}") from exc
        placed = np.sort_complex(np.linalg.eigvals(A - B @ gain))
        if np.max(np.abs(placed - np.sort_complex(poles))) > 1e-6:
            raise InvalidValueError(
                f"{argument}.poles could not be placed accurately (got {np.round(placed, 6).tolist()}); "
                "spread the poles apart"
            )
        return gain
    raise InvalidValueError(
        f"{argument} must be PrestabilizeLQR, PolePlacement or NoPrestabilization; got {spec!r}"
    )


