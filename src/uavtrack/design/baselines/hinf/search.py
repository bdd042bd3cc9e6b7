"""Gamma search and reduction shared by both designs: the validated search settings and the central
controller at the given gamma or by bisection, then balanced truncation while the loop stays stable."""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np

from ...._types import FloatArray
from ....errors import InfeasibleAttenuationError, InvalidValueError
from ....linalg.structure import spectral_radius
from .plant import GeneralizedPlant
from .reduction import _balanced_truncation
from .synthesis import _STABILITY_RADIUS, _Attempt, _bisect, _hinf_norm, _synthesize
from .weights import _nonnegative


@dataclass(frozen=True)
class _Search:
    """Validated settings of the gamma search and of the balanced truncation."""

    given: float | None
    tol: float
    backoff: float
    target: int | None
    growth: float


@dataclass(frozen=True, eq=False)
class _Synthesis:
    """Outcome of :func:`_synthesize_and_reduce` (internal)."""

    chosen: _Attempt
    low: float | None
    smallest: float
    calls: int
    full: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
    norm_full: float
    full_order: int
    controller: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
    norm: float
    reduced: bool
    note: str
    hsv: FloatArray


def _search_settings(gamma: float | None, gamma_tol: float, gamma_backoff: float, reduce_to: int | None,
                     max_norm_increase: float) -> _Search:
    """Validate the search and reduction arguments (the errors name the argument)."""
    tol = _nonnegative("gamma_tol", gamma_tol, positive=True)
    backoff = _nonnegative("gamma_backoff", gamma_backoff, positive=True)
    if backoff < 1.0:
        raise InvalidValueError(f"gamma_backoff must be >= 1; got {gamma_backoff!r}")
    growth = _nonnegative("max_norm_increase", max_norm_increase)
    target: int | None = None
    if reduce_to is not None:
        try:
            number = float(reduce_to)
        except (TypeError, ValueError):
            number = float("nan")
        if isinstance(reduce_to, bool) or not number.is_integer() or number < 0:
            raise InvalidValueError(f"reduce_to must be a whole number >= 0 or None; got {reduce_to!r}")
        target = int(number)
    given = None if gamma is None else _nonnegative("gamma", gamma, positive=True)
    return _Search(given=given, tol=tol, backoff=backoff, target=target, growth=growth)


def _synthesize_and_reduce(slycot: ModuleType, plant: GeneralizedPlant, search: _Search) -> _Synthesis:
    """Central controller at the given gamma or by verified-stable bisection, then balanced truncation."""
    given, tol, backoff, target, growth = search.given, search.tol, search.backoff, search.target, search.growth
    if given is not None:
        chosen = _synthesize(slycot, plant, given)
        if not chosen.accepted:
            raise InfeasibleAttenuationError(
                f"gamma = {given:g} is below the achievable attenuation for these weights ({chosen.reason}); "
                "raise gamma, or pass gamma=None to find the smallest achievable level by bisection"
            )
        low, smallest, calls = None, given, 1
    else:
        start = max(1.0, float(np.linalg.norm(plant.D11, 2)) * 2.0)
        best, low, smallest, calls = _bisect(slycot, plant, tol, start)
        chosen = best
        if backoff > 1.0:
            retry = _synthesize(slycot, plant, best.gamma * backoff)
            calls += 1
            if retry.accepted:
                chosen = retry
    assert chosen.controller is not None  # accepted attempts carry a controller
    Ak_f, Bk_f, Ck_f, Dk_f = chosen.controller
    norm_full = chosen.norm
    full_order = Ak_f.shape[0]

    controller, norm, reduced, note, hsv = (Ak_f, Bk_f, Ck_f, Dk_f), norm_full, False, "", np.zeros(0)
    if target is None:
        note = "no reduction requested (reduce_to=None)"
    elif target >= full_order:
        note = f"reduce_to = {target} >= full order {full_order}: nothing to reduce"
    else:
        reasons = []
        for order in range(target, full_order):
            candidate, hsv = _balanced_truncation(Ak_f, Bk_f, Ck_f, Dk_f, order)
            cl = plant.closed_loop(*candidate)
            radius = spectral_radius(cl[0])
            if not radius < _STABILITY_RADIUS:
                reasons.append(f"order {order}: unstable closed loop (spectral radius {radius:.4g})")
                continue
            reduced_norm = _hinf_norm(slycot, *cl)
            if reduced_norm > norm_full * (1.0 + growth):
                reasons.append(f"order {order}: norm {reduced_norm:.4g} > (1 + {growth:g}) x {norm_full:.4g}")
                continue
            controller, norm, reduced = candidate, reduced_norm, True
            note = (f"balanced truncation {full_order} -> {candidate[0].shape[0]} states; closed-loop norm "
                    f"{norm_full:.4g} -> {reduced_norm:.4g}")
            if reasons:
                note += " (" + "; ".join(reasons) + ")"
            break
        else:
            note = "kept the full controller: " + "; ".join(reasons)
    return _Synthesis(chosen=chosen, low=low, smallest=float(smallest), calls=calls, full=(Ak_f, Bk_f, Ck_f, Dk_f),
                      norm_full=float(norm_full), full_order=int(full_order), controller=controller,
                      norm=float(norm), reduced=reduced, note=note, hsv=hsv)
