"""One H-infinity synthesis and the gamma bisection: the lazy slycot import, SLICOT ``sb10dd`` at a
fixed gamma with its verification (Schur-stable closed loop, norm by ``ab13dd`` at most gamma) and
the verified-stable bisection on gamma."""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from ...._types import FloatArray
from ....errors import InfeasibleAttenuationError
from ....linalg.structure import spectral_radius
from .plant import GeneralizedPlant

SLYCOT_MISSING = "slycot is required for the H-infinity design: install uavtrack[robust]"
"""Message of the :class:`ImportError` raised when slycot is not installed."""

GAMMA_SEARCH_MAX = 1e8
"""Largest gamma the bisection tries before declaring the weights infeasible."""
GAMMA_SEARCH_MIN = 1e-8
"""Smallest gamma the bisection tries (a lower bracket below it is not searched)."""
NORM_RTOL = 1e-6
"""Relative slack when comparing a closed-loop H-infinity norm with gamma."""
_STABILITY_RADIUS = 1.0 - 1e-9
"""Largest eigenvalue magnitude of a closed loop accepted as Schur stable."""
_NORM_TOL = 1e-10
"""Tolerance passed to SLICOT ``ab13dd`` (H-infinity norm)."""


@dataclass(frozen=True)
class _Attempt:
    """Outcome of one synthesis at a fixed gamma (internal; used by the bisection and the tests)."""

    gamma: float
    accepted: bool
    reason: str
    controller: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None
    """``(Ak, Bk, Ck, Dk)`` whenever ``sb10dd`` reported success, accepted or not."""
    spectral_radius: float
    """Of the closed loop (``inf`` when ``sb10dd`` failed)."""
    norm: float
    """H-infinity norm of the closed loop (``inf`` when unstable or failed)."""


def _import_slycot() -> ModuleType:
    """Import slycot (GPL, an optional extra) only when a design needs it."""
    try:
        import slycot
    except ImportError as exc:
        raise ImportError(SLYCOT_MISSING) from exc
    return slycot


def _hinf_norm(slycot: ModuleType, A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray) -> float:
    """H-infinity norm of a Schur-stable discrete system (SLICOT ``ab13dd``)."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    gpeak, _ = slycot.ab13dd("D", "I", "N", "D", n, m, p, A, np.eye(n), B, C, D, _NORM_TOL)
    return float(gpeak)


def _synthesize(slycot: ModuleType, plant: GeneralizedPlant, gamma: float) -> _Attempt:
    """Central controller at ``gamma`` and its verification (stable closed loop, norm <= gamma)."""
    try:
        result: Any = slycot.sb10dd(plant.n, plant.n_w + plant.n_u, plant.n_z + plant.n_y, plant.n_u, plant.n_y,
                                    gamma, np.array(plant.A), np.array(plant.B), np.array(plant.C),
                                    np.array(plant.D))
    except (ArithmeticError, RuntimeError, ValueError) as exc:  # SlycotArithmeticError carries ``info``
        info = getattr(exc, "info", None)
        detail = " ".join(str(exc).split()) or type(exc).__name__
        return _Attempt(gamma, False, f"sb10dd failed (info = {info}): {detail}", None, float("inf"), float("inf"))
    Ak, Bk, Ck, Dk = (np.array(result[i], dtype=float) for i in range(1, 5))
    matrices = (Ak, Bk, Ck, Dk)
    if not all(np.all(np.isfinite(M)) for M in matrices):
        return _Attempt(gamma, False, "sb10dd returned non-finite controller matrices", None,
                        float("inf"), float("inf"))
    A_cl, B_cl, C_cl, D_cl = plant.closed_loop(*matrices)
    radius = spectral_radius(A_cl)
    if not radius < _STABILITY_RADIUS:
        return _Attempt(gamma, False, f"sb10dd reported success but the closed loop is unstable "
                        f"(spectral radius {radius:.6g})", matrices, radius, float("inf"))
    norm = _hinf_norm(slycot, A_cl, B_cl, C_cl, D_cl)
    if norm > gamma * (1.0 + NORM_RTOL):
        return _Attempt(gamma, False, f"closed-loop norm {norm:.6g} exceeds gamma", matrices, radius, norm)
    return _Attempt(gamma, True, "stable closed loop with norm <= gamma", matrices, radius, norm)


def _bisect(slycot: ModuleType, plant: GeneralizedPlant, gamma_tol: float,
            gamma_start: float) -> tuple[_Attempt, float | None, float, int]:
    """Bisection on gamma: ``(accepted attempt, largest rejected gamma, smallest tried, calls)``."""
    calls = 0
    tried: list[float] = []

    def attempt(gamma: float) -> _Attempt:
        nonlocal calls
        calls += 1
        tried.append(gamma)
        return _synthesize(slycot, plant, gamma)

    best = attempt(gamma_start)
    low: float | None = None
    if best.accepted:
        gamma = gamma_start
        while gamma > GAMMA_SEARCH_MIN:
            gamma /= 4.0
            trial = attempt(gamma)
            if not trial.accepted:
                low = gamma
                break
            best = trial
    else:
        low = gamma_start
        gamma = gamma_start
        while not best.accepted:
            gamma *= 4.0
            if gamma > GAMMA_SEARCH_MAX:
                raise InfeasibleAttenuationError(
                    f"no stabilizing H-infinity controller was found for gamma up to {GAMMA_SEARCH_MAX:g} "
                    f"(last: {best.reason}); check that the weights Wu, Wn and Wd are positive and that the "
                    "system is stabilizable from the surface commands"
                )
            best = attempt(gamma)
            if not best.accepted:
                low = gamma
    if low is not None:
        while best.gamma / low - 1.0 > gamma_tol:
            middle = float(np.sqrt(best.gamma * low))
            trial = attempt(middle)
            if trial.accepted:
                best = trial
            else:
                low = middle
    return best, low, min(tried), calls
