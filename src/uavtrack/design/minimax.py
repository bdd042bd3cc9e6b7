"""LQ minimax tracker with disturbance estimation and cancellation (thesis Chapter 3; docs/theory/minimax-tracker.md).

Pre-stabilize ``Phi = A - B K_x1``; cancel the least-squares part of the estimated disturbance with
the input (``u = u^ - B^+ G d^``); compute the steady state with the estimated disturbance; solve the
game problem of the centred system driven by the residual disturbance ``B_d [dd; dd^]`` with
``B_d = [G, -B B^+ G]``. Control law (eq. 3.22)::

    u~[k] = -K_x x^[k] - K_S2 (r[k+1] - r[k]) + K_r r[k+1] + K_d d^[k]

with ``K_x = K_x1 + K_x2``, ``K_r = (K_x2 (I - Phi)^-1 B + I) F^+`` and (eq. 3.17, signs restored)
``K_d = K_x2 (I-Phi)^-1 M_B G - K_x2 (I-Phi)^-1 B F^+ C_r (I-Phi)^-1 M_B G - F^+ C_r (I-Phi)^-1 M_B G - B^+ G``,
``M_B = I - B B^+``. ``gamma`` by bisection over valid game-DARE solutions (see
:mod:`uavtrack.linalg.game_riccati`); as gamma grows the gains tend to the LQ tracker's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import ComplexArray, FloatArray
from .._validation import positive_scalar, readonly, weight_matrix
from ..conventions import RANK_RTOL
from ..errors import DimensionError, InfeasibleAttenuationError, InvalidValueError
from ..estimation.inversion_ude import InversionUDE
from ..linalg import is_schur_stable, solve_dare
from ..linalg.game_riccati import GameDareSolution, solve_game_dare
from ..models.linear import LinearSystem
from .controller import ModelBasedController, StateReconstruction
from .dc_gain import zero_dc_gain_outputs
from .json_values import eigenvalues_json, matrix_json
from .prestabilize import Prestabilization, prestabilizing_gain
from .weights import TrackingWeights, tracking_weights

GAMMA_SEARCH_RANGE = (1e-6, 1e8)
"""Range in which the critical gamma is searched."""


@dataclass(frozen=True, eq=False)
class MinimaxTracker:
    """Result of :func:`design_minimax_tracker`: gains (read-only), gammas and diagnostics."""

    system: LinearSystem
    weights: TrackingWeights
    R_d: FloatArray
    gamma: float
    gamma_critical: float
    K_x1: FloatArray
    Phi: FloatArray
    F: FloatArray
    F_pinv: FloatArray
    B_d: FloatArray
    P: FloatArray
    K_x2: FloatArray
    S1: FloatArray
    S2: FloatArray
    K_S2: FloatArray
    K_x: FloatArray
    K_r: FloatArray
    K_d: FloatArray
    game_dare_residual: float
    closed_loop_eigenvalues: ComplexArray
    """Eigenvalues of ``A - B K_x`` (the control-only loop with a perfect estimate)."""
    zero_dc_gain_outputs: tuple[str, ...] = ()
    """Tracked outputs with zero DC gain (zero columns of ``K_r``; see :mod:`uavtrack.design.dc_gain`)."""

    @property
    def dt(self) -> float | None:
        """Sample time of the design model."""
        return self.system.dt

    def control(self, x_hat: FloatArray, ref_now: FloatArray, ref_next: FloatArray, d_hat: FloatArray) -> FloatArray:
        """Control law eq. 3.22 (broadcast over leading axes)."""
        return (-x_hat @ self.K_x.T - (ref_next - ref_now) @ self.K_S2.T + ref_next @ self.K_r.T
                + d_hat @ self.K_d.T)

    def steady_state(self, reference: ArrayLike, disturbance: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Closed-loop steady state ``(x_ss, u_ss)`` for constant ``r`` and ``d`` with a perfect estimate."""
        r = np.atleast_1d(np.asarray(reference, dtype=float))
        d = np.atleast_1d(np.asarray(disturbance, dtype=float))
        if r.shape != (self.system.p,) or d.shape != (self.system.q,):
            raise DimensionError(f"reference must be ({self.system.p},) and disturbance ({self.system.q},); "
                                 f"got {r.shape} and {d.shape}")
        A, B, G = self.system.A, self.system.B, self.system.G
        u_ff = r @ self.K_r.T + d @ self.K_d.T
        x_ss = np.linalg.solve(np.eye(self.system.n) - A + B @ self.K_x, B @ u_ff + G @ d)
        return x_ss, u_ff - x_ss @ self.K_x.T

    def gains(self) -> dict[str, FloatArray]:
        """Every gain by name (for JSON)."""
        return {"K_x1": self.K_x1, "K_x": self.K_x, "K_S2": self.K_S2, "K_r": self.K_r, "K_d": self.K_d,
                "R_d": self.R_d, "G": self.system.G}

    def to_json(self) -> dict[str, Any]:
        """The weights, gains, gammas and diagnostics as plain JSON types (what :func:`json.dumps` writes).

        Returns
        -------
        dict
            ``Q1``, ``Q2``, ``R``, ``K_x1``, ``K_x``, ``K_S2``, ``K_r`` as nested lists (rows),
            ``dare_residual`` (the game DARE's, float), ``K_d``, ``gamma``, ``gamma_critical``, the
            disturbance input ``G`` and weight ``R_d``, and ``closed_loop_eigenvalues`` as ``[real, imag]``
            pairs (:mod:`uavtrack.design.json_values`); ``uavtrack design minimax`` writes this mapping.

        Examples
        --------
        >>> import json
        >>> import numpy as np
        >>> from uavtrack.design import PolePlacement
        >>> from uavtrack.design.minimax import design_minimax_tracker
        >>> from uavtrack.models.ultrastick import design_model
        >>> tracker = design_minimax_tracker(
        ...     design_model(), Q1=[0.003, 0, 0, 0, 0, 0, 0, 0], Q2=[8.0, 0.1], R=[7000.0, 130.0], R_d=np.ones(4),
        ...     prestabilize=PolePlacement(poles=(0.22, 0.37, 0.45, 0.49, 0.55, 0.56, 0.79, 0.86)),
        ...     gamma_factor=10.0)
        >>> data = json.loads(json.dumps(tracker.to_json()))
        >>> data["gamma"] == tracker.gamma and bool(np.array_equal(data["K_d"], tracker.K_d))
        True
        """
        w = self.weights
        return {"Q1": matrix_json(w.Q1), "Q2": matrix_json(w.Q2), "R": matrix_json(w.R),
                "K_x1": matrix_json(self.K_x1), "K_x": matrix_json(self.K_x), "K_S2": matrix_json(self.K_S2),
                "K_r": matrix_json(self.K_r), "dare_residual": float(self.game_dare_residual),
                "K_d": matrix_json(self.K_d), "gamma": float(self.gamma), "gamma_critical": float(self.gamma_critical),
                "G": matrix_json(self.system.G), "R_d": matrix_json(self.R_d),
                "closed_loop_eigenvalues": eigenvalues_json(self.closed_loop_eigenvalues)}

    @property
    def residuals(self) -> dict[str, float]:
        """The named Riccati residuals (:class:`~uavtrack.design.result.DesignResult`): ``{"game DARE": ...}``."""
        return {"game DARE": float(self.game_dare_residual)}

    @property
    def diagnostic_notes(self) -> tuple[str, ...]:
        """What ``uavtrack design`` prints before the residuals: the gamma used and the critical gamma."""
        return (f"gamma = {self.gamma:.6g} (critical {self.gamma_critical:.6g})",)

    def controller(self, estimator: InversionUDE | None = None, measured: tuple[int, ...] | None = None,
                   input_limits: ArrayLike | None = None, estimator_states: tuple[int, ...] = (0, 1),
                   name: str = "minimax") -> MinimaxController:
        """This design with a disturbance estimator on the controller protocol.

        ``estimator`` is required (the law cancels its estimate; :class:`InvalidValueError` without
        one); ``estimator_states`` are the design states the estimator measures (``p, r``).
        """
        if estimator is None:
            raise InvalidValueError(f"{name}: the minimax tracker needs a disturbance estimator (estimator=...)")
        indices = tuple(range(self.system.n)) if measured is None else tuple(measured)
        limits = None if input_limits is None else np.asarray(input_limits, dtype=float)
        if estimator.q != self.system.q:
            raise DimensionError(f"estimator estimates {estimator.q} disturbances; the design has q = {self.system.q}")
        reconstruction = StateReconstruction(self.system.A, self.system.B, indices, self.system.G)
        return MinimaxController(self, estimator, reconstruction,
                                 tuple(estimator_states), limits, name)


class MinimaxController(ModelBasedController):
    """Eq. 3.22 with the UDE estimate; memory ``[Padé, washout, estimator memory]``."""

    def __init__(self, design: MinimaxTracker, estimator: InversionUDE, reconstruction: StateReconstruction,
                 estimator_states: tuple[int, ...], input_limits: FloatArray | None, name: str) -> None:
        super().__init__(reconstruction, input_limits, name)
        self.design = design
        self.estimator = estimator
        self.estimator_states = np.array(estimator_states, dtype=int)
        self.extra_dim = estimator.memory_size
        self.extra_states = estimator.n + estimator.q
        self.extra_description = (f"{estimator.n} UDE + {estimator.q} low-pass (+ a {estimator.input_delay + 1}-sample "
                                  "command buffer)")

    def observe(self, x_hat: FloatArray, extra: FloatArray) -> FloatArray:
        """The UDE update with the measured ``p, r``."""
        return self.estimator.update(extra, x_hat[..., self.estimator_states])

    def law(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray) -> FloatArray:
        """Eq. 3.22 with the current estimate."""
        return self.design.control(x_hat, ref_now, ref_next, self.estimator.estimate(extra))

    def update_extra(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray,
                     demand: FloatArray, u: FloatArray) -> FloatArray:
        """Record the command that was sent."""
        return self.estimator.push(extra, u)

    def disturbance_estimate(self, extra: FloatArray) -> FloatArray:
        """The washout state is driven by ``r``, which the disturbance moves within a sample."""
        return self.estimator.estimate(extra)


def _game_gains(Phi: FloatArray, B: FloatArray, B_d: FloatArray, Q: FloatArray, R_u: FloatArray, R_d: FloatArray,
                gamma: float) -> GameDareSolution | str:
    solution, reason = solve_game_dare(Phi, B, B_d, Q, R_u, R_d, gamma)
    return solution if solution is not None else reason


def critical_gamma(Phi: FloatArray, B: FloatArray, B_d: FloatArray, Q: FloatArray, R_u: FloatArray,
                   R_d: FloatArray, *, rtol: float = 1e-3) -> float:
    """Smallest gamma (to ``rtol``) with a valid game-DARE solution, by bisection on a log scale."""
    low, high = GAMMA_SEARCH_RANGE

    def valid(gamma: float) -> bool:
        return isinstance(_game_gains(Phi, B, B_d, Q, R_u, R_d, gamma), GameDareSolution)

    at_high = _game_gains(Phi, B, B_d, Q, R_u, R_d, high)
    if not isinstance(at_high, GameDareSolution):
        raise InfeasibleAttenuationError(
            f"no valid game-DARE solution even at gamma = {high:g} ({at_high}); check that (Phi, B) is stabilizable "
            "and the weights"
        )
    if valid(low):
        return low
    while high / low > 1.0 + rtol:
        middle = math.sqrt(low * high)
        if valid(middle):
            high = middle
        else:
            low = middle
    return high


def design_minimax_tracker(
    system: LinearSystem,
    *,
    Q1: ArrayLike,
    Q2: ArrayLike,
    R: ArrayLike,
    R_d: ArrayLike,
    prestabilize: Prestabilization,
    gamma: float | None = None,
    gamma_factor: float = 2.0,
    gamma_rtol: float = 1e-3,
) -> MinimaxTracker:
    """Design the LQ minimax tracker with disturbance cancellation (thesis eqs. 3.10-3.22).

    See docs/theory/minimax-tracker.md (game DARE, gamma iteration, disturbance cancellation).

    Parameters
    ----------
    system : LinearSystem
        Discrete design model (``dt`` set) with ``n`` states, ``m`` inputs, disturbance input ``G`` of
        shape ``(n, q)`` (``q >= 1``) and ``r <= m`` outputs ``C_r`` of shape ``(r, n)``.
    Q1 : array_like, shape (n, n) or (n,)
        PSD weight of the states outside ``y_r``, as in :func:`~uavtrack.design.design_lq_tracker`.
    Q2 : array_like, shape (r, r) or (r,)
        PD tracking-error weight.
    R : array_like, shape (m, m) or (m,)
        PD input weight ``R_u``.
    R_d : array_like, shape (2q, 2q) or (2q,)
        PD weight of the residual disturbance ``[dd; dd^]``; a vector is a diagonal.
    prestabilize : PrestabilizeLQR, PolePlacement or NoPrestabilization
        How ``K_x1`` is found.
    gamma : float or None, default None
        Fixed attenuation level; below the critical level raises :class:`InfeasibleAttenuationError`.
        ``None``: ``gamma_factor`` times the critical gamma found by bisection.
    gamma_factor : float, default 2.0
        Margin above the critical gamma (``>= 1``) when ``gamma`` is not given.
    gamma_rtol : float, default 1e-3
        Relative tolerance of the bisection.

    Returns
    -------
    MinimaxTracker
        Gains ``K_x`` ``(m, n)``, ``K_S2`` and ``K_r`` ``(m, r)``, ``K_d`` ``(m, q)`` of eq. 3.22, the
        gamma used, the critical gamma and the diagnostics.

    Raises
    ------
    DimensionError, InvalidValueError
        Bad shapes or weights, ``r > m``, no disturbance input, tracked outputs that all have zero
        DC gain (``K_r`` would be 0).
    RiccatiError
        The LQ limit of the game (``gamma -> infinity``) has no valid stabilizing solution, or ``R``
        is lost to rounding next to ``B^T P B`` (the message names ``R`` and the numbers).
    InfeasibleAttenuationError
        ``gamma`` below the critical level, or no valid game solution at any searched gamma.

    Examples
    --------
    The Ultrastick design model (thesis eq. 1.7) with roll and yaw disturbance torques, gamma ten
    times the critical level:

    >>> import numpy as np
    >>> from uavtrack.design import PolePlacement
    >>> from uavtrack.design.minimax import design_minimax_tracker
    >>> from uavtrack.models.ultrastick import design_model
    >>> model = design_model()
    >>> tracker = design_minimax_tracker(
    ...     model, Q1=[0.003, 0, 0, 0, 0, 0, 0, 0], Q2=[8.0, 0.1], R=[7000.0, 130.0], R_d=np.ones(4),
    ...     prestabilize=PolePlacement(poles=(0.22, 0.37, 0.45, 0.49, 0.55, 0.56, 0.79, 0.86)),
    ...     gamma_factor=10.0)
    >>> tracker.K_d.shape  # (m, q)
    (2, 2)
    >>> round(tracker.gamma / tracker.gamma_critical, 9)
    10.0
    >>> bool(np.all(np.abs(tracker.closed_loop_eigenvalues) < 1.0))  # Schur stable
    True
    >>> bool(tracker.game_dare_residual < 1e-9)
    True

    A constant disturbance, perfectly estimated, leaves no steady-state roll error:

    >>> x_ss, u_ss = tracker.steady_state([np.deg2rad(20.0), 0.0], [0.05, 0.01])
    >>> round(float(np.rad2deg(model.C[0] @ x_ss)), 9)
    20.0
    """
    if not isinstance(system, LinearSystem) or not system.is_discrete:
        raise InvalidValueError("system must be a discrete LinearSystem (dt set)")
    n, m, r, q = system.n, system.m, system.p, system.q
    if q < 1:
        raise DimensionError("system must have a disturbance input G (q >= 1) for the minimax tracker")
    if r > m:
        raise DimensionError(f"system has r = {r} tracked outputs but only m = {m} inputs (r > m)")
    weights = tracking_weights(system.C, m, Q1=Q1, Q2=Q2, R=R)
    W_d = weight_matrix("R_d", R_d, 2 * q, f"(2q, 2q) = ({2 * q}, {2 * q}) for q = {q} disturbances", definite=True)
    factor = positive_scalar("gamma_factor", gamma_factor)
    if factor < 1.0:
        raise InvalidValueError(f"gamma_factor must be >= 1 (a margin above the critical gamma); got {gamma_factor}")
    A, B, G, C_r = system.A, system.B, system.G, system.C
    K_x1 = prestabilizing_gain(A, B, prestabilize)
    Phi = A - B @ K_x1
    if not is_schur_stable(Phi):
        raise InvalidValueError("prestabilize did not give a Schur-stable A - B K_x1")
    resolvent = np.linalg.inv(np.eye(n) - Phi)
    F = C_r @ resolvent @ B
    zero_gain = zero_dc_gain_outputs(F, C_r, resolvent @ B, B, system.output_names)
    B_pinv = np.linalg.pinv(B, rcond=RANK_RTOL)
    M_B = np.eye(n) - B @ B_pinv
    B_d = np.hstack([G, -B @ B_pinv @ G])
    Q, R_u = weights.Q, weights.R
    # the game tends to the LQ problem as gamma grows: solve that first, so that a DARE without a valid
    # solution or an input weight lost to rounding is reported as such (naming R), not as an attenuation level
    solve_dare(Phi, B, Q, R_u, what="the centred tracking DARE (the game's gamma -> infinity limit)", C_r=C_r,
               Q1=weights.Q1, Q2=weights.Q2, state_names=system.state_names)
    critical = critical_gamma(Phi, B, B_d, Q, R_u, W_d, rtol=positive_scalar("gamma_rtol", gamma_rtol))
    used = factor * critical if gamma is None else positive_scalar("gamma", gamma)
    solved = _game_gains(Phi, B, B_d, Q, R_u, W_d, used)
    if not isinstance(solved, GameDareSolution):
        raise InfeasibleAttenuationError(
            f"gamma = {used:.6g} is below the achievable level (critical gamma {critical:.6g}: {solved}); "
            "raise gamma or leave it to the bisection"
        )
    P, K_x2 = solved.P, solved.K_x2
    B_bar = np.hstack([B, B_d])
    R_bar = np.block([[R_u, np.zeros((m, 2 * q))], [np.zeros((2 * q, m)), -used**2 * W_d]])
    # R_bar^-1 B_bar^T M2 = (R_bar + B_bar^T P B_bar)^-1 B_bar^T and, by Woodbury,
    # M2 = (I + P B_bar R_bar^-1 B_bar^T)^-1 = I - P B_bar (R_bar + B_bar^T P B_bar)^-1 B_bar^T: no R_bar^-1
    RinvBtM2 = np.linalg.solve(R_bar + B_bar.T @ P @ B_bar, B_bar.T)
    M2 = np.eye(n) - P @ B_bar @ RinvBtM2
    N = Phi.T @ M2
    QH = Q @ weights.H
    I_minus_N = np.eye(n) - N
    S2 = -np.linalg.solve(I_minus_N @ I_minus_N, N @ QH)
    S1 = QH + N @ S2
    K_S2 = RinvBtM2[:m] @ S2  # the first m rows: R_u^-1 B^T M2 (R_bar is block diagonal)
    F_pinv = np.linalg.pinv(F, rcond=RANK_RTOL)
    K_r = (K_x2 @ resolvent @ B + np.eye(m)) @ F_pinv
    leak = resolvent @ M_B @ G
    K_d = K_x2 @ leak - K_x2 @ resolvent @ B @ F_pinv @ C_r @ leak - F_pinv @ C_r @ leak - B_pinv @ G
    K_x = K_x1 + K_x2
    arrays = {"K_x1": K_x1, "Phi": Phi, "F": F, "F_pinv": F_pinv, "B_d": B_d, "P": P, "K_x2": K_x2, "S1": S1,
              "S2": S2, "K_S2": K_S2, "K_x": K_x, "K_r": K_r, "K_d": K_d}
    return MinimaxTracker(system=system, weights=weights, R_d=readonly(W_d), gamma=used, gamma_critical=critical,
                          **{k: readonly(v) for k, v in arrays.items()}, game_dare_residual=solved.residual,
                          closed_loop_eigenvalues=readonly(np.linalg.eigvals(A - B @ K_x)),
                          zero_dc_gain_outputs=zero_gain)
