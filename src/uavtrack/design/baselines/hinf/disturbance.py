"""The H-infinity roll tracker of the disturbance runs (thesis Section 3.4; docs/theory/baseline-controllers.md):
:func:`design_hinf_disturbance`, its result and its controller with the inversion UDE."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ...._types import FloatArray
from ...._validation import readonly
from ....errors import DimensionError, InvalidValueError
from ....estimation.inversion_ude import InversionUDE, design_inversion_ude
from ....models.linear import LinearSystem
from ....models.ultrastick import INPUT_DELAY_STEPS, NOMINAL, lateral_model
from ...controller import saturate
from ...json_values import GainsJson
from .plant import _disturbance_plant, _validate_system
from .result import HinfSynthesisResult, synthesis_fields
from .search import _search_settings, _synthesize_and_reduce
from .synthesis import _import_slycot
from .weights import (
    DEFAULT_WD_SHAPE,
    DEFAULT_WN_D,
    DISTURBANCE_DEFAULT_WEIGHTS,
    DISTURBANCE_DEFAULT_WN,
    DISTURBANCE_DEFAULT_WU,
    _hinf_weights,
    _shape_weights,
    _weight_vector,
)


@dataclass(frozen=True, eq=False)
class HinfDisturbanceDesign(HinfSynthesisResult, GainsJson):
    """Result of :func:`design_hinf_disturbance`: the (reduced) central controller, the UDE and diagnostics.

    The controller is ``xk[k+1] = Ak xk[k] + Bk y[k]``, ``u[k] = Ck xk[k] + Dk y[k]`` with
    ``y = [phi_ref, p, r, phi, d^_L, d^_N]`` (:data:`DISTURBANCE_MEASUREMENT_NAMES`); all arrays are
    read-only.
    """

    Wd_shape: tuple[float, float]
    """``(gain [N m], corner [rad/s])`` of the low-pass ``W_d`` shaping both torque disturbances."""
    Wn_d: FloatArray
    """``(2,)`` noise weights [N m] of the estimate ``d^`` as a measurement."""
    estimator: InversionUDE
    """The inversion UDE that supplies ``d^`` (its low-pass pole is part of the generalized plant);
    ``closed_loop_eigenvalues`` are those of the design model with the controller as it runs on the
    protocol, fed by this UDE (``[x, xk, y_prev, command buffer, d^]``)."""

    def gains(self) -> dict[str, FloatArray]:
        """Controller matrices, gamma, norms and weights as real arrays (for JSON output)."""
        return {**self._synthesis_gains(), "weight_Wd_shape": np.array(self.Wd_shape),
                "weight_Wn_d": np.array(self.Wn_d), "ude_lowpass_pole": np.array(self.estimator.lowpass_pole),
                "ude_input_delay": np.array(self.estimator.input_delay)}


    def controller(self, estimator: InversionUDE | None = None, measured: tuple[int, ...] | None = None,
                   input_limits: ArrayLike | None = None, name: str = "hinf") -> HinfDisturbanceController:
        """This design with its disturbance estimator on the controller protocol.

        Parameters
        ----------
        estimator
            The inversion UDE that supplies ``d^`` (``None``: :attr:`estimator`, the one the synthesis
            modelled). Another one must estimate 2 disturbances of 2 inputs from 2 states at the same
            sample time; the closed-loop diagnostics of this design refer to :attr:`estimator`.
        measured
            Design-state indices of the measurement ``[p, r, phi]``; must equal :attr:`measured`
            (``None`` takes them). The UDE uses the first two entries, ``p`` and ``r``.
        input_limits
            ``(2,)`` symmetric limits; the command is clipped to them and the clipped command is what
            the UDE records, so pass the plant's limits (no anti-windup: the weights are tuned so that
            the disturbed roll doublet does not saturate).
        name
            Controller id.
        """
        if measured is not None and tuple(int(i) for i in measured) != self.measured:
            raise InvalidValueError(
                f"measured must be the state indices the design used for [p, r, phi], {self.measured}; "
                f"got {tuple(measured)}"
            )
        ude = self.estimator if estimator is None else _validate_estimator(estimator, self.dt)
        limits = None
        if input_limits is not None:
            limits = np.asarray(input_limits, dtype=float)
            if limits.shape != (self.Ck.shape[0],) or not np.all(np.isfinite(limits)) or np.any(limits <= 0):
                raise InvalidValueError(
                    f"input_limits must be {self.Ck.shape[0]} finite positive limits; got {input_limits!r}"
                )
        return HinfDisturbanceController(self, ude, limits, name)


class HinfDisturbanceController:
    """An :class:`HinfDisturbanceDesign` with its UDE on the controller protocol.

    Memory ``(*batch, order + estimator.memory_size)``: the H-infinity controller state, then the UDE
    memory ``[y_prev (2), command buffer ((delay + 1) x 2), d^ (2)]``. Each ``step`` (measurement
    ``[p, r, phi]``):

    1. the UDE update with the measured ``[p, r]`` gives ``d^[k]``;
    2. ``y = [ref_next[..., 0], p, r, phi, d^_L, d^_N]``, ``u = Ck xk + Dk y``, ``xk+ = Ak xk + Bk y``;
    3. ``u`` is clipped to the input limits and pushed into the UDE's command buffer.

    ``ref_now`` and the yaw reference are not used (``r_bar`` is regulated to zero). :attr:`state_dim`
    counts the controller order, the UDE's 2 model states and its 2 low-pass states; the command buffer
    is a delay line of the known input delay (stored, not counted).
    """

    def __init__(self, design: HinfDisturbanceDesign, estimator: InversionUDE, input_limits: FloatArray | None,
                 name: str) -> None:
        self.design = design
        self.estimator = estimator
        self.input_limits = input_limits
        self.name = name
        self._order = int(design.order)
        self._Ak_T = np.array(design.Ak.T)
        self._Bk_T = np.array(design.Bk.T)
        self._Ck_T = np.array(design.Ck.T)
        self._Dk_T = np.array(design.Dk.T)

    @property
    def state_dim(self) -> int:
        """Controller order + UDE states (``n`` model + ``q`` low-pass)."""
        return self._order + self.estimator.n + self.estimator.q

    @property
    def state_description(self) -> str:
        """What the controller's states are (thesis Tables 2.2, 3.2)."""
        ude = self.estimator
        return (f"{self._order} H-infinity + {ude.n} UDE + {ude.q} low-pass (+ a {ude.input_delay + 1}-sample "
                "command buffer, a delay line)")

    @property
    def memory_size(self) -> int:
        """Width of the memory (controller state and the whole UDE memory)."""
        return self._order + self.estimator.memory_size

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """Zero controller state and zero UDE history."""
        return np.zeros((*batch_shape, self.memory_size))

    def step(self, memory: FloatArray, measurement: FloatArray, ref_now: FloatArray,
             ref_next: FloatArray) -> tuple[FloatArray, FloatArray]:
        """UDE update, ``u = Ck xk + Dk y`` with ``y = [phi_ref[k+1], p, r, phi, d^]``, clip, record ``u``."""
        memory = np.asarray(memory, dtype=float)
        measurement = np.asarray(measurement, dtype=float)
        if measurement.shape[-1] != 3:
            raise DimensionError(f"measurement must hold [p, r, phi] (3 entries); got shape {measurement.shape}")
        if memory.shape[-1] != self.memory_size:
            raise DimensionError(f"memory must have {self.memory_size} entries (controller state and UDE memory); "
                                 f"got shape {memory.shape}")
        reference = np.asarray(ref_next, dtype=float)[..., :1]
        shape = np.broadcast_shapes(memory.shape[:-1], measurement.shape[:-1], reference.shape[:-1])
        memory = np.broadcast_to(memory, (*shape, self.memory_size))
        measurement = np.broadcast_to(measurement, (*shape, 3))
        xk, ude = memory[..., : self._order], memory[..., self._order :]
        ude = self.estimator.update(ude, measurement[..., :2])
        y = np.concatenate([np.broadcast_to(reference, (*shape, 1)), measurement, self.estimator.estimate(ude)],
                           axis=-1)
        u = saturate(xk @ self._Ck_T + y @ self._Dk_T, self.input_limits)
        xk_next = xk @ self._Ak_T + y @ self._Bk_T
        return u, np.concatenate([xk_next, self.estimator.push(ude, u)], axis=-1)


def _validate_estimator(estimator: object, dt: float) -> InversionUDE:
    if not isinstance(estimator, InversionUDE):
        raise InvalidValueError(
            f"estimator must be an InversionUDE (design_inversion_ude); got {type(estimator).__name__}"
        )
    if (estimator.n, estimator.m, estimator.q) != (2, 2, 2):
        raise DimensionError(
            "estimator must estimate q = 2 torques [d_L, d_N] from the 2 states [p, r] with the m = 2 surface "
            f"commands; got n = {estimator.n}, m = {estimator.m}, q = {estimator.q}"
        )
    if abs(estimator.dt - dt) > 1e-12 * dt:
        raise InvalidValueError(f"estimator must run at the design's sample time {dt}; got dt = {estimator.dt}")
    return estimator


def _protocol_loop(system: LinearSystem, measured: tuple[int, int, int], estimator: InversionUDE,
                   Ak: FloatArray, Bk: FloatArray, Ck: FloatArray, Dk: FloatArray) -> FloatArray:
    """State matrix of ``system`` in feedback with :class:`HinfDisturbanceController` (no limits, zero reference).

    State ``[x, xk, y_prev, command buffer (oldest first), d^]``, as the controller's memory.
    """
    n, nk, m = system.n, Ak.shape[0], system.m
    ne, q, width = estimator.n, estimator.q, estimator.buffer_size
    N = n + nk + estimator.memory_size
    ix, ik = slice(0, n), slice(n, n + nk)
    iy, ib = slice(n + nk, n + nk + ne), slice(n + nk + ne, n + nk + ne + width)
    idf = slice(n + nk + ne + width, N)

    def rows(block: slice, height: int) -> FloatArray:
        M = np.zeros((height, N))
        M[:, block] = np.eye(height)
        return M

    S3 = np.zeros((3, N))
    for row, state in enumerate(measured):
        S3[row, state] = 1.0
    S2 = S3[:2]
    oldest = rows(ib, width)[:m]
    d_raw = estimator.G_inv @ (S2 - estimator.Phi @ rows(iy, ne) - estimator.B @ oldest)
    d_hat = estimator.lowpass_pole * rows(idf, q) + (1.0 - estimator.lowpass_pole) * d_raw
    y_meas = np.vstack([S3, d_hat])  # y without phi_ref (zero)
    u = Ck @ rows(ik, nk) + Dk[:, 1:] @ y_meas
    buffer_next = np.vstack([rows(ib, width)[m:], u])
    return np.vstack([system.A @ rows(ix, n) + system.B @ u, Ak @ rows(ik, nk) + Bk[:, 1:] @ y_meas, S2,
                      buffer_next, d_hat])


def design_hinf_disturbance(
    system: LinearSystem,
    *,
    Wd_shape: tuple[float, float] = DEFAULT_WD_SHAPE,
    Wn_d: ArrayLike = DEFAULT_WN_D,
    estimator: InversionUDE | None = None,
    tau: float = DISTURBANCE_DEFAULT_WEIGHTS["tau"],
    We1_gain: float = DISTURBANCE_DEFAULT_WEIGHTS["We1_gain"],
    We1_zero: float = DISTURBANCE_DEFAULT_WEIGHTS["We1_zero"],
    We1_pole: float = DISTURBANCE_DEFAULT_WEIGHTS["We1_pole"],
    We2_gain: float = DISTURBANCE_DEFAULT_WEIGHTS["We2_gain"],
    Wp: float = DISTURBANCE_DEFAULT_WEIGHTS["Wp"],
    Wu: ArrayLike = DISTURBANCE_DEFAULT_WU,
    Wn: ArrayLike = DISTURBANCE_DEFAULT_WN,
    Wd: float = DISTURBANCE_DEFAULT_WEIGHTS["Wd"],
    measured: tuple[int, ...] = (0, 1, 2),
    gamma: float | None = None,
    gamma_tol: float = 1e-3,
    gamma_backoff: float = 1.0,
    reduce_to: int | None = 4,
    max_norm_increase: float = 0.1,
) -> HinfDisturbanceDesign:
    """Design the H-infinity roll tracker of the disturbance runs (thesis Section 3.4).

    The generalized plant of :func:`design_hinf` is extended (package docstring, "Disturbance
    variant") by the torques ``d = [d_L, d_N]``, shaped by the low-pass ``W_d`` and entering through
    the design model's ``G``, and by the UDE estimate ``d^`` as an extra measurement; the controller's
    inputs are ``[phi_ref, p, r, phi, d^_L, d^_N]`` (:data:`DISTURBANCE_MEASUREMENT_NAMES`). Gamma by
    the same verified-stable bisection, reduction by the same balanced truncation.

    Parameters
    ----------
    system
        Discrete design model as for :func:`design_hinf`, with the torque input ``G`` of ``[d_L, d_N]``
        (``q = 2``, e.g. :func:`~uavtrack.models.ultrastick.design_model`).
    Wd_shape
        ``(gain [N m], corner [rad/s])`` of ``W_d(s) = gain / (s / corner + 1)`` (ZOH-discretized),
        the same for both torques: the size and bandwidth of the disturbances the controller rejects.
    Wn_d
        Noise weights [N m] of the estimates ``[d^_L, d^_N]`` (scalar or ``(2,)``, positive): smaller
        trusts the estimate more.
    estimator
        The inversion UDE that will supply ``d^`` (its low-pass pole enters the generalized plant).
        ``None``: :func:`~uavtrack.estimation.inversion_ude.design_inversion_ude` on ``[p, r]`` of the
        nominal 3-state model at the system's sample time, with the known 5-sample input delay and the
        0.32 s low-pass. Must have ``n = m = q = 2`` and the system's sample time.
    tau, We1_gain, We1_zero, We1_pole, We2_gain, Wp, Wu, Wn, Wd
        As in :func:`design_hinf` (defaults :data:`DISTURBANCE_DEFAULT_WEIGHTS`,
        :data:`DISTURBANCE_DEFAULT_WU`, :data:`DISTURBANCE_DEFAULT_WN`).
    measured, gamma, gamma_tol, gamma_backoff, reduce_to, max_norm_increase
        As in :func:`design_hinf`.

    Returns
    -------
    HinfDisturbanceDesign

    Raises
    ------
    ImportError
        slycot is not installed (``pip install uavtrack[robust]``), the same message as :func:`design_hinf`.
    InvalidValueError, DimensionError
        As :func:`design_hinf`; also a system without 2 disturbance inputs, a ``Wd_shape`` that is not
        a pair of positive numbers, bad ``Wn_d``, an ``estimator`` that is not a fitting
        :class:`~uavtrack.estimation.inversion_ude.InversionUDE`.
    InfeasibleAttenuationError
        The given ``gamma`` is not achievable, or no stabilizing controller exists for these weights.
    """
    system, indices = _validate_system(system, measured)
    if system.q != 2:
        raise DimensionError(
            f"system must have q = 2 disturbance inputs (the torques [d_L, d_N] through G); got q = {system.q}"
        )
    weights = _hinf_weights(tau, We1_gain, We1_zero, We1_pole, We2_gain, Wp, Wu, Wn, Wd)
    shape = _shape_weights(Wd_shape)
    noise = readonly(_weight_vector("Wn_d", Wn_d, 2, "(d_hat_L, d_hat_N)", " (D21 must have full row rank)"))
    assert system.dt is not None  # checked by _validate_system
    if estimator is None:
        ude = design_inversion_ude(lateral_model(NOMINAL).discretize(float(system.dt)), measured=(0, 1),
                                   input_delay=INPUT_DELAY_STEPS)
    else:
        ude = _validate_estimator(estimator, float(system.dt))
    search = _search_settings(gamma, gamma_tol, gamma_backoff, reduce_to, max_norm_increase)

    slycot = _import_slycot()
    plant = _disturbance_plant(system, weights, indices, shape, noise, ude.lowpass_pole)
    result = _synthesize_and_reduce(slycot, plant, search)
    A_loop = _protocol_loop(system, indices, ude, *result.controller)
    return HinfDisturbanceDesign(system=system, weights=weights, measured=indices, Wd_shape=shape, Wn_d=noise,
                                 estimator=ude, closed_loop_eigenvalues=readonly(np.linalg.eigvals(A_loop)),
                                 **synthesis_fields(result, plant))
