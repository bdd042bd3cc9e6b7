"""Finite-horizon LQ regulator and LQ tracker with preview (thesis eqs. 2.2-2.5).

The tracker needs the whole reference in advance (a preview controller). Backward in time::

    P[N] = Q,  s[N] = Q H r[N]
    K[k] = (B^T P[k+1] B + R)^-1 B^T P[k+1] A
    P[k] = Q + A^T P[k+1] (A - B K[k])
    s[k] = (A - B K[k])^T s[k+1] + Q H r[k]
    u[k] = -K[k] x[k] + (B^T P[k+1] B + R)^-1 B^T s[k+1]

The regulator is the case ``r = 0`` (``s = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray
from .._validation import as_matrix, readonly, weight_matrix, whole_number
from ..errors import DimensionError, InvalidValueError
from ..linalg import riccati_recursion
from ..models.linear import LinearSystem
from .controller import ModelBasedController, StateReconstruction
from .weights import TrackingWeights, tracking_weights


@dataclass(frozen=True, eq=False)
class FiniteHorizonLQR:
    """Time-varying regulator gains ``K[k]`` (``(N, m, n)``) and Riccati matrices ``P[k]`` (``(N+1, n, n)``)."""

    P: FloatArray
    K: FloatArray

    @property
    def horizon(self) -> int:
        """Number of control steps ``N``."""
        return int(self.K.shape[0])


def _discrete_system(system: LinearSystem) -> None:
    if not isinstance(system, LinearSystem):
        raise InvalidValueError(f"system must be a LinearSystem; got {type(system).__name__}")
    if not system.is_discrete:
        raise InvalidValueError("system must be discrete (dt set); use system.discretize(dt)")


def _horizon(horizon: int) -> int:
    return whole_number("horizon", horizon, minimum=1)


def finite_horizon_lqr(
    system: LinearSystem, *, Q: ArrayLike, R: ArrayLike, horizon: int, P_terminal: ArrayLike | None = None
) -> FiniteHorizonLQR:
    """Finite-horizon LQ regulator over ``horizon`` steps (the zero-reference case of eq. 2.3).

    ``P_terminal`` (default ``Q``) is the terminal weight. As the horizon grows, ``K[0]`` converges
    to the infinite-horizon (DARE) gain.
    """
    _discrete_system(system)
    n, m = system.n, system.m
    W = weight_matrix("Q", Q, n, f"(n, n) = ({n}, {n})", definite=False)
    WR = weight_matrix("R", R, m, f"(m, m) = ({m}, {m})", definite=True)
    terminal = W if P_terminal is None else weight_matrix("P_terminal", P_terminal, n, f"(n, n) = ({n}, {n})",
                                                          definite=False)
    P, K = riccati_recursion(system.A, system.B, W, WR, terminal, _horizon(horizon))
    return FiniteHorizonLQR(P=readonly(P), K=readonly(K))


class TimeVaryingLaw:
    """The law ``u[k] = -K[k] x[k] + feedforward[k]`` of the preview trackers (``K`` is ``(N, m, n)``)."""

    K: FloatArray
    feedforward: FloatArray

    @property
    def horizon(self) -> int:
        """Number of control steps ``N``."""
        return int(self.K.shape[0])

    def control(self, k: int, x: FloatArray) -> FloatArray:
        """Input at step ``k`` (broadcast over leading axes of ``x``)."""
        if not 0 <= k < self.horizon:
            raise InvalidValueError(f"k must be in 0..{self.horizon - 1}; got {k}")
        return -x @ self.K[k].T + self.feedforward[k]


@dataclass(frozen=True, eq=False)
class FiniteHorizonTracker(TimeVaryingLaw):
    """Preview LQ tracker for one reference sequence (eqs. 2.2-2.5).

    ``u[k] = -K[k] x[k] + feedforward[k]`` with ``feedforward[k] = (B^T P[k+1] B + R)^-1 B^T s[k+1]``.
    """

    system: LinearSystem
    weights: TrackingWeights
    reference: FloatArray
    P: FloatArray
    K: FloatArray
    s: FloatArray
    feedforward: FloatArray

    def controller(self, measured: tuple[int, ...] | None = None, input_limits: ArrayLike | None = None,
                   name: str = "lq-preview") -> PreviewTrackerController:
        """This design on the controller protocol (the step counter lives in the memory)."""
        indices = tuple(range(self.system.n)) if measured is None else tuple(measured)
        limits = None if input_limits is None else np.asarray(input_limits, dtype=float)
        return PreviewTrackerController(self, StateReconstruction(self.system.A, self.system.B, indices),
                                        limits, name)


class PreviewTrackerController(ModelBasedController):
    """A :class:`FiniteHorizonTracker` on the controller protocol.

    Memory is ``[internal states..., k]``; the references passed to ``step`` are ignored since
    the whole reference was given at design time. After the horizon the last gain is held.
    """

    extra_dim = 1  # the step counter, not a dynamic state

    def __init__(self, design: FiniteHorizonTracker, reconstruction: StateReconstruction,
                 input_limits: FloatArray | None, name: str) -> None:
        super().__init__(reconstruction, input_limits, name)
        self.design = design

    def law(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray) -> FloatArray:
        """Gain and feedforward of the current step."""
        k = min(int(np.ravel(extra[..., 0])[0]), self.design.horizon - 1)
        return self.design.control(k, x_hat)

    def update_extra(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray,
                     demand: FloatArray, u: FloatArray) -> FloatArray:
        """Advance the step counter."""
        return extra + 1.0


def finite_horizon_lq_tracker(
    system: LinearSystem, *, Q1: ArrayLike, Q2: ArrayLike, R: ArrayLike, reference: ArrayLike
) -> FiniteHorizonTracker:
    """Design the finite-horizon LQ tracker with preview (thesis eqs. 2.2-2.5).

    Parameters
    ----------
    system
        Discrete model; its outputs are the tracked outputs ``C_r``.
    Q1, Q2, R
        Weights as in :func:`~uavtrack.design.design_lq_tracker`; ``Q`` is also the terminal weight.
    reference
        ``(N + 1, r)`` reference ``r[0..N]``; the horizon is ``N`` control steps.
    """
    _discrete_system(system)
    n, m, r_dim = system.n, system.m, system.p
    weights = tracking_weights(system.C, m, Q1=Q1, Q2=Q2, R=R)
    ref = as_matrix("reference", reference, (None, r_dim), f"(N + 1, r) with r = {r_dim} tracked outputs")
    if ref.shape[0] < 2:
        raise DimensionError(f"reference must hold at least 2 samples (N + 1 with N >= 1); got {ref.shape[0]}")
    steps = ref.shape[0] - 1
    A, B, Q, R_w = system.A, system.B, weights.Q, weights.R
    P, K = riccati_recursion(A, B, Q, R_w, Q, steps)
    QH = Q @ weights.H
    s = np.empty((steps + 1, n))
    s[steps] = QH @ ref[steps]
    feedforward = np.empty((steps, m))
    for k in range(steps - 1, -1, -1):
        feedforward[k] = np.linalg.solve(B.T @ P[k + 1] @ B + R_w, B.T @ s[k + 1])
        s[k] = (A - B @ K[k]).T @ s[k + 1] + QH @ ref[k]
    return FiniteHorizonTracker(system=system, weights=weights, reference=readonly(ref), P=readonly(P),
                                K=readonly(K), s=readonly(s), feedforward=readonly(feedforward))
