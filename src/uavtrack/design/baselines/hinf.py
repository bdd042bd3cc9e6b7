"""Discrete H-infinity tracker through an ideal model (``baselines.md`` item 7, thesis Section 2.5).

The roll reference drives an ideal model ``T_ry = 1 / (tau s + 1)``; the weighted errors and
inputs form the performance output ``z`` of a discrete generalized plant built around the
augmented design model (Padé delay and washout included)::

    w = [phi_ref, W_d d_a, W_d d_r, W_n n_p, W_n n_r, W_n n_phi]      (exogenous inputs)
    z = [W_e1 (T_ry phi_ref - phi), W_e2 r_bar, W_p p, W_u1 u_a, W_u2 u_r]
    y = [phi_ref, p + W_n n_p, r + W_n n_r, phi + W_n n_phi]            (controller inputs)
    u = [delta_a_cmd, delta_r_cmd]

``W_e1(s) = k (s / w_z + 1) / (s / w_p + 1)`` is a low-pass error weight of the
``k (0.5 s + 1) / (5 s + 1)`` type (that one is ``w_z = 2``, ``w_p = 0.2`` rad/s), with its zero
near the open-loop bandwidth of about 2 rad/s; the tuned default is ``10 (s / 3.1 + 1) /
(s / 0.09 + 1)``, whose higher DC gain keeps the steady roll error small. ``W_e2``, ``W_p``,
``W_u``, ``W_n`` are constants. With a constant noise weight on ``phi`` the achievable level is
at least ``k W_n,phi`` (at DC the controller cannot tell sensor offset from roll error); the
defaults sit at that floor, where the central controller has near-integral action.

``d`` is an input disturbance added to the surface commands (through ``B``): a small one is
needed for the synthesis, since without it the roll integrator would be a unit-circle mode
untouched by ``w`` (assumption A4 of ``sb10dd``).
The ideal model and ``W_e1`` are ZOH-discretized at the model's sample time.

The central controller comes from SLICOT ``sb10dd`` (slycot, the ``robust`` extra, imported
lazily), with gamma found by bisection; a gamma is accepted only when the closed loop of the
generalized plant and the controller is Schur stable by its eigenvalues and its H-infinity norm
is at most gamma, since the routine may report success below the true optimum. The controller
is then reduced by square-root balanced truncation of its stable part when the reduced closed
loop stays stable and its norm grows by at most ``max_norm_increase``.

Reference timing: the synthesis treats ``phi_ref`` at sample ``k`` as an input known at that
sample; the controller on the protocol feeds it ``ref_next[..., 0]``, the reference of the coming
sample (one sample of preview, as the LQ tracker uses), so the ideal-model output ``T_ry``, which
is strictly proper after ZOH, starts to move one sample after the reference changes.

Disturbance variant (:func:`design_hinf_disturbance`, the disturbance runs of thesis Chapter 3)
---------------------------------------------------------------------------------------------
The torques ``d = [d_L, d_N]`` enter as a known, low-pass-shaped input: two more exogenous inputs
``w_d`` drive ``W_d(s) = k_d / (s / w_d + 1)`` (ZOH, one state per torque, ``d = x_s``), which acts
on the design model through its ``G``. "Known" means that the controller also measures the
disturbance estimate of the inversion UDE (:mod:`uavtrack.estimation.inversion_ude`) and that the
generalized plant holds the UDE's own model of that estimate: on the model it estimates from, the
UDE returns ``d^[k] = a d^[k-1] + (1 - a) d[k-1]`` (its low-pass pole ``a = exp(-dt / 0.32 s)``,
one sample late), so two more states ``x_f`` with ``x_f+ = a x_f + (1 - a) x_s`` are appended and
the estimate is measured as ``x_f`` plus weighted noise::

    w = [phi_ref, W_d d_a, W_d d_r, W_n n_p, W_n n_r, W_n n_phi, w_L, w_N, W_nd n_dL, W_nd n_dN]
    z = [W_e1 (T_ry phi_ref - phi), W_e2 r_bar, W_p p, W_u1 u_a, W_u2 u_r]            (as above)
    y = [phi_ref, p + W_n n_p, r + W_n n_r, phi + W_n n_phi, d^_L + W_nd n_dL, d^_N + W_nd n_dN]

The noise weight ``W_nd`` says how far the controller may trust ``d^``: on the truth plants the
estimate also carries what the UDE does not model (the actuator lag), most at high frequency,
and a controller that trusts it too much (small ``W_nd``, or a large ``k_d``) closes an unstable
loop through the estimator. The central controller then combines feedforward of ``d^`` with the
near-integral action of ``W_e1`` to reject steps. On the protocol
(:class:`HinfDisturbanceController`) the controller runs the UDE itself: its memory is the
controller state followed by the UDE memory; each sample it updates the UDE with the measured
``p, r``, feeds ``[phi_ref, p, r, phi, d^]`` to the H-infinity controller and records the (clipped)
command in the UDE's command buffer, a delay line of the known 5-sample input delay.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import schur, solve_discrete_lyapunov, solve_sylvester

from ..._types import ComplexArray, FloatArray
from ..._validation import readonly
from ...errors import DimensionError, InfeasibleAttenuationError, InvalidValueError
from ...estimation.inversion_ude import InversionUDE, design_inversion_ude
from ...linalg.discretize import zoh
from ...linalg.structure import spectral_radius
from ...models.linear import LinearSystem
from ...models.ultrastick import INPUT_DELAY_STEPS, NOMINAL, lateral_model
from ..controller import saturate

__all__ = [
    "GeneralizedPlant",
    "HinfController",
    "HinfDesign",
    "HinfDisturbanceController",
    "HinfDisturbanceDesign",
    "HinfWeights",
    "design_hinf",
    "design_hinf_disturbance",
]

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

MEASUREMENT_NAMES = ("phi_ref", "p", "r", "phi")
"""Controller inputs ``y`` of the synthesis, in order."""

DEFAULT_WEIGHTS: dict[str, float] = {
    "tau": 0.31, "We1_gain": 10.0, "We1_zero": 3.1, "We1_pole": 0.09, "We2_gain": 3.0, "Wp": 0.043, "Wd": 0.0015,
}
"""Scalar default weights, tuned on the nominal design model for the roll doublet (shortest settling
without saturation on the ``design`` and ``thesis`` truth plants, stable on ``sideslip``)."""
DEFAULT_WU = (0.3, 1.5)
"""Default weights of ``[delta_a_cmd, delta_r_cmd]``."""
DEFAULT_WN = (0.15, 0.13, 0.037)
"""Default sensor-noise weights of the measured ``[p, r, phi]`` (rad/s, rad/s, rad)."""


@dataclass(frozen=True, eq=False)
class HinfWeights:
    """Weights of the H-infinity problem (validated; all SI, rad and rad/s).

    Attributes
    ----------
    tau
        Time constant [s] of the ideal model ``T_ry = 1 / (tau s + 1)``.
    We1_gain, We1_zero, We1_pole
        Roll-error weight ``We1_gain (s / We1_zero + 1) / (s / We1_pole + 1)`` (zero and pole in rad/s).
    We2_gain
        Weight of the washed-out yaw rate ``r_bar``.
    Wp
        Weight of the roll rate ``p`` (a roll-rate limiter).
    Wu
        ``(2,)`` weights of the aileron and rudder commands.
    Wn
        ``(3,)`` sensor-noise weights on the measured ``p``, ``r``, ``phi``.
    Wd
        Weight of the input disturbance added to both surface commands.
    """

    tau: float
    We1_gain: float
    We1_zero: float
    We1_pole: float
    We2_gain: float
    Wp: float
    Wu: FloatArray
    Wn: FloatArray
    Wd: float

    def as_dict(self) -> dict[str, FloatArray]:
        """The weights as arrays (for JSON output)."""
        return {
            "tau": np.array(self.tau), "We1_gain": np.array(self.We1_gain), "We1_zero": np.array(self.We1_zero),
            "We1_pole": np.array(self.We1_pole), "We2_gain": np.array(self.We2_gain), "Wp": np.array(self.Wp),
            "Wu": np.array(self.Wu), "Wn": np.array(self.Wn), "Wd": np.array(self.Wd),
        }


@dataclass(frozen=True, eq=False)
class GeneralizedPlant:
    """Discrete generalized plant ``P`` of the H-infinity problem (partitioned state space).

    ``x+ = A x + B1 w + B2 u``, ``z = C1 x + D11 w + D12 u``, ``y = C2 x + D21 w + D22 u`` with
    ``B = [B1, B2]``, ``C = [C1; C2]``, ``D = [[D11, D12], [D21, D22]]``. States are the design
    model's, then the ideal model ``T_ry``, then the roll-error weight.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    n_w: int
    n_z: int
    dt: float
    w_names: tuple[str, ...]
    z_names: tuple[str, ...]

    @property
    def n(self) -> int:
        """States of the generalized plant."""
        return int(self.A.shape[0])

    @property
    def n_u(self) -> int:
        """Control inputs."""
        return int(self.B.shape[1]) - self.n_w

    @property
    def n_y(self) -> int:
        """Measurements fed to the controller."""
        return int(self.C.shape[0]) - self.n_z

    @property
    def B1(self) -> FloatArray:
        """Exogenous-input matrix."""
        return self.B[:, : self.n_w]

    @property
    def B2(self) -> FloatArray:
        """Control-input matrix."""
        return self.B[:, self.n_w :]

    @property
    def C1(self) -> FloatArray:
        """Performance-output matrix."""
        return self.C[: self.n_z]

    @property
    def C2(self) -> FloatArray:
        """Measurement matrix."""
        return self.C[self.n_z :]

    @property
    def D11(self) -> FloatArray:
        """``w -> z`` feedthrough."""
        return self.D[: self.n_z, : self.n_w]

    @property
    def D12(self) -> FloatArray:
        """``u -> z`` feedthrough."""
        return self.D[: self.n_z, self.n_w :]

    @property
    def D21(self) -> FloatArray:
        """``w -> y`` feedthrough."""
        return self.D[self.n_z :, : self.n_w]

    @property
    def D22(self) -> FloatArray:
        """``u -> y`` feedthrough (zero by construction)."""
        return self.D[self.n_z :, self.n_w :]

    def closed_loop(self, Ak: FloatArray, Bk: FloatArray, Ck: FloatArray,
                    Dk: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(A, B, C, D)`` of ``w -> z`` with the controller ``u = Ck xk + Dk y`` (lower LFT, ``D22 = 0``).

        States are ``[x_plant; x_controller]``.
        """
        A, B1, B2, C1, C2 = self.A, self.B1, self.B2, self.C1, self.C2
        D11, D12, D21 = self.D11, self.D12, self.D21
        A_cl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
        B_cl = np.vstack([B1 + B2 @ Dk @ D21, Bk @ D21])
        C_cl = np.hstack([C1 + D12 @ Dk @ C2, D12 @ Ck])
        D_cl = D11 + D12 @ Dk @ D21
        return A_cl, B_cl, C_cl, D_cl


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


@dataclass(frozen=True, eq=False)
class HinfDesign:
    """Result of :func:`design_hinf`: the (reduced) central controller and its diagnostics.

    The controller is ``xk[k+1] = Ak xk[k] + Bk y[k]``, ``u[k] = Ck xk[k] + Dk y[k]`` with
    ``y = [phi_ref, p, r, phi]`` (:data:`MEASUREMENT_NAMES`); all arrays are read-only.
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

    def gains(self) -> dict[str, FloatArray]:
        """Controller matrices, gamma, norms and weights as real arrays (for JSON output)."""
        out: dict[str, FloatArray] = {
            "Ak": np.array(self.Ak), "Bk": np.array(self.Bk), "Ck": np.array(self.Ck), "Dk": np.array(self.Dk),
            "gamma": np.array(self.gamma), "gamma_min_tried": np.array(self.gamma_min_tried),
            "hinf_norm": np.array(self.hinf_norm), "hinf_norm_full": np.array(self.hinf_norm_full),
            "order": np.array(self.order), "full_order": np.array(self.full_order),
        }
        out.update({f"weight_{k}": v for k, v in self.weights.as_dict().items()})
        return out

    def controller(self, measured: tuple[int, ...] | None = None, input_limits: ArrayLike | None = None,
                   name: str = "hinf") -> HinfController:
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
        """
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


# --- validation ---------------------------------------------------------------------------------
def _nonnegative(name: str, value: object, *, positive: bool = False, why: str = "") -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be a number; got {value!r}") from exc
    if not np.isfinite(number) or number < 0.0 or (positive and number == 0.0):
        kind = "positive" if positive else "non-negative"
        raise InvalidValueError(f"{name} must be a finite {kind} number{why}; got {value!r}")
    return number


def _weight_vector(name: str, value: ArrayLike, size: int, meaning: str, why: str) -> FloatArray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be numeric; got {value!r}") from exc
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,):
        raise DimensionError(f"{name} must be a scalar or ({size},) {meaning}; got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise InvalidValueError(f"{name} must hold finite positive weights{why}; got {array.tolist()}")
    return array


def _hinf_weights(tau: float, We1_gain: float, We1_zero: float, We1_pole: float, We2_gain: float, Wp: float,
                  Wu: ArrayLike, Wn: ArrayLike, Wd: float) -> HinfWeights:
    """Validated :class:`HinfWeights` (the errors name the argument)."""
    return HinfWeights(
        tau=_nonnegative("tau", tau, positive=True),
        We1_gain=_nonnegative("We1_gain", We1_gain, positive=True),
        We1_zero=_nonnegative("We1_zero", We1_zero, positive=True),
        We1_pole=_nonnegative("We1_pole", We1_pole, positive=True),
        We2_gain=_nonnegative("We2_gain", We2_gain),
        Wp=_nonnegative("Wp", Wp),
        Wu=readonly(_weight_vector("Wu", Wu, 2, "(aileron, rudder)", " (D12 must have full column rank)")),
        Wn=readonly(_weight_vector("Wn", Wn, 3, "(p, r, phi)", " (D21 must have full row rank)")),
        Wd=_nonnegative("Wd", Wd, positive=True,
                        why=" (the input disturbance makes the roll integrator visible to w)"),
    )


def _validate_system(system: object, measured: tuple[int, ...]) -> tuple[LinearSystem, tuple[int, int, int]]:
    if not isinstance(system, LinearSystem):
        raise InvalidValueError(f"system must be a LinearSystem; got {type(system).__name__}")
    if not system.is_discrete:
        raise InvalidValueError("system must be discrete (dt set); use system.discretize(dt)")
    if system.m != 2:
        raise DimensionError(
            f"system must have m = 2 inputs (aileron and rudder commands); got {system.m}"
        )
    if system.p != 2:
        raise DimensionError(
            f"system must have 2 outputs (the tracked [phi, r_bar], C_r); got {system.p}"
        )
    try:
        indices = tuple(int(i) for i in measured)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"measured must be 3 state indices of [p, r, phi]; got {measured!r}") from exc
    if len(indices) != 3:
        raise DimensionError(f"measured must hold 3 state indices ([p, r, phi]); got {len(indices)}")
    if len(set(indices)) != 3 or not all(0 <= i < system.n for i in indices):
        raise InvalidValueError(
            f"measured must list 3 distinct state indices in 0..{system.n - 1}; got {indices}"
        )
    return system, (indices[0], indices[1], indices[2])


# --- generalized plant --------------------------------------------------------------------------
def _generalized_plant(system: LinearSystem, weights: HinfWeights, measured: tuple[int, int, int]) -> GeneralizedPlant:
    """Assemble ``P`` (module docstring) from the design model and the weights."""
    assert system.dt is not None  # checked by _validate_system
    dt = float(system.dt)
    n, m = system.n, system.m
    A, B, C, D = system.A, system.B, system.C, system.D
    # ideal model 1 / (tau s + 1), ZOH: xT+ = aT xT + bT phi_ref, y_T = xT
    aT_m, bT_m = zoh(np.array([[-1.0 / weights.tau]]), np.array([[1.0 / weights.tau]]), dt)
    aT, bT = float(aT_m[0, 0]), float(bT_m[0, 0])
    # roll-error weight k (s/wz + 1)/(s/wp + 1) = d + c wp / (s + wp), ZOH, driven by e1 = xT - phi
    wz, wp, k = weights.We1_zero, weights.We1_pole, weights.We1_gain
    aW_m, bW_m = zoh(np.array([[-wp]]), np.array([[wp]]), dt)
    aW, bW = float(aW_m[0, 0]), float(bW_m[0, 0])
    cW, dW = k * (1.0 - wp / wz), k * wp / wz

    N = n + 2
    iT, iW = n, n + 1
    n_w = 6
    # w = [phi_ref, d_a, d_r, n_p, n_r, n_phi]; u = [delta_a_cmd, delta_r_cmd]
    Ag = np.zeros((N, N))
    Ag[:n, :n] = A
    Ag[iT, iT] = aT
    # e1 = xT - (C[0] x + D[0] u)
    Ag[iW, iW] = aW
    Ag[iW, iT] = bW
    Ag[iW, :n] = -bW * C[0]
    B1 = np.zeros((N, n_w))
    B1[iT, 0] = bT
    B1[:n, 1:3] = B * weights.Wd
    B1[iW, 1:3] = -bW * D[0] * weights.Wd
    B2 = np.zeros((N, m))
    B2[:n] = B
    B2[iW] = -bW * D[0]
    # z = [We1 e1, We2 r_bar, Wp p, Wu u]
    n_z = 3 + m
    C1 = np.zeros((n_z, N))
    C1[0, iW] = cW
    C1[0, iT] = dW
    C1[0, :n] = -dW * C[0]
    C1[1, :n] = weights.We2_gain * C[1]
    C1[2, measured[0]] = weights.Wp
    D11 = np.zeros((n_z, n_w))
    D11[0, 1:3] = -dW * D[0] * weights.Wd
    D11[1, 1:3] = weights.We2_gain * D[1] * weights.Wd
    D12 = np.zeros((n_z, m))
    D12[0] = -dW * D[0]
    D12[1] = weights.We2_gain * D[1]
    D12[3:, :] = np.diag(weights.Wu)
    # y = [phi_ref, p + Wn n_p, r + Wn n_r, phi + Wn n_phi]
    n_y = 4
    C2 = np.zeros((n_y, N))
    for row, state in enumerate(measured, start=1):
        C2[row, state] = 1.0
    D21 = np.zeros((n_y, n_w))
    D21[0, 0] = 1.0
    D21[1:, 3:] = np.diag(weights.Wn)
    D22 = np.zeros((n_y, m))
    return GeneralizedPlant(
        A=readonly(Ag), B=readonly(np.hstack([B1, B2])), C=readonly(np.vstack([C1, C2])),
        D=readonly(np.block([[D11, D12], [D21, D22]])), n_w=n_w, n_z=n_z, dt=dt,
        w_names=("phi_ref", "d_a", "d_r", "n_p", "n_r", "n_phi"),
        z_names=("We1_e_phi", "We2_r_bar", "Wp_p", "Wu_delta_a", "Wu_delta_r"),
    )


# --- numerical kernels --------------------------------------------------------------------------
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


def _psd_factor(P: FloatArray) -> FloatArray:
    """``L`` with ``L L^T = P`` for a symmetric PSD ``P`` (eigenvalues clipped at zero)."""
    values, vectors = np.linalg.eigh(0.5 * (P + P.T))
    return vectors * np.sqrt(np.clip(values, 0.0, None))


def _balanced_truncation(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray,
                         order: int) -> tuple[tuple[FloatArray, FloatArray, FloatArray, FloatArray], FloatArray]:
    """Square-root balanced truncation of the stable part of a discrete system to ``order`` states.

    The modes with ``|lambda| >= 1`` (if any) are separated by an ordered Schur form and a
    Sylvester equation and kept unchanged. Returns the reduced ``(A, B, C, D)`` and the Hankel
    singular values of the stable part.
    """
    n = A.shape[0]
    T, Z, n_stable = schur(A, output="real", sort="iuc")
    n_unstable = n - n_stable
    if n_unstable:
        T11, T12, T22 = T[:n_stable, :n_stable], T[:n_stable, n_stable:], T[n_stable:, n_stable:]
        # [I X; 0 I] block-diagonalizes T when T11 X - X T22 = -T12
        X = solve_sylvester(T11, -T22, -T12)
        left = np.block([[np.eye(n_stable), -X], [np.zeros((n_unstable, n_stable)), np.eye(n_unstable)]])
        right = np.block([[np.eye(n_stable), X], [np.zeros((n_unstable, n_stable)), np.eye(n_unstable)]])
        Bt, Ct = left @ Z.T @ B, C @ Z @ right
        As, Bs, Cs = T11, Bt[:n_stable], Ct[:, :n_stable]
        Au, Bu, Cu = T22, Bt[n_stable:], Ct[:, n_stable:]
    else:
        As, Bs, Cs = A, B, C
        Au, Bu, Cu = np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0))
    keep = max(0, min(order - n_unstable, n_stable))
    if n_stable == 0:
        return (A, B, C, D), np.zeros(0)
    P = solve_discrete_lyapunov(As, Bs @ Bs.T)
    Q = solve_discrete_lyapunov(As.T, Cs.T @ Cs)
    Lc, Lo = _psd_factor(P), _psd_factor(Q)
    U, s, Vt = np.linalg.svd(Lo.T @ Lc)
    hsv = np.array(s)
    positive = int(np.sum(s > s[0] * 1e-12)) if s.size and s[0] > 0 else 0
    keep = min(keep, positive)
    scale = 1.0 / np.sqrt(s[:keep])
    left = (U[:, :keep] * scale).T @ Lo.T
    right = Lc @ (Vt[:keep].T * scale)
    Ar, Br, Cr = left @ As @ right, left @ Bs, Cs @ right
    A_out = np.block([[Ar, np.zeros((keep, n_unstable))], [np.zeros((n_unstable, keep)), Au]])
    return (A_out, np.vstack([Br, Bu]), np.hstack([Cr, Cu]), np.array(D)), hsv


def _import_slycot() -> ModuleType:
    """Import slycot (GPL, an optional extra) only when a design needs it."""
    try:
        import slycot
    except ImportError as exc:
        raise ImportError(SLYCOT_MISSING) from exc
    return slycot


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


# --- gamma search and reduction (shared by both designs) ---------------------------------------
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


# --- the design ---------------------------------------------------------------------------------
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
    """Design the discrete H-infinity roll tracker (``baselines.md`` item 7, thesis Section 2.5).

    The generalized plant (module docstring) puts the ideal model ``T_ry = 1 / (tau s + 1)`` and the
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
    chosen, low, smallest, calls = result.chosen, result.low, result.smallest, result.calls
    Ak_f, Bk_f, Ck_f, Dk_f = result.full
    norm_full, full_order = result.norm_full, result.full_order
    controller, norm, reduced, note, hsv = result.controller, result.norm, result.reduced, result.note, result.hsv

    Ak, Bk, Ck, Dk = controller
    A_cl = plant.closed_loop(Ak, Bk, Ck, Dk)[0]
    n = system.n
    select = np.zeros((3, n))
    for row, state in enumerate(indices):
        select[row, state] = 1.0
    Dy, By = Dk[:, 1:], Bk[:, 1:]
    A_design = np.block([[system.A + system.B @ Dy @ select, system.B @ Ck], [By @ select, Ak]])
    return HinfDesign(
        system=system, weights=weights, measured=indices, plant=plant,
        Ak=readonly(Ak), Bk=readonly(Bk), Ck=readonly(Ck), Dk=readonly(Dk),
        Ak_full=readonly(Ak_f), Bk_full=readonly(Bk_f), Ck_full=readonly(Ck_f), Dk_full=readonly(Dk_f),
        gamma=float(chosen.gamma), gamma_min_tried=float(smallest), gamma_rejected=low, bisection_steps=calls,
        hinf_norm_full=float(norm_full), hinf_norm=float(norm), full_order=int(full_order), order=int(Ak.shape[0]),
        reduced=reduced, reduction_note=note, hankel_singular_values=readonly(hsv),
        closed_loop_eigenvalues=readonly(np.linalg.eigvals(A_design)),
        generalized_closed_loop_eigenvalues=readonly(np.linalg.eigvals(A_cl)),
    )


# --- the disturbance variant (baselines.md item 7, last sentence) --------------------------------
DISTURBANCE_MEASUREMENT_NAMES = ("phi_ref", "p", "r", "phi", "d_hat_L", "d_hat_N")
"""Controller inputs ``y`` of the disturbance synthesis, in order."""

# Tuning of the disturbance variant (by hand, scripted grid searches on the controller with its UDE): from the
# nominal weights, the Wd_shape gain (0.1 - 3 N m) and corner (0.3 - 3 rad/s), Wn_d (0.005 - 0.3 N m) and the
# W_e1 zero (1.7 - 4.5 rad/s) were swept on the "thesis" truth plant with roll_doublet(disturbances=True), and
# checked on "design" and "sideslip". Wn_d = 0.005, or a shaping gain >= 1 N m, makes the controller lean on d^
# at high frequency, where the estimate carries the actuator lag the UDE does not model, and the loop on the
# truth plants goes unstable (at 3.7 Hz); Wn_d <= 0.03 leaves a slow loop mode (|z| > 0.99). The defaults sit in
# the middle of the box gain 0.2 - 0.3 N m, corner 0.8 - 1.25 rad/s, Wn_d 0.08 - 0.12 N m, zero 1.7 - 2.4 rad/s,
# where every grid point passes (|e_phi| at 31 s and at the end < 0.09 deg, commands < 50 % of the limits),
# and settle fastest there. W_e1's zero moved to 2 rad/s (the spec's k (0.5 s + 1) / (5 s + 1) shape); its DC
# gain 10 and pole 0.09 rad/s (near-integral action) and all the other weights are the nominal ones.
DISTURBANCE_DEFAULT_WEIGHTS: dict[str, float] = {**DEFAULT_WEIGHTS, "We1_zero": 2.0}
"""Scalar default weights of :func:`design_hinf_disturbance` (the nominal ones but ``We1_zero = 2``)."""
DISTURBANCE_DEFAULT_WU = DEFAULT_WU
"""Default weights of ``[delta_a_cmd, delta_r_cmd]`` of the disturbance variant (the nominal ones)."""
DISTURBANCE_DEFAULT_WN = DEFAULT_WN
"""Default sensor-noise weights of ``[p, r, phi]`` of the disturbance variant (the nominal ones)."""
DEFAULT_WD_SHAPE = (0.25, 1.0)
"""``(gain [N m], corner [rad/s])`` of the torque shaping ``W_d(s) = gain / (s / corner + 1)`` (both torques)."""
DEFAULT_WN_D = (0.1, 0.1)
"""Noise weights [N m] of the estimates ``[d^_L, d^_N]`` as measurements of the controller."""


@dataclass(frozen=True, eq=False)
class HinfDisturbanceDesign:
    """Result of :func:`design_hinf_disturbance`: the (reduced) central controller, the UDE and diagnostics.

    The controller is ``xk[k+1] = Ak xk[k] + Bk y[k]``, ``u[k] = Ck xk[k] + Dk y[k]`` with
    ``y = [phi_ref, p, r, phi, d^_L, d^_N]`` (:data:`DISTURBANCE_MEASUREMENT_NAMES`); all arrays are
    read-only.
    """

    system: LinearSystem
    weights: HinfWeights
    Wd_shape: tuple[float, float]
    """``(gain [N m], corner [rad/s])`` of the low-pass ``W_d`` shaping both torque disturbances."""
    Wn_d: FloatArray
    """``(2,)`` noise weights [N m] of the estimate ``d^`` as a measurement."""
    estimator: InversionUDE
    """The inversion UDE that supplies ``d^`` (its low-pass pole is part of the generalized plant)."""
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
    """Closed-loop H-infinity norm of the generalized plant with the full-order controller (``<= gamma``)."""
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
    """Eigenvalues of the design model in feedback with the controller as it runs on the protocol: the
    returned H-infinity controller fed by the UDE (``[x, xk, y_prev, command buffer, d^]``)."""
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

    def gains(self) -> dict[str, FloatArray]:
        """Controller matrices, gamma, norms and weights as real arrays (for JSON output)."""
        out: dict[str, FloatArray] = {
            "Ak": np.array(self.Ak), "Bk": np.array(self.Bk), "Ck": np.array(self.Ck), "Dk": np.array(self.Dk),
            "gamma": np.array(self.gamma), "gamma_min_tried": np.array(self.gamma_min_tried),
            "hinf_norm": np.array(self.hinf_norm), "hinf_norm_full": np.array(self.hinf_norm_full),
            "order": np.array(self.order), "full_order": np.array(self.full_order),
            "weight_Wd_shape": np.array(self.Wd_shape), "weight_Wn_d": np.array(self.Wn_d),
            "ude_lowpass_pole": np.array(self.estimator.lowpass_pole),
            "ude_input_delay": np.array(self.estimator.input_delay),
        }
        out.update({f"weight_{k}": v for k, v in self.weights.as_dict().items()})
        return out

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


def _shape_weights(Wd_shape: object) -> tuple[float, float]:
    try:
        items: tuple[object, ...] = tuple(Wd_shape)  # type: ignore[arg-type]
    except TypeError as exc:
        raise InvalidValueError(f"Wd_shape must be a pair (gain [N m], corner [rad/s]); got {Wd_shape!r}") from exc
    if len(items) != 2:
        raise DimensionError(f"Wd_shape must be a pair (gain [N m], corner [rad/s]); got {len(items)} entries")
    gain = _nonnegative("Wd_shape gain", items[0], positive=True)
    corner = _nonnegative("Wd_shape corner", items[1], positive=True)
    return gain, corner


def _disturbance_plant(system: LinearSystem, weights: HinfWeights, measured: tuple[int, int, int],
                       shape: tuple[float, float], Wn_d: FloatArray, lowpass_pole: float) -> GeneralizedPlant:
    """The nominal generalized plant extended by the shaped torques and the UDE's model of ``d^``.

    New states ``x_s`` (2, the shaping filter, ``d = x_s``) and ``x_f`` (2, ``d^`` before noise);
    new exogenous inputs ``[w_L, w_N]`` (driving the shaping) and ``[n_dL, n_dN]`` (estimate noise);
    new measurements ``d^ = x_f + Wn_d n_d``.
    """
    nominal = _generalized_plant(system, weights, measured)
    n0, nw0, nz, ny0, m = nominal.n, nominal.n_w, nominal.n_z, nominal.n_y, nominal.n_u
    gain, corner = shape
    a_s_m, b_s_m = zoh(np.array([[-corner]]), np.array([[corner]]), nominal.dt)
    a_s, b_s = float(a_s_m[0, 0]), float(b_s_m[0, 0])
    a_f = float(lowpass_pole)
    q = 2
    N, n_w, n_y = n0 + 2 * q, nw0 + 2 * q, ny0 + q
    i_s, i_f = n0, n0 + q
    I2 = np.eye(q)
    A = np.zeros((N, N))
    A[:n0, :n0] = nominal.A
    A[: system.n, i_s : i_s + q] = system.G  # the shaped torques enter through G
    A[i_s : i_s + q, i_s : i_s + q] = a_s * I2
    A[i_f : i_f + q, i_s : i_s + q] = (1.0 - a_f) * I2  # UDE: d^[k+1] = a_f d^[k] + (1 - a_f) d[k]
    A[i_f : i_f + q, i_f : i_f + q] = a_f * I2
    B1 = np.zeros((N, n_w))
    B1[:n0, :nw0] = nominal.B1
    B1[i_s : i_s + q, nw0 : nw0 + q] = gain * b_s * I2
    B2 = np.zeros((N, m))
    B2[:n0] = nominal.B2
    C1 = np.zeros((nz, N))
    C1[:, :n0] = nominal.C1
    C2 = np.zeros((n_y, N))
    C2[:ny0, :n0] = nominal.C2
    C2[ny0:, i_f : i_f + q] = I2
    D11 = np.zeros((nz, n_w))
    D11[:, :nw0] = nominal.D11
    D21 = np.zeros((n_y, n_w))
    D21[:ny0, :nw0] = nominal.D21
    D21[ny0:, nw0 + q :] = np.diag(Wn_d)
    D12, D22 = np.array(nominal.D12), np.zeros((n_y, m))
    return GeneralizedPlant(
        A=readonly(A), B=readonly(np.hstack([B1, B2])), C=readonly(np.vstack([C1, C2])),
        D=readonly(np.block([[D11, D12], [D21, D22]])), n_w=n_w, n_z=nz, dt=nominal.dt,
        w_names=(*nominal.w_names, "w_L", "w_N", "n_dL", "n_dN"), z_names=nominal.z_names,
    )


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
    """Design the H-infinity roll tracker of the disturbance runs (``baselines.md`` item 7, last sentence).

    The generalized plant of :func:`design_hinf` is extended (module docstring, "Disturbance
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
    Ak_f, Bk_f, Ck_f, Dk_f = result.full
    Ak, Bk, Ck, Dk = result.controller
    A_cl = plant.closed_loop(Ak, Bk, Ck, Dk)[0]
    A_loop = _protocol_loop(system, indices, ude, Ak, Bk, Ck, Dk)
    return HinfDisturbanceDesign(
        system=system, weights=weights, Wd_shape=shape, Wn_d=noise, estimator=ude, measured=indices, plant=plant,
        Ak=readonly(Ak), Bk=readonly(Bk), Ck=readonly(Ck), Dk=readonly(Dk),
        Ak_full=readonly(Ak_f), Bk_full=readonly(Bk_f), Ck_full=readonly(Ck_f), Dk_full=readonly(Dk_f),
        gamma=float(result.chosen.gamma), gamma_min_tried=result.smallest, gamma_rejected=result.low,
        bisection_steps=result.calls, hinf_norm_full=result.norm_full, hinf_norm=result.norm,
        full_order=result.full_order, order=int(Ak.shape[0]), reduced=result.reduced, reduction_note=result.note,
        hankel_singular_values=readonly(result.hsv), closed_loop_eigenvalues=readonly(np.linalg.eigvals(A_loop)),
        generalized_closed_loop_eigenvalues=readonly(np.linalg.eigvals(A_cl)),
    )
