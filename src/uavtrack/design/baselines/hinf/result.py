"""The synthesis outcome both H-infinity designs share: controller matrices, gamma search, reduction."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...._types import ComplexArray, FloatArray
from ...._validation import readonly
from ....models.linear import LinearSystem
from .plant import GeneralizedPlant
from .search import _Synthesis
from .weights import HinfWeights


@dataclass(frozen=True, eq=False)
class HinfSynthesisResult:
    """Fields and helpers common to :class:`HinfDesign` and :class:`HinfDisturbanceDesign` (all arrays read-only).

    The controller is ``xk[k+1] = Ak xk[k] + Bk y[k]``, ``u[k] = Ck xk[k] + Dk y[k]``.
    """

    system: LinearSystem
    weights: HinfWeights
    measured: tuple[int, int, int]
    """Design-model state indices of the measured ``[p, r, phi]``."""
    plant: GeneralizedPlant
    Ak: FloatArray
    Bk: FloatArray
    Ck: FloatArray
    Dk: FloatArray
    Ak_full: FloatArray
    Bk_full: FloatArray
    Ck_full: FloatArray
    Dk_full: FloatArray
    gamma: float
    """Accepted synthesis level of the full-order controller (bisection result or the given gamma)."""
    gamma_min_tried: float
    """Smallest gamma given to ``sb10dd`` during the search."""
    gamma_rejected: float | None
    """Largest rejected gamma (the lower bracket of the bisection); ``None`` when gamma was given."""
    bisection_steps: int
    """Calls of ``sb10dd`` during the search."""
    hinf_norm_full: float
    """Closed-loop H-infinity norm with the full-order controller (``<= gamma``)."""
    hinf_norm: float
    """Closed-loop H-infinity norm with the returned controller."""
    full_order: int
    order: int
    """Order of the returned controller (equal to :attr:`full_order` when not reduced)."""
    reduced: bool
    reduction_note: str
    """What the balanced truncation did, or why the full controller was kept."""
    hankel_singular_values: FloatArray
    """Of the stable part of the full controller (empty when no reduction was attempted)."""
    closed_loop_eigenvalues: ComplexArray
    """Eigenvalues of the design model in feedback with the returned controller."""
    generalized_closed_loop_eigenvalues: ComplexArray
    """Eigenvalues of the generalized plant in feedback with the returned controller."""

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        return self.plant.dt

    def closed_loop(self, full: bool = False) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(A, B, C, D)`` of the generalized closed loop ``w -> z`` (the full controller with ``full``)."""
        if full:
            return self.plant.closed_loop(self.Ak_full, self.Bk_full, self.Ck_full, self.Dk_full)
        return self.plant.closed_loop(self.Ak, self.Bk, self.Ck, self.Dk)

    def _synthesis_gains(self) -> dict[str, FloatArray]:
        """Controller matrices, gamma, norms and the weights as real arrays (for JSON output)."""
        out: dict[str, FloatArray] = {
            "Ak": np.array(self.Ak), "Bk": np.array(self.Bk), "Ck": np.array(self.Ck), "Dk": np.array(self.Dk),
            "gamma": np.array(self.gamma), "gamma_min_tried": np.array(self.gamma_min_tried),
            "hinf_norm": np.array(self.hinf_norm), "hinf_norm_full": np.array(self.hinf_norm_full),
            "order": np.array(self.order), "full_order": np.array(self.full_order),
        }
        out.update({f"weight_{k}": np.array(v) for k, v in self.weights.to_json().items()})
        return out


def synthesis_fields(result: _Synthesis, plant: GeneralizedPlant) -> dict[str, Any]:
    """The keyword arguments of :class:`HinfSynthesisResult` that come from the synthesis itself."""
    Ak, Bk, Ck, Dk = result.controller
    Ak_f, Bk_f, Ck_f, Dk_f = result.full
    return {
        "plant": plant, "Ak": readonly(Ak), "Bk": readonly(Bk), "Ck": readonly(Ck), "Dk": readonly(Dk),
        "Ak_full": readonly(Ak_f), "Bk_full": readonly(Bk_f), "Ck_full": readonly(Ck_f), "Dk_full": readonly(Dk_f),
        "gamma": float(result.chosen.gamma), "gamma_min_tried": float(result.smallest), "gamma_rejected": result.low,
        "bisection_steps": result.calls, "hinf_norm_full": float(result.norm_full), "hinf_norm": float(result.norm),
        "full_order": int(result.full_order), "order": int(Ak.shape[0]), "reduced": result.reduced,
        "reduction_note": result.note, "hankel_singular_values": readonly(result.hsv),
        "generalized_closed_loop_eigenvalues": readonly(np.linalg.eigvals(plant.closed_loop(Ak, Bk, Ck, Dk)[0])),
    }
