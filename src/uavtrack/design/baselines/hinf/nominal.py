"""The nominal H-infinity roll tracker: :func:`design_hinf`, its result and its controller."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ...._types import FloatArray
from ...._validation import readonly
from ....errors import DimensionError, InvalidValueError
from ....models.linear import LinearSystem
from ...controller import saturate
from ...json_values import GainsJson
from ...result import no_estimator
from .plant import _generalized_plant, _validate_system
from .result import HinfSynthesisResult, synthesis_fields
from .search import _search_settings, _synthesize_and_reduce
from .synthesis import _import_slycot
from .weights import DEFAULT_WEIGHTS, DEFAULT_WN, DEFAULT_WU, _hinf_weights


@dataclass(frozen=True, eq=False)
class HinfDesign(HinfSynthesisResult, GainsJson):
    """Result of :func:`design_hinf`: the (reduced) central controller and its diagnostics.

    The controller is ``xk[k+1] = Ak xk[k] + Bk y[k]``, ``u[k] = Ck xk[k] + Dk y[k]`` with
    ``y = [phi_ref, p, r, phi]`` (:data:`MEASUREMENT_NAMES`); all arrays are read-only.
    """

    def gains(self) -> dict[str, FloatArray]:
        """Controller matrices, gamma, norms and weights as real arrays (for JSON output)."""
        return self._synthesis_gains()


    def controller(self, measured: tuple[int, ...] | None = None, input_limits: ArrayLike | None = None,
                   name: str = "hinf", estimator: None = None) -> HinfController:
        """This design on the controller protocol.

        Parameters
        ----------
        measured
            Design-state indices of the measurement ``[p, r, phi]``, e.g. ``(0, 1, 2)`` for the
            Ultrastick design model; must equal the indices the design used (:attr:`measured`;
            ``None`` takes them). The measurement handed to :meth:`HinfController.step` holds those
            states in that order. The Padé and washout states are not reconstructed: the
            controller's own state replaces them.
        input_limits
            ``(2,)`` symmetric limits; the command is clipped to them (no anti-windup: the weights
            are tuned so that the roll doublet does not saturate).
        name
            Controller id.
        estimator
            Must be ``None``: the nominal design runs no disturbance estimator.
        """
        no_estimator(name, estimator)
        if measured is not None and tuple(int(i) for i in measured) != self.measured:
            raise InvalidValueError(
                f"measured must be the state indices the design used for [p, r, phi], {self.measured}; "
                f"got {tuple(measured)}"
            )
        limits = None
        if input_limits is not None:
            limits = np.asarray(input_limits, dtype=float)
            if limits.shape != (self.Ck.shape[0],) or not np.all(np.isfinite(limits)) or np.any(limits <= 0):
                raise InvalidValueError(
                    f"input_limits must be {self.Ck.shape[0]} finite positive limits; got {input_limits!r}"
                )
        return HinfController(self, limits, name)


class HinfController:
    """An :class:`HinfDesign` on the controller protocol; memory = the controller state ``(*batch, order)``.

    ``step`` feeds ``y = [ref_next[..., 0], measurement]`` (``measurement = [p, r, phi]``) to the
    controller; ``ref_now`` and the yaw reference are not used (``r_bar`` is regulated to zero).
    """

    def __init__(self, design: HinfDesign, input_limits: FloatArray | None, name: str) -> None:
        self.design = design
        self.input_limits = input_limits
        self.name = name
        self._Ak_T = np.array(design.Ak.T)
        self._Bk_T = np.array(design.Bk.T)
        self._Ck_T = np.array(design.Ck.T)
        self._Dk_T = np.array(design.Dk.T)

    @property
    def state_dim(self) -> int:
        """Controller order."""
        return int(self.design.order)

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """Zero controller state."""
        return np.zeros((*batch_shape, self.state_dim))

    def step(self, memory: FloatArray, measurement: FloatArray, ref_now: FloatArray,
             ref_next: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``u = Ck xk + Dk y``, ``xk+ = Ak xk + Bk y`` with ``y = [phi_ref[k+1], p, r, phi]``; clip ``u``."""
        measurement = np.asarray(measurement, dtype=float)
        if measurement.shape[-1] != 3:
            raise DimensionError(f"measurement must hold [p, r, phi] (3 entries); got shape {measurement.shape}")
        reference = np.asarray(ref_next, dtype=float)[..., :1]
        shape = np.broadcast_shapes(memory.shape[:-1], measurement.shape[:-1], reference.shape[:-1])
        y = np.concatenate([np.broadcast_to(reference, (*shape, 1)), np.broadcast_to(measurement, (*shape, 3))],
                           axis=-1)
        u = memory @ self._Ck_T + y @ self._Dk_T
        memory_next = memory @ self._Ak_T + y @ self._Bk_T
        return saturate(u, self.input_limits), memory_next


def design_hinf(
    system: LinearSystem,
    *,
    tau: float = DEFAULT_WEIGHTS["tau"],
    We1_gain: float = DEFAULT_WEIGHTS["We1_gain"],
    We1_zero: float = DEFAULT_WEIGHTS["We1_zero"],
    We1_pole: float = DEFAULT_WEIGHTS["We1_pole"],
    We2_gain: float = DEFAULT_WEIGHTS["We2_gain"],
    Wp: float = DEFAULT_WEIGHTS["Wp"],
    Wu: ArrayLike = DEFAULT_WU,
    Wn: ArrayLike = DEFAULT_WN,
    Wd: float = DEFAULT_WEIGHTS["Wd"],
    measured: tuple[int, ...] = (0, 1, 2),
    gamma: float | None = None,
    gamma_tol: float = 1e-3,
    gamma_backoff: float = 1.0,
    reduce_to: int | None = 4,
    max_norm_increase: float = 0.1,
) -> HinfDesign:
    """Design the discrete H-infinity roll tracker (thesis Section 2.5; docs/theory/baseline-controllers.md).

    The generalized plant (package docstring) puts the ideal model ``T_ry = 1 / (tau s + 1)`` and the
    weights around the design model; ``sb10dd`` gives the central controller of inputs
    ``y = [phi_ref, p, r, phi]`` (:data:`MEASUREMENT_NAMES`) and outputs the two surface commands.

    Parameters
    ----------
    system
        Discrete design model with the states ``[p, r, phi]`` at ``measured`` (the 8-state
        :func:`~uavtrack.models.ultrastick.design_model`, Padé delay and washout included), inputs
        the two surface commands and outputs ``C_r`` for ``[phi, r_bar]``.
    tau
        Time constant [s] of the ideal roll response.
    We1_gain, We1_zero, We1_pole
        Roll-error weight ``We1_gain (s / We1_zero + 1) / (s / We1_pole + 1)`` (zero and pole in
        rad/s, ``We1_pole < We1_zero`` for a low-pass).
    We2_gain
        Weight of ``r_bar`` [1 / (rad/s)] (yaw damping).
    Wp
        Weight of the roll rate ``p`` (a roll-rate limiter); may be zero.
    Wu
        Weights of ``[delta_a_cmd, delta_r_cmd]`` (scalar or ``(2,)``, positive).
    Wn
        Sensor-noise weights of the measured ``[p, r, phi]`` (scalar or ``(3,)``, positive).
    Wd
        Weight of an input disturbance on both surface commands (positive: it makes the roll
        integrator visible to ``w``, assumption A4 of ``sb10dd``).
    measured
        Indices of ``[p, r, phi]`` among the system states.
    gamma
        Synthesize at this level instead of bisecting (raises when it is not achievable).
    gamma_tol
        Relative width ``gamma_hi / gamma_lo - 1`` at which the bisection stops.
    gamma_backoff
        Factor ``>= 1`` applied to the bisection result before the final synthesis (a controller a
        little above the optimum is better conditioned); ignored when ``gamma`` is given.
    reduce_to
        Target order of the balanced truncation (``None``: keep the full controller). Orders
        ``reduce_to, reduce_to + 1, ...`` are tried until the reduced closed loop is stable and its
        norm is within ``max_norm_increase`` of the full one.
    max_norm_increase
        Allowed relative growth of the closed-loop H-infinity norm through the reduction.

    Returns
    -------
    HinfDesign

    Raises
    ------
    ImportError
        slycot is not installed (``pip install uavtrack[robust]``).
    InvalidValueError, DimensionError
        A continuous or non-``LinearSystem`` model, other than 2 inputs or 2 outputs, bad
        ``measured``, non-positive ``tau``, negative or non-finite weights, bad search settings.
    InfeasibleAttenuationError
        The given ``gamma`` is not achievable, or no stabilizing controller exists for these weights.
    """
    system, indices = _validate_system(system, measured)
    weights = _hinf_weights(tau, We1_gain, We1_zero, We1_pole, We2_gain, Wp, Wu, Wn, Wd)
    search = _search_settings(gamma, gamma_tol, gamma_backoff, reduce_to, max_norm_increase)

    slycot = _import_slycot()
    plant = _generalized_plant(system, weights, indices)
    result = _synthesize_and_reduce(slycot, plant, search)
    Ak, Bk, Ck, Dk = result.controller
    n = system.n
    select = np.zeros((3, n))
    for row, state in enumerate(indices):
        select[row, state] = 1.0
    Dy, By = Dk[:, 1:], Bk[:, 1:]
    A_design = np.block([[system.A + system.B @ Dy @ select, system.B @ Ck], [By @ select, Ak]])
    return HinfDesign(system=system, weights=weights, measured=indices,
                      closed_loop_eigenvalues=readonly(np.linalg.eigvals(A_design)), **synthesis_fields(result, plant))
