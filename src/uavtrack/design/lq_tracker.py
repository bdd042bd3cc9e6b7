"""Causal infinite-horizon LQ tracker (thesis Section 2.2, eqs. 2.6-2.23 and 2.47).

Three steps: pre-stabilize ``Phi = A - B K_x1``; steady state for a constant reference
``u_inf = F^+ r_inf`` with ``F = C_r (I - Phi)^-1 B``; solve the DARE of the centred problem and
the forcing-function matrices ``S1``, ``S2`` from the linear extrapolation of the reference.
Control law (eq. 2.47)::

    u~[k] = -K_x x^[k] - K_S2 (r[k+1] - r[k]) + K_r r[k+1]

with ``K_x = K_x1 + K_x2`` and ``K_r = (K_x2 (I - Phi)^-1 B + I) F^+``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import ComplexArray, FloatArray
from .._validation import readonly
from ..conventions import RANK_RTOL
from ..errors import DimensionError, InvalidValueError
from ..linalg import is_schur_stable, solve_dare
from ..models.linear import LinearSystem
from .controller import ModelBasedController, StateReconstruction
from .dc_gain import zero_dc_gain_outputs
from .json_values import eigenvalues_json, matrix_json
from .prestabilize import Prestabilization, prestabilizing_gain
from .result import no_estimator
from .weights import TrackingWeights, tracking_weights


class LeastSquaresTrackingWarning(UserWarning):
    """More tracked outputs than inputs: only references in the range of ``F`` are met exactly."""


@dataclass(frozen=True, eq=False)
class LQTracker:
    """Result of :func:`design_lq_tracker`: gains (read-only arrays) and diagnostics."""

    system: LinearSystem
    weights: TrackingWeights
    K_x1: FloatArray
    Phi: FloatArray
    F: FloatArray
    F_pinv: FloatArray
    P: FloatArray
    K_x2: FloatArray
    S1: FloatArray
    S2: FloatArray
    K_S1: FloatArray
    K_S2: FloatArray
    K_x: FloatArray
    K_r: FloatArray
    dare_residual: float
    """Relative residual of the centred DARE (:func:`uavtrack.linalg.dare_residual`)."""
    prestabilized_eigenvalues: ComplexArray
    closed_loop_eigenvalues: ComplexArray
    """Eigenvalues of ``A - B K_x``."""
    zero_dc_gain_outputs: tuple[str, ...] = ()
    """Tracked outputs with zero DC gain (zero rows of ``F``): their constant references get a zero column
    of ``K_r`` (e.g. the washed-out yaw rate ``r_bar``); see :mod:`uavtrack.design.dc_gain`."""

    @property
    def dt(self) -> float | None:
        """Sample time of the design model."""
        return self.system.dt

    def control(self, x_hat: FloatArray, ref_now: FloatArray, ref_next: FloatArray) -> FloatArray:
        """Control law eq. 2.47 (broadcast over leading axes)."""
        return -x_hat @ self.K_x.T - (ref_next - ref_now) @ self.K_S2.T + ref_next @ self.K_r.T

    def steady_state(self, reference: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Analytic closed-loop steady state ``(x_ss, u_ss)`` for a constant reference (eq. 2.51).

        ``x_ss = (I - A + B K_x)^-1 B K_r r`` and ``u_ss = -K_x x_ss + K_r r``.
        """
        r = np.atleast_1d(np.asarray(reference, dtype=float))
        if r.shape[-1] != self.system.p:
            raise DimensionError(f"reference must have r = {self.system.p} entries; got shape {r.shape}")
        n = self.system.n
        closed = np.eye(n) - self.system.A + self.system.B @ self.K_x
        u_ff = r @ self.K_r.T
        x_ss = np.linalg.solve(closed, (u_ff @ self.system.B.T).T).T
        return x_ss, u_ff - x_ss @ self.K_x.T

    def to_json(self) -> dict[str, Any]:
        """The weights, gains and diagnostics as plain JSON types (what :func:`json.dumps` writes).

        Returns
        -------
        dict
            ``Q1``, ``Q2``, ``R``, ``K_x1``, ``K_x``, ``K_S2``, ``K_r`` as nested lists (rows),
            ``dare_residual`` (float) and ``closed_loop_eigenvalues`` as ``[real, imag]`` pairs
            (:mod:`uavtrack.design.json_values`); ``uavtrack design lq-tracker`` writes this mapping.

        Examples
        --------
        >>> import json
        >>> import numpy as np
        >>> from uavtrack.design import PolePlacement, design_lq_tracker
        >>> from uavtrack.models.ultrastick import design_model
        >>> tracker = design_lq_tracker(
        ...     design_model(), Q1=[0.003, 0, 0, 0, 0, 0, 0, 0], Q2=[8.0, 0.1], R=[7000.0, 130.0],
        ...     prestabilize=PolePlacement(poles=(0.22, 0.37, 0.45, 0.49, 0.55, 0.56, 0.79, 0.86)))
        >>> data = json.loads(json.dumps(tracker.to_json()))
        >>> list(data)
        ['Q1', 'Q2', 'R', 'K_x1', 'K_x', 'K_S2', 'K_r', 'dare_residual', 'closed_loop_eigenvalues']
        >>> bool(np.array_equal(data["K_x"], tracker.K_x))
        True
        """
        w = self.weights
        return {"Q1": matrix_json(w.Q1), "Q2": matrix_json(w.Q2), "R": matrix_json(w.R),
                "K_x1": matrix_json(self.K_x1), "K_x": matrix_json(self.K_x), "K_S2": matrix_json(self.K_S2),
                "K_r": matrix_json(self.K_r), "dare_residual": float(self.dare_residual),
                "closed_loop_eigenvalues": eigenvalues_json(self.closed_loop_eigenvalues)}

    @property
    def residuals(self) -> dict[str, float]:
        """The named Riccati residuals (:class:`~uavtrack.design.result.DesignResult`): ``{"DARE": ...}``."""
        return {"DARE": float(self.dare_residual)}

    def gains(self) -> dict[str, FloatArray]:
        """The gains of the control law eq. 2.47 by name: ``K_x``, ``K_S2``, ``K_r``."""
        return {"K_x": self.K_x, "K_S2": self.K_S2, "K_r": self.K_r}

    def controller(self, measured: tuple[int, ...] | None = None, input_limits: ArrayLike | None = None,
                   name: str = "lq-tracker", estimator: None = None) -> LQTrackerController:
        """This design on the controller protocol.

        ``measured`` lists the design states taken from the measurement (default all); the others
        are reconstructed with the design model (Padé and washout states). With ``input_limits``
        the command is saturated inside the controller, so its delay model sees what was sent. The
        LQ tracker runs no disturbance estimator: ``estimator`` must be ``None``.
        """
        no_estimator(name, estimator)
        indices = tuple(range(self.system.n)) if measured is None else tuple(measured)
        limits = None if input_limits is None else np.asarray(input_limits, dtype=float)
        return LQTrackerController(self, StateReconstruction(self.system.A, self.system.B, indices), limits, name)


class LQTrackerController(ModelBasedController):
    """An :class:`LQTracker` on the controller protocol; memory = the reconstructed states."""

    def __init__(self, design: LQTracker, reconstruction: StateReconstruction,
                 input_limits: FloatArray | None, name: str) -> None:
        super().__init__(reconstruction, input_limits, name)
        self.design = design

    def law(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray) -> FloatArray:
        """Eq. 2.47 on the reconstructed state."""
        return self.design.control(x_hat, ref_now, ref_next)

    def affine_law(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Eq. 2.47 as ``L_x x^ + L_now r[k] + L_next r[k+1]``: ``(-K_x, K_S2, K_r - K_S2)``."""
        design = self.design
        return -design.K_x, np.array(design.K_S2), design.K_r - design.K_S2


def design_lq_tracker(
    system: LinearSystem,
    *,
    Q1: ArrayLike,
    Q2: ArrayLike,
    R: ArrayLike,
    prestabilize: Prestabilization,
    allow_more_outputs_than_inputs: bool = False,
) -> LQTracker:
    """Design the causal infinite-horizon LQ tracker (thesis eqs. 2.6-2.23, 2.47).

    See docs/theory/lq-tracker.md (control law, Theorem 1, DARE solvability).

    Parameters
    ----------
    system : LinearSystem
        Discrete design model (``dt`` set) with ``n`` states and ``m`` inputs; its ``r`` outputs ``C``,
        shape ``(r, n)``, are the tracked outputs ``C_r`` (full row rank).
    Q1 : array_like, shape (n, n) or (n,)
        PSD weight of the states outside ``y_r`` (through ``C_bar``); a vector is a diagonal.
    Q2 : array_like, shape (r, r) or (r,)
        PD tracking-error weight; a vector is a diagonal.
    R : array_like, shape (m, m) or (m,)
        PD input weight; a vector is a diagonal.
    prestabilize : PrestabilizeLQR, PolePlacement or NoPrestabilization
        How ``K_x1`` (shape ``(m, n)``) with a Schur-stable ``Phi = A - B K_x1`` is found.
    allow_more_outputs_than_inputs : bool, default False
        Accept ``r > m`` (least-squares tracking; warns). Otherwise ``r > m`` raises.

    Returns
    -------
    LQTracker
        Gains ``K_x`` ``(m, n)``, ``K_S2`` and ``K_r`` ``(m, r)`` of eq. 2.47 and the diagnostics.

    Raises
    ------
    DimensionError, InvalidValueError
        Bad shapes, non-finite entries, non-symmetric or indefinite weights, ``r > m``,
        rank-deficient ``C_r``, a continuous model; tracked outputs that all have zero DC gain
        (``B = 0``, say), so that ``K_r`` would be 0.
    NotStabilizableError
        ``(A, B)`` not stabilizable.
    RiccatiError
        The centred DARE has no valid stabilizing solution (the message holds the diagnosis), or
        ``R`` is lost to rounding next to ``B^T P B`` / ``R + B^T P B`` is ill-conditioned (the
        message names ``R`` and the numbers).

    Examples
    --------
    Roll-angle tracking on the 8-state Ultrastick design model (thesis eq. 1.7; tracked outputs
    ``[phi, r_bar]``, inputs ``[delta_a, delta_r]``), pre-stabilized by pole placement:

    >>> import numpy as np
    >>> from uavtrack.design import PolePlacement, design_lq_tracker
    >>> from uavtrack.models.ultrastick import design_model
    >>> model = design_model()
    >>> tracker = design_lq_tracker(
    ...     model, Q1=[0.003, 0, 0, 0, 0, 0, 0, 0], Q2=[8.0, 0.1], R=[7000.0, 130.0],
    ...     prestabilize=PolePlacement(poles=(0.22, 0.37, 0.45, 0.49, 0.55, 0.56, 0.79, 0.86)))
    >>> tracker.K_x.shape, tracker.K_r.shape
    ((2, 8), (2, 2))
    >>> bool(np.all(np.abs(tracker.closed_loop_eigenvalues) < 1.0))  # A - B K_x is Schur stable
    True
    >>> bool(tracker.dare_residual < 1e-9)
    True
    >>> tracker.zero_dc_gain_outputs  # the washed-out yaw rate has no DC gain
    ('r_bar',)

    Zero steady-state error for a constant 20 degree roll reference (eq. 2.51):

    >>> x_ss, u_ss = tracker.steady_state([np.deg2rad(20.0), 0.0])
    >>> round(float(np.rad2deg(model.C[0] @ x_ss)), 9)
    20.0
    """
    if not isinstance(system, LinearSystem):
        raise InvalidValueError(f"system must be a LinearSystem; got {type(system).__name__}")
    if not system.is_discrete:
        raise InvalidValueError("system must be discrete (dt set); use system.discretize(dt)")
    n, m, r = system.n, system.m, system.p
    if r > m and not allow_more_outputs_than_inputs:
        raise DimensionError(
            f"system has r = {r} tracked outputs but only m = {m} inputs (r > m); pass "
            "allow_more_outputs_than_inputs=True to accept least-squares tracking"
        )
    weights = tracking_weights(system.C, m, Q1=Q1, Q2=Q2, R=R)
    A, B, C_r = system.A, system.B, system.C
    K_x1 = prestabilizing_gain(A, B, prestabilize)
    Phi = A - B @ K_x1
    if not is_schur_stable(Phi):
        raise InvalidValueError("prestabilize did not give a Schur-stable A - B K_x1")
    resolvent_B = np.linalg.solve(np.eye(n) - Phi, B)
    F = C_r @ resolvent_B
    zero_gain = zero_dc_gain_outputs(F, C_r, resolvent_B, B, system.output_names)
    F_pinv = np.linalg.pinv(F, rcond=RANK_RTOL)  # r_bar behind the washout has zero DC gain: drop it
    if r > m:
        warnings.warn(
            f"r = {r} tracked outputs for m = {m} inputs: references outside the range of F are "
            "tracked in the least-squares sense only", LeastSquaresTrackingWarning, stacklevel=2,
        )
    Q, R_w = weights.Q, weights.R
    dare = solve_dare(Phi, B, Q, R_w, what="the centred tracking DARE", C_r=C_r, Q1=weights.Q1,
                      Q2=weights.Q2, state_names=system.state_names)
    P, K_x2 = dare.P, dare.K
    # R^-1 B^T M2 = (R + B^T P B)^-1 B^T and M2 = (I + P B R^-1 B^T)^-1 = I - P B (R + B^T P B)^-1 B^T
    # (Woodbury): R^-1 is never formed, so a small R (cheap control) does not make M2 singular.
    RinvBtM2 = np.linalg.solve(R_w + B.T @ P @ B, B.T)
    M2 = np.eye(n) - P @ B @ RinvBtM2
    N = Phi.T @ M2
    QH = Q @ weights.H
    I_minus_N = np.eye(n) - N
    S2 = -np.linalg.solve(I_minus_N @ I_minus_N, N @ QH)
    S1 = QH + N @ S2
    K_S1, K_S2 = RinvBtM2 @ S1, RinvBtM2 @ S2
    K_x = K_x1 + K_x2
    K_r = (K_x2 @ resolvent_B + np.eye(m)) @ F_pinv
    arrays = {"K_x1": K_x1, "Phi": Phi, "F": F, "F_pinv": F_pinv, "P": P, "K_x2": K_x2, "S1": S1, "S2": S2,
              "K_S1": K_S1, "K_S2": K_S2, "K_x": K_x, "K_r": K_r}
    return LQTracker(
        system=system, weights=weights, **{k: readonly(v) for k, v in arrays.items()},
        dare_residual=dare.residual,
        prestabilized_eigenvalues=readonly(np.linalg.eigvals(Phi)),
        closed_loop_eigenvalues=readonly(np.linalg.eigvals(A - B @ K_x)),
        zero_dc_gain_outputs=zero_gain,
    )
