"""Unknown-input estimators: the Gillijns-De Moor filter (UDE), the UDEB and the estimate's low-pass.

Thesis Section 3.1 (eq. 3.3) and Section 3.4 (eqs. 3.35-3.36); docs/theory/minimax-tracker.md (disturbance estimation).

UDE (Gillijns and De Moor, "Unbiased minimum-variance input and state estimation for linear
discrete-time systems", Automatica 43 (2007) 111-116), for::

    x[k+1] = Phi x[k] + B u[k] + G d[k] + w[k],     w ~ N(0, W)
    y[k]   = C x[k] + v[k],                         v ~ N(0, R_v)

with ``d`` an arbitrary unknown input (no model, no prior) and ``rank(C G) = q``. One sample
``k`` uses ``y[k]`` and the known input ``u[k-1]``::

    time update          x-[k] = Phi x^[k-1] + B u[k-1]          P-[k] = Phi P[k-1] Phi^T + W
    input estimate       F = C G,  R~ = C P-[k] C^T + R_v,  M = (F^T R~^-1 F)^-1 F^T R~^-1
                         d^[k-1] = M (y[k] - C x-[k])             P_d[k-1] = (F^T R~^-1 F)^-1
    measurement update   x*[k] = x-[k] + G d^[k-1]
                         P* = (I - G M C) P-[k] (I - G M C)^T + G M R_v M^T G^T,   S* = -G M R_v
                         R~* = (I - F M) R~ (I - F M)^T      (rank p - q)
                         K = (P* C^T + S*) alpha^T (alpha R~* alpha^T)^-1 alpha
                         x^[k] = x*[k] + K (y[k] - C x*[k])       P[k] = P* - K (P* C^T + S*)^T

(the paper's eqs. 7-8, 11-13 and 25-32; ``alpha`` of its Theorem 8 spans the left null space of
``F`` in the coordinates whitened by ``R~``, so that ``K`` is its minimum-variance gain). The input
estimate is unbiased whatever ``d`` is, and ``P_d`` is its exact covariance.

UDEB (thesis eqs. 3.35-3.36, after Franklin, Powell and Workman, *Digital Control of Dynamic
Systems*, the current estimator): the disturbance is assumed to enter through ``B``,
``x[k+1] = Phi x[k] + B (u[k] + x_d[k])``, ``x_d[k+1] = x_d[k]``; with ``x^a = [x; x_d]``::

    A_a = [[Phi, B], [0, I]],   B_a = [B; 0],   C_a = [C, 0]
    K = place(A_a^T, A_a^T C_a^T, poles),   L = K^T
    x^a[k+1] = (A_a - L C_a A_a) x^a[k] + L y[k+1] + (B_a - L C_a B_a) u[k]

so that the estimation error obeys ``e[k+1] = (A_a - L C_a A_a) e[k]`` with the requested
eigenvalues. The estimate ``x^_d`` is subtracted from the command (``u~ = u - x^_d``), after the
same first-order low-pass ``1 / (T_f s + 1)``, ``T_f = 0.32`` s, as the UDE.

Every function here is pure; beliefs and designs are frozen with read-only arrays. State vectors
may carry leading batch axes (``x (*b, n)``); the covariances do not depend on the data and are
shared by the batch.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import cho_solve, solve_triangular
from scipy.signal import place_poles

from .._types import ComplexArray, FloatArray
from .._validation import as_matrix, as_square, check_symmetric, positive_scalar, readonly, weight_matrix
from ..errors import DimensionError, InvalidValueError
from ..linalg import matrix_rank
from ..models.linear import LinearSystem

__all__ = [
    "LOWPASS_TIME_CONSTANT",
    "GDMBelief",
    "GDMRun",
    "GillijnsDeMoorFilter",
    "UDEBDesign",
    "design_udeb",
    "gdm_initial",
    "gdm_predict",
    "gdm_step",
    "gdm_update",
    "lowpass_coefficient",
    "lowpass_step",
    "run_gdm",
    "udeb_correct",
    "udeb_disturbance",
    "udeb_predict",
    "udeb_step",
]

LOWPASS_TIME_CONSTANT = 0.32
"""Time constant ``T_f`` [s] of the disturbance-estimate low-pass (cut-off about 0.5 Hz, thesis Chapter 3)."""

POLE_TOLERANCE = 1e-6
"""Largest distance between a requested and a placed estimator eigenvalue."""


# --- shape helpers --------------------------------------------------------------------------------
def _trailing(name: str, value: ArrayLike, size: int, meaning: str) -> FloatArray:
    """A finite float array ``(*batch, size)``; raises :class:`DimensionError` naming ``name``."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be a numeric array; got {value!r}") from exc
    if array.ndim < 1 or array.shape[-1] != size:
        raise DimensionError(f"{name} must be (..., {size}) {meaning}; got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidValueError(f"{name} must have only finite entries")
    return array


def _symmetrize(P: FloatArray) -> FloatArray:
    return 0.5 * (P + P.T)


# --- Gillijns-De Moor filter ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class GillijnsDeMoorFilter:
    """The model of the Gillijns-De Moor unknown-input filter (UDE, thesis eq. 3.3).

    ``x[k+1] = Phi x[k] + B u[k] + G d[k] + w[k]``, ``y[k] = C x[k] + v[k]`` with process noise
    covariance ``W`` and measurement noise covariance ``R_v``.

    Parameters
    ----------
    Phi, B, G, C
        ``(n, n)``, ``(n, m)``, ``(n, q)``, ``(p, n)``; ``m`` may be 0 (no known input).
    W
        ``(n, n)`` symmetric positive semidefinite process noise covariance.
    R_v
        ``(p, p)`` symmetric positive definite measurement noise covariance.

    Raises
    ------
    DimensionError
        For matrices of inconsistent shapes.
    InvalidValueError
        For non-finite entries, a ``W`` that is not PSD, an ``R_v`` that is not PD, or
        ``rank(C G) < q`` (the unknown input is then not observable from one measurement step;
        Gillijns and De Moor 2007, Section 3).
    """

    Phi: FloatArray
    B: FloatArray
    G: FloatArray
    C: FloatArray
    W: FloatArray
    R_v: FloatArray

    def __post_init__(self) -> None:
        Phi = as_square("Phi", self.Phi, meaning="(n, n)")
        n = Phi.shape[0]
        B = as_matrix("B", self.B, (n, None), f"(n, m) with n = {n} states")
        G = as_matrix("G", self.G, (n, None), f"(n, q) with n = {n} states")
        C = as_matrix("C", self.C, (None, n), f"(p, n) with n = {n} states")
        p, q = C.shape[0], G.shape[1]
        W = weight_matrix("W", self.W, n, f"(n, n) = ({n}, {n})", definite=False)
        R_v = weight_matrix("R_v", self.R_v, p, f"(p, p) = ({p}, {p}) for {p} measurements", definite=True)
        if q == 0:
            raise DimensionError("G must have at least one column (q >= 1 unknown inputs); got (n, 0)")
        F = C @ G
        rank = matrix_rank(F)
        if rank < q:
            raise InvalidValueError(
                f"the Gillijns-De Moor filter requires rank(C G) = q = {q} (every unknown input must show in "
                f"the next measurement); got rank(C G) = {rank}. Measure more states or model fewer inputs"
            )
        for name, value in (("Phi", Phi), ("B", B), ("G", G), ("C", C), ("W", W), ("R_v", R_v)):
            object.__setattr__(self, name, readonly(value))

    @classmethod
    def from_system(cls, system: LinearSystem, *, W: ArrayLike, R_v: ArrayLike,
                    C: ArrayLike | None = None) -> GillijnsDeMoorFilter:
        """The filter of a discrete :class:`LinearSystem` (``G`` from the system, ``C`` its outputs by default)."""
        if not isinstance(system, LinearSystem):
            raise InvalidValueError(f"system must be a LinearSystem; got {type(system).__name__}")
        if not system.is_discrete:
            raise InvalidValueError("system must be discrete (dt set); use system.discretize(dt)")
        return cls(Phi=system.A, B=system.B, G=system.G, C=system.C if C is None else np.asarray(C, dtype=float),
                   W=np.asarray(W, dtype=float), R_v=np.asarray(R_v, dtype=float))

    @property
    def n(self) -> int:
        """States."""
        return int(self.Phi.shape[0])

    @property
    def m(self) -> int:
        """Known inputs."""
        return int(self.B.shape[1])

    @property
    def p(self) -> int:
        """Measurements."""
        return int(self.C.shape[0])

    @property
    def q(self) -> int:
        """Unknown inputs."""
        return int(self.G.shape[1])


@dataclass(frozen=True, eq=False)
class GDMBelief:
    """State estimate ``x`` (``(*batch, n)``) and its error covariance ``P`` (``(n, n)``, shared by the batch)."""

    x: FloatArray
    P: FloatArray

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        if x.ndim < 1:
            raise DimensionError(f"x must be (..., n); got shape {x.shape}")
        n = x.shape[-1]
        P = check_symmetric("P", as_square("P", self.P, n, f"(n, n) = ({n}, {n})"))
        if not np.all(np.isfinite(x)):
            raise InvalidValueError("x must have only finite entries")
        object.__setattr__(self, "x", readonly(x))
        object.__setattr__(self, "P", readonly(P))


def _check_belief(filt: GillijnsDeMoorFilter, belief: GDMBelief, name: str) -> None:
    if not isinstance(filt, GillijnsDeMoorFilter):
        raise InvalidValueError(f"filt must be a GillijnsDeMoorFilter; got {type(filt).__name__}")
    if not isinstance(belief, GDMBelief):
        raise InvalidValueError(f"{name} must be a GDMBelief; got {type(belief).__name__}")
    if belief.x.shape[-1] != filt.n:
        raise DimensionError(f"{name}.x must be (..., n) = (..., {filt.n}); got shape {belief.x.shape}")


def gdm_initial(filt: GillijnsDeMoorFilter, x0: ArrayLike, P0: ArrayLike, y0: ArrayLike) -> GDMBelief:
    """Belief about ``x[0]`` after the first measurement (a plain Kalman update; no unknown input yet).

    Parameters
    ----------
    filt
        The filter model.
    x0, P0
        Mean ``(*batch, n)`` and covariance ``(n, n)`` of ``x[0]`` before ``y[0]`` is seen.
    y0
        First measurement ``(*batch, p)``.
    """
    n, p = filt.n, filt.p
    mean = _trailing("x0", x0, n, f"(the initial state mean, n = {n})")
    P = weight_matrix("P0", P0, n, f"(n, n) = ({n}, {n})", definite=False)
    y = _trailing("y0", y0, p, f"(the first measurement, p = {p})")
    C, R_v = filt.C, filt.R_v
    S = C @ P @ C.T + R_v
    K = np.linalg.solve(S, C @ P).T
    x = mean + (y - mean @ C.T) @ K.T
    I_KC = np.eye(n) - K @ C
    return GDMBelief(x=x, P=_symmetrize(I_KC @ P @ I_KC.T + K @ R_v @ K.T))


def gdm_predict(filt: GillijnsDeMoorFilter, belief: GDMBelief, u: ArrayLike) -> GDMBelief:
    """Time update ``x-[k] = Phi x^[k-1] + B u[k-1]``, ``P-[k] = Phi P[k-1] Phi^T + W``.

    The unknown input ``d[k-1]`` is not predicted (no model of it); it is estimated from ``y[k]``
    by :func:`gdm_update` (Gillijns and De Moor 2007, eq. 7).
    """
    _check_belief(filt, belief, "belief")
    u_prev = _trailing("u", u, filt.m, f"(the known input u[k-1], m = {filt.m})")
    x = belief.x @ filt.Phi.T + u_prev @ filt.B.T
    return GDMBelief(x=x, P=_symmetrize(filt.Phi @ belief.P @ filt.Phi.T + filt.W))


def gdm_update(filt: GillijnsDeMoorFilter, prior: GDMBelief,
               y: ArrayLike) -> tuple[GDMBelief, FloatArray, FloatArray]:
    """Input estimation and measurement update with ``y[k]`` (Gillijns and De Moor 2007, Section 5).

    Parameters
    ----------
    filt
        The filter model.
    prior
        ``x-[k]``, ``P-[k]`` from :func:`gdm_predict`.
    y
        Measurement ``y[k]`` ``(*batch, p)``.

    Returns
    -------
    belief : GDMBelief
        ``x^[k]``, ``P[k]``.
    d_hat : (*batch, q) array
        ``d^[k-1]``, the unbiased minimum-variance estimate of the unknown input of the previous sample.
    P_d : (q, q) array
        Its error covariance ``(F^T R~^-1 F)^-1``.
    """
    _check_belief(filt, prior, "prior")
    n, p, q = filt.n, filt.p, filt.q
    measurement = _trailing("y", y, p, f"(the measurement y[k], p = {p})")
    C, G, R_v = filt.C, filt.G, filt.R_v
    P_pred = prior.P
    F = C @ G
    R_tilde = _symmetrize(C @ P_pred @ C.T + R_v)
    lower = np.linalg.cholesky(R_tilde)  # R~ = S~ S~^T
    Rinv_F = cho_solve((lower, True), F)
    P_d = _symmetrize(np.linalg.inv(F.T @ Rinv_F))
    M = P_d @ Rinv_F.T  # (F^T R~^-1 F)^-1 F^T R~^-1, R~ symmetric
    innovation = measurement - prior.x @ C.T
    d_hat = innovation @ M.T
    x_star = prior.x + d_hat @ G.T
    GM = G @ M
    I_GMC = np.eye(n) - GM @ C
    P_star = _symmetrize(I_GMC @ P_pred @ I_GMC.T + GM @ R_v @ GM.T)
    if p > q:
        S_star = -GM @ R_v
        I_FM = np.eye(p) - F @ M
        R_star = I_FM @ R_tilde @ I_FM.T
        U, _, _ = np.linalg.svd(solve_triangular(lower, F, lower=True), full_matrices=True)
        alpha = solve_triangular(lower, U[:, q:], lower=True, trans="T").T  # [0 I] U^T S~^-1 (Theorem 8)
        V = P_star @ C.T + S_star
        K = V @ alpha.T @ np.linalg.solve(alpha @ R_star @ alpha.T, alpha)
        x = x_star + (measurement - x_star @ C.T) @ K.T
        P = _symmetrize(P_star - K @ V.T)
    else:  # p = q: the innovation after the input estimate is zero, nothing is left to correct with
        x, P = x_star, P_star
    return GDMBelief(x=x, P=P), d_hat, readonly(P_d)


def gdm_step(filt: GillijnsDeMoorFilter, belief: GDMBelief, u_prev: ArrayLike,
             y: ArrayLike) -> tuple[GDMBelief, FloatArray, FloatArray]:
    """One sample: :func:`gdm_predict` with ``u[k-1]`` then :func:`gdm_update` with ``y[k]``.

    Returns ``(belief at k, d^[k-1], P_d[k-1])``.
    """
    return gdm_update(filt, gdm_predict(filt, belief, u_prev), y)


@dataclass(frozen=True, eq=False)
class GDMRun:
    """A whole-sequence run of the Gillijns-De Moor filter.

    Index alignment: ``x_hat[k]`` uses ``y[0..k]``; ``d_hat[k-1]`` (the estimate of ``d[k-1]``) is
    computed at time ``k`` from ``y[k]``, so ``d_hat`` has ``T - 1`` rows and ``d_hat[j]`` estimates
    ``d[j]``, ``j = 0 .. T - 2``.

    Attributes
    ----------
    x_hat : (*batch, T, n)
        State estimates.
    d_hat : (*batch, T - 1, q)
        Unknown-input estimates.
    P_x : (T, n, n)
        State error covariances.
    P_d : (T - 1, q, q)
        Input error covariances.
    """

    x_hat: FloatArray
    d_hat: FloatArray
    P_x: FloatArray
    P_d: FloatArray


def run_gdm(filt: GillijnsDeMoorFilter, x0: ArrayLike, P0: ArrayLike, u: ArrayLike, y: ArrayLike) -> GDMRun:
    """Run the filter over a measured sequence.

    Parameters
    ----------
    filt
        The filter model.
    x0, P0
        Mean ``(*batch, n)`` and covariance ``(n, n)`` of ``x[0]`` before ``y[0]``.
    u
        Known inputs ``(*batch, T, m)``; ``u[k]`` acts between ``k`` and ``k + 1`` (the last row is unused).
    y
        Measurements ``(*batch, T, p)``, ``T >= 2``.

    Returns
    -------
    GDMRun
        See its index alignment: ``d_hat[k-1]`` is estimated at time ``k``.
    """
    if not isinstance(filt, GillijnsDeMoorFilter):
        raise InvalidValueError(f"filt must be a GillijnsDeMoorFilter; got {type(filt).__name__}")
    inputs = _trailing("u", u, filt.m, f"(known inputs, m = {filt.m})")
    outputs = _trailing("y", y, filt.p, f"(measurements, p = {filt.p})")
    if outputs.ndim < 2 or outputs.shape[-2] < 2:
        raise DimensionError(f"y must be (..., T, p) with T >= 2 samples; got shape {outputs.shape}")
    if inputs.ndim < 2 or inputs.shape[-2] != outputs.shape[-2]:
        raise DimensionError(
            f"u must be (..., T, m) with the T = {outputs.shape[-2]} samples of y; got shape {inputs.shape}"
        )
    T = outputs.shape[-2]
    belief = gdm_initial(filt, x0, P0, outputs[..., 0, :])
    batch = np.broadcast_shapes(belief.x.shape[:-1], outputs.shape[:-2], inputs.shape[:-2])
    x_hat = np.empty((*batch, T, filt.n))
    d_hat = np.empty((*batch, T - 1, filt.q))
    P_x = np.empty((T, filt.n, filt.n))
    P_d = np.empty((T - 1, filt.q, filt.q))
    x_hat[..., 0, :], P_x[0] = belief.x, belief.P
    for k in range(1, T):
        belief, d, cov = gdm_step(filt, belief, inputs[..., k - 1, :], outputs[..., k, :])
        x_hat[..., k, :], P_x[k] = belief.x, belief.P
        d_hat[..., k - 1, :], P_d[k - 1] = d, cov
    return GDMRun(x_hat=readonly(x_hat), d_hat=readonly(d_hat), P_x=readonly(P_x), P_d=readonly(P_d))


# --- low-pass -----------------------------------------------------------------------------------
def lowpass_coefficient(time_constant: float = LOWPASS_TIME_CONSTANT, dt: float = 0.04) -> float:
    """Pole ``a = exp(-dt / T_f)`` of the ZOH discretization of ``1 / (T_f s + 1)``.

    The discrete filter is ``z[k+1] = a z[k] + (1 - a) v[k]``, ``out[k] = z[k]``, i.e.
    ``(1 - a) / (z - a)``, the same as python-control's ``c2d(tf(1, [T_f, 1]), dt, "zoh")``.

    Raises
    ------
    InvalidValueError
        For a non-positive or non-finite ``time_constant`` or ``dt``.

    Examples
    --------
    The thesis' 0.32 s smoothing of the disturbance estimate, at the default step of 0.04 s:

    >>> round(lowpass_coefficient(0.32, 0.04), 4)
    0.8825
    """
    tau = positive_scalar("time_constant", time_constant)
    step = positive_scalar("dt", dt)
    return float(np.exp(-step / tau))


def lowpass_step(state: FloatArray, value: FloatArray, coefficient: float) -> tuple[FloatArray, FloatArray]:
    """One sample of the ZOH low-pass: returns ``(out[k], z[k+1])`` with ``out[k] = z[k]``.

    ``state`` is ``z[k]``, ``value`` the filter input ``v[k]`` (same shape), ``coefficient`` the pole
    ``a`` of :func:`lowpass_coefficient`; ``z[k+1] = a z[k] + (1 - a) v[k]``.
    """
    return state, coefficient * state + (1.0 - coefficient) * value


# --- UDEB ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class UDEBDesign:
    """A designed UDEB current estimator (thesis eqs. 3.35-3.36) on the augmented state ``[x; x_d]``.

    Attributes
    ----------
    system
        The discrete plant model (its ``G`` is not used: the disturbance is assumed to enter through ``B``).
    A_a, B_a, C_a
        ``[[Phi, B], [0, I]]``, ``[B; 0]``, ``[C, 0]``.
    L
        ``(n + m, p)`` estimator gain.
    poles
        The requested estimator eigenvalues.
    estimator_eigenvalues
        Eigenvalues of ``A_a - L C_a A_a`` (equal to ``poles``, checked).
    """

    system: LinearSystem
    A_a: FloatArray
    B_a: FloatArray
    C_a: FloatArray
    L: FloatArray
    poles: ComplexArray
    estimator_eigenvalues: ComplexArray

    @property
    def n(self) -> int:
        """Plant-model states."""
        return int(self.system.n)

    @property
    def m(self) -> int:
        """Inputs (and estimated input disturbances)."""
        return int(self.B_a.shape[1])

    @property
    def p(self) -> int:
        """Measurements."""
        return int(self.C_a.shape[0])

    @property
    def state_dim(self) -> int:
        """Estimator states ``n + m``."""
        return int(self.A_a.shape[0])

    @property
    def estimator_matrix(self) -> FloatArray:
        """``A_a - L C_a A_a``, the error dynamics ``e[k+1] = (A_a - L C_a A_a) e[k]``."""
        return self.A_a - self.L @ self.C_a @ self.A_a


def _match_poles(placed: ComplexArray, requested: ComplexArray) -> float:
    """Largest distance after pairing each requested pole with its nearest unused placed one."""
    remaining = list(placed)
    worst = 0.0
    for pole in requested:
        distances = [abs(pole - value) for value in remaining]
        index = int(np.argmin(distances))
        worst = max(worst, float(distances[index]))
        remaining.pop(index)
    return worst


def design_udeb(system: LinearSystem, *, poles: Sequence[complex], C: ArrayLike | None = None) -> UDEBDesign:
    """Design the UDEB current estimator by pole placement and duality (thesis eqs. 3.35-3.36).

    Parameters
    ----------
    system
        Discrete model ``(Phi, B)`` (e.g. ``lateral_model().discretize(0.04)``); ``D`` must be zero.
    poles
        ``n + m`` eigenvalues of the estimator ``A_a - L C_a A_a``, inside the unit circle, complex ones
        in conjugate pairs; a value may repeat at most ``rank(C_a A_a)`` times.
    C
        ``(p, n)`` measured outputs (default: ``system.C``).

    Returns
    -------
    UDEBDesign
        ``L = K^T`` with ``K = place(A_a^T, A_a^T C_a^T, poles)``.

    Raises
    ------
    InvalidValueError
        For a continuous system, a nonzero ``D``, poles of the wrong count, outside the unit circle or
        repeated too often, an augmented pair ``(A_a, C_a A_a)`` that is not observable (``B`` must have
        full column rank and ``[[Phi - I, B], [C, 0]]`` full column rank), or a placement that misses
        the requested poles.
    DimensionError
        For a ``C`` of the wrong shape.
    """
    if not isinstance(system, LinearSystem):
        raise InvalidValueError(f"system must be a LinearSystem; got {type(system).__name__}")
    if not system.is_discrete:
        raise InvalidValueError("system must be discrete (dt set); use system.discretize(dt)")
    n, m = system.n, system.m
    C_meas = system.C if C is None else as_matrix("C", C, (None, n), f"(p, n) with n = {n} states")
    if C is None and np.any(system.D != 0.0):
        raise InvalidValueError("system.D must be zero: the UDEB's measurement y = C x has no feedthrough")
    p = C_meas.shape[0]
    try:
        requested = np.asarray(poles, dtype=complex)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"poles must be numbers; got {poles!r}") from exc
    size = n + m
    if requested.shape != (size,):
        raise InvalidValueError(
            f"poles must hold n + m = {n} + {m} = {size} estimator eigenvalues (plant states and input "
            f"disturbances); got {requested.size}"
        )
    if not np.all(np.isfinite(requested)) or np.any(np.abs(requested) >= 1.0):
        raise InvalidValueError(f"poles must lie inside the unit circle; got {requested.tolist()}")
    if _match_poles(np.conj(requested), requested) > 1e-12:
        raise InvalidValueError(f"poles: complex poles must come in conjugate pairs; got {requested.tolist()}")
    A_a = np.block([[system.A, system.B], [np.zeros((m, n)), np.eye(m)]])
    B_a = np.vstack([system.B, np.zeros((m, m))])
    C_a = np.hstack([C_meas, np.zeros((p, m))])
    dual_B = A_a.T @ C_a.T
    observability = np.vstack([C_a @ A_a @ np.linalg.matrix_power(A_a, i) for i in range(size)])
    rank = matrix_rank(observability)
    if rank < size:
        raise InvalidValueError(
            f"the augmented pair (A_a, C_a A_a) is not observable (rank {rank} < n + m = {size}): the input "
            "disturbances cannot be told apart from the measurements; B needs full column rank and "
            "[[Phi - I, B], [C, 0]] full column rank (measure more states)"
        )
    values, counts = np.unique(np.round(requested, 12), return_counts=True)
    rank_dual = matrix_rank(dual_B)
    if np.any(counts > rank_dual):
        raise InvalidValueError(
            f"poles: a pole may repeat at most rank(C_a A_a) = {rank_dual} times; got "
            f"{dict(zip(values.tolist(), counts.tolist(), strict=True))}"
        )
    target = requested.real if np.all(requested.imag == 0.0) else requested
    try:
        with warnings.catch_warnings():
            # the robustness iteration of place_poles may stop early; the placement is checked below
            warnings.simplefilter("ignore", UserWarning)
            K = np.real(place_poles(A_a.T, dual_B, target).gain_matrix)
    except ValueError as exc:
        raise InvalidValueError(f"poles could not be placed: {exc}") from exc
    L = K.T
    eigenvalues = np.linalg.eigvals(A_a - L @ C_a @ A_a)
    if _match_poles(eigenvalues, requested) > POLE_TOLERANCE:
        raise InvalidValueError(
            f"poles could not be placed accurately (got {np.round(eigenvalues, 6).tolist()}); spread the poles apart"
        )
    return UDEBDesign(system=system, A_a=readonly(A_a), B_a=readonly(B_a), C_a=readonly(C_a), L=readonly(L),
                      poles=readonly(requested), estimator_eigenvalues=readonly(eigenvalues))


def udeb_predict(design: UDEBDesign, x_a: FloatArray, u: FloatArray) -> FloatArray:
    """Prediction ``A_a x^a[k] + B_a u[k]`` (``x_a (*b, n + m)``, ``u (*b, m)`` the input that reached the plant)."""
    if x_a.shape[-1] != design.state_dim or u.shape[-1] != design.m:
        raise DimensionError(
            f"x_a must be (..., {design.state_dim}) and u (..., {design.m}); got {x_a.shape} and {u.shape}"
        )
    return x_a @ design.A_a.T + u @ design.B_a.T


def udeb_correct(design: UDEBDesign, prediction: FloatArray, y: FloatArray) -> FloatArray:
    """Current-estimator correction ``x^a[k+1] = x^a- + L (y[k+1] - C_a x^a-)`` with the newest measurement."""
    if prediction.shape[-1] != design.state_dim or y.shape[-1] != design.p:
        raise DimensionError(
            f"prediction must be (..., {design.state_dim}) and y (..., {design.p}); got {prediction.shape} "
            f"and {y.shape}"
        )
    return prediction + (y - prediction @ design.C_a.T) @ design.L.T


def udeb_step(design: UDEBDesign, x_a: FloatArray, u: FloatArray, y_next: FloatArray) -> FloatArray:
    """Thesis eq. 3.36: ``x^a[k+1] = (A_a - L C_a A_a) x^a[k] + L y[k+1] + (B_a - L C_a B_a) u[k]``."""
    return udeb_correct(design, udeb_predict(design, x_a, u), y_next)


def udeb_disturbance(design: UDEBDesign, x_a: FloatArray) -> FloatArray:
    """The input-disturbance estimate ``x^_d`` (last ``m`` entries of ``x^a``)."""
    return x_a[..., design.n:]
