"""The robustness campaign on an identified model: Monte Carlo and k-sigma samples of its derivatives.

``uavtrack robustness run --model FILE --uncertainty model`` (docs/theory/robustness-campaign.md, campaigns on an
identified model). The derivatives named by the model's ``[uncertainty]`` table are drawn from the normal
distribution ``N(theta_hat, Sigma)`` of the identification (group ``"mc"``), or put on the ellipsoids
``(theta - theta_hat)^T Sigma^+ (theta - theta_hat) = k^2`` for ``k = 1, 2, 3`` (groups ``"k1"``, ``"k2"``,
``"k3"``): first the ``2m`` principal-axis points ``theta_hat +- k sqrt(lambda_i) u_i``, then seeded points
distributed uniformly on the ellipsoid's surface. A semidefinite covariance is used on its range (rank ``m``):
samples and points never leave ``theta_hat + range(Sigma)``. Derivatives without an uncertainty stay at their
estimates.

The actuator, the delay, the inertias and the estimate lag are not identified: they keep the thesis' rules at
the campaign level ``L`` (binary corners ``p_nom (1 +- L scale)`` and ``T_e in {0, T_e(L)}``), and every
derivative sample is combined with each of their ``2^q`` corners, as the thesis campaign combines its corners:
run ``c`` of a group is sample ``s = c // 2^q`` with corner ``j = c % 2^q``.

Random streams are addressed, never chained: sample ``s`` of group ``g`` (0 for ``"mc"``, ``k`` for ``"k<k>"``)
draws from ``SeedSequence(seed, spawn_key=(3, g, s))`` only, the same at every level, so results do not
depend on chunking. Pure functions: no file I/O, no plotting.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._types import FloatArray
from ..._validation import whole_number
from ...errors import InvalidValueError
from ...models.aircraft_model import DERIVATIVES, AircraftModel
from ...sim.robust.corner_plants import CornerLayout
from .corners import LagRule, corner_count, corner_values
from .parameters import UncertainParameter

__all__ = [
    "ELLIPSOID_K",
    "GROUPS",
    "GROUP_LABELS",
    "MODEL_STREAM",
    "NON_IDENTIFIED_NOTE",
    "DerivativeUncertainty",
    "check_campaign_model",
    "derivative_samples",
    "derivative_uncertainty",
    "ellipsoid_points",
    "model_layout",
    "model_parameter_set",
    "model_run_values",
    "non_identified",
    "normal_samples",
    "runs_per_sample",
]

MODEL_STREAM = 3
"""First spawn-key entry of the derivative samples (1: per-corner noise, 2: thesis Monte Carlo)."""
ELLIPSOID_K = (1, 2, 3)
"""The ``k`` of the k-sigma ellipsoids."""
GROUPS = ("mc", "k1", "k2", "k3")
"""The sample groups of a model campaign, in block order (Monte Carlo, then the ellipsoids)."""
GROUP_LABELS = {"mc": "Monte Carlo N(theta_hat, Sigma)", "k1": "1-sigma ellipsoid", "k2": "2-sigma ellipsoid",
                "k3": "3-sigma ellipsoid"}
"""How the reports name each group."""
NON_IDENTIFIED_NOTE = ("the actuator (T_act, xi_act), the delay (T_d), the inertias (minimax) and the estimator lag "
                       "(T_e) are not identified: they follow the thesis' rules at the level L (binary corners "
                       "p_nom (1 +- L), T_e in {0, T_e(L)}), every derivative sample combined with each of their "
                       "corners")
"""The line the outputs state about the parameters the model file does not identify."""
_RANGE_RTOL = 1e-12
"""Eigenvalues below this fraction of the largest are the covariance's null space."""


@dataclass(frozen=True, eq=False)
class DerivativeUncertainty:
    """The identified distribution of some derivatives: estimates ``theta_hat`` and covariance ``Sigma``.

    Parameters
    ----------
    names : tuple of str
        The derivatives with an uncertainty, in the covariance's order.
    estimate : ndarray, shape (n,)
        ``theta_hat`` of ``names``.
    covariance : ndarray, shape (n, n)
        ``Sigma``: symmetric, positive semidefinite.

    Attributes
    ----------
    eigenvalues : ndarray, shape (m,)
        The positive eigenvalues ``lambda_i`` of ``Sigma`` (its range, rank ``m``), largest first.
    axes : ndarray, shape (n, m)
        The unit eigenvectors ``u_i``, each signed so that its largest entry is positive (a canonical choice,
        so that the principal-axis points are numbered the same way on every machine that agrees on ``eigh``).
    """

    names: tuple[str, ...]
    estimate: FloatArray
    covariance: FloatArray
    eigenvalues: FloatArray = field(init=False, repr=False)
    axes: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        estimate = np.asarray(self.estimate, dtype=float).reshape(-1)
        covariance = np.asarray(self.covariance, dtype=float)
        n = len(self.names)
        if estimate.shape != (n,) or covariance.shape != (n, n):
            raise InvalidValueError(f"derivative uncertainty: expected an estimate of {n} and a {n} x {n} covariance; "
                                    f"got {estimate.shape} and {covariance.shape}")
        if not (np.all(np.isfinite(estimate)) and np.all(np.isfinite(covariance))):
            raise InvalidValueError("derivative uncertainty: estimate and covariance must be finite")
        symmetric = (covariance + covariance.T) / 2.0
        if n:
            values, vectors = np.linalg.eigh(symmetric)
            largest = float(values.max(initial=0.0))
            keep = values > _RANGE_RTOL * largest if largest > 0.0 else np.zeros(n, dtype=bool)
            order = np.argsort(-values[keep], kind="stable")
            eigenvalues, axes = values[keep][order], vectors[:, keep][:, order]
            flip = np.sign(axes[np.argmax(np.abs(axes), axis=0), np.arange(axes.shape[1])])
            axes = axes * np.where(flip == 0.0, 1.0, flip)[None, :]
        else:
            eigenvalues, axes = np.zeros(0), np.zeros((0, 0))
        for name, value in (("estimate", estimate), ("covariance", symmetric), ("eigenvalues", eigenvalues),
                            ("axes", axes)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def rank(self) -> int:
        """``m``: the dimension of the covariance's range."""
        return int(self.eigenvalues.size)

    def quadratic_form(self, theta: ArrayLike) -> FloatArray:
        """``(theta - theta_hat)^T Sigma^+ (theta - theta_hat)`` per row (``Sigma^+`` on the range), shape (N,)."""
        deviation = np.atleast_2d(np.asarray(theta, dtype=float)) - self.estimate[None, :]
        if not self.rank:
            return np.zeros(deviation.shape[0])
        coordinates = deviation @ self.axes / np.sqrt(self.eigenvalues)[None, :]
        return np.asarray(np.einsum("ni,ni->n", coordinates, coordinates))

    def _map(self, whitened: FloatArray) -> FloatArray:
        """``theta_hat + U diag(sqrt(lambda)) w`` per row of ``whitened (N, m)``."""
        if not self.rank:
            return np.repeat(self.estimate[None, :], whitened.shape[0], axis=0)
        return self.estimate[None, :] + (whitened * np.sqrt(self.eigenvalues)[None, :]) @ self.axes.T


def _sample_ids(samples: int | ArrayLike) -> NDArray[np.int64]:
    if np.ndim(samples) == 0:
        return np.arange(whole_number("samples", samples), dtype=np.int64)
    ids = np.asarray(samples)
    if ids.ndim != 1 or (ids.size and ids.dtype.kind not in "iu") or (ids.size and ids.min() < 0):
        raise InvalidValueError(f"samples must be a count or a 1-D array of sample ids >= 0; got {samples!r}")
    return ids.astype(np.int64)


def _rng(seed: int, group: int, sample: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(MODEL_STREAM, group, sample)))


def normal_samples(uncertainty: DerivativeUncertainty, samples: int | ArrayLike, seed: int) -> FloatArray:
    """Draws ``(N, n)`` from ``N(theta_hat, Sigma)``, sample ``s`` from ``SeedSequence(seed, (3, 0, s))``.

    ``theta = theta_hat + U diag(sqrt(lambda)) z`` with ``z ~ N(0, I_m)``: on the covariance's range, exact
    ``theta_hat`` for a zero covariance.

    Examples
    --------
    >>> u = DerivativeUncertainty(("Lp",), np.array([-16.0]), np.array([[0.25]]))
    >>> normal_samples(u, 3, seed=0).shape
    (3, 1)
    """
    ids = _sample_ids(samples)
    base = whole_number("seed", seed)
    whitened = np.array([_rng(base, 0, int(s)).standard_normal(uncertainty.rank) for s in ids]).reshape(
        ids.size, uncertainty.rank)
    return uncertainty._map(whitened)


def ellipsoid_points(uncertainty: DerivativeUncertainty, k: float, samples: int | ArrayLike, seed: int) -> FloatArray:
    """Points ``(N, n)`` on ``(theta - theta_hat)^T Sigma^+ (theta - theta_hat) = k^2``.

    Point ``s < 2m`` is the principal-axis point ``theta_hat + (-1)^s k sqrt(lambda_i) u_i``, ``i = s // 2``;
    point ``s >= 2m`` is uniformly distributed on the surface: ``w = z / |z|`` with ``z ~ N(0, I_m)`` from
    ``SeedSequence(seed, (3, k, s))``, ``theta = theta_hat + k U diag(sqrt(lambda)) w``. A zero covariance
    (``m = 0``) has no ellipsoid: every point is ``theta_hat``.

    Examples
    --------
    >>> u = DerivativeUncertainty(("Lp", "Nr"), np.array([-16.0, -2.8]), np.diag([4.0, 0.01]))
    >>> ellipsoid_points(u, 2, 2, seed=0)  # theta_hat +- 2 sigma along the largest axis
    array([[-12. ,  -2.8],
           [-20. ,  -2.8]])
    """
    scale = float(k)
    if not (math.isfinite(scale) and scale > 0.0):
        raise InvalidValueError(f"k must be a finite number > 0; got {k!r}")
    ids = _sample_ids(samples)
    base = whole_number("seed", seed)
    m = uncertainty.rank
    whitened = np.zeros((ids.size, m))
    if not m:
        return uncertainty._map(whitened)
    for row, s in enumerate(ids):
        if s < 2 * m:
            whitened[row, s // 2] = scale if s % 2 == 0 else -scale
        else:
            z = _rng(base, round(scale), int(s)).standard_normal(m)
            norm = float(np.linalg.norm(z))
            whitened[row] = scale * (z / norm if norm > 0.0 else np.eye(m)[0])
    return uncertainty._map(whitened)


def derivative_samples(uncertainty: DerivativeUncertainty, group: str, samples: int | ArrayLike,
                       seed: int) -> FloatArray:
    """The derivative values ``(N, n)`` of group ``"mc"`` (:func:`normal_samples`) or ``"k1"``-``"k3"``
    (:func:`ellipsoid_points`)."""
    if group == "mc":
        return normal_samples(uncertainty, samples, seed)
    if group not in GROUPS:
        raise InvalidValueError(f"group must be one of {', '.join(GROUPS)}; got {group!r}")
    return ellipsoid_points(uncertainty, int(group[1:]), samples, seed)


def derivative_uncertainty(model: AircraftModel) -> DerivativeUncertainty:
    """The :class:`DerivativeUncertainty` of a model's ``[uncertainty]`` table (estimates: its derivatives)."""
    if model.covariance is None:
        raise InvalidValueError(f"model {model.name} has no [uncertainty] table (standard errors or a covariance)")
    estimate = np.array([getattr(model.parameters, name) for name in model.covariance_names], dtype=float)
    return DerivativeUncertainty(tuple(model.covariance_names), estimate, np.asarray(model.covariance))


def model_inertias(model: AircraftModel) -> tuple[float, float, float] | None:
    """``(Ix, Ixz, Iz)`` of a model: its file's inertias, else from ``G^-1 = [[Ix, -Ixz], [-Ixz, Iz]]``.

    ``None`` when the disturbance block is not the inverse of a positive definite inertia matrix.
    """
    if model.inertia_kg_m2 is not None:
        i = model.inertia_kg_m2
        return float(i["Ix"]), float(i["Ixz"]), float(i["Iz"])
    G = np.asarray(model.disturbance_matrix, dtype=float)
    if not np.allclose(G, G.T, rtol=1e-9, atol=0.0):
        return None
    try:
        inertia = np.linalg.inv(G)
    except np.linalg.LinAlgError:
        return None
    Ix, Ixz, Iz = float(inertia[0, 0]), float(-inertia[0, 1]), float(inertia[1, 1])
    return (Ix, Ixz, Iz) if Ix > 0.0 and Iz > 0.0 and Ix * Iz - Ixz * Ixz > 0.0 else None


def check_campaign_model(model: AircraftModel, with_inertias: bool, sample_time: float) -> None:
    """Refuse, in one line, a model the model campaign cannot fly.

    Raises
    ------
    InvalidValueError
        No ``[uncertainty]`` table; a 1st-order actuator (the corner plants model 2nd-order servos); a sample
        time other than the campaign's (the estimator effects are defined at 25 Hz); for the minimax tracker,
        no inertias (neither in the file nor from a symmetric, positive definite disturbance block).
    """
    if model.covariance is None:
        raise InvalidValueError(f"--uncertainty model: model {model.name} has no [uncertainty] table (standard "
                                "errors or a covariance of its derivatives); add one (docs/theory/aircraft-models.md) "
                                "or use --uncertainty thesis")
    if model.actuator.order != 2:
        raise InvalidValueError(f"--uncertainty model: model {model.name} has a 1st-order actuator; the robustness "
                                "corner plants model 2nd-order servos (T_act, xi_act)")
    if not math.isclose(model.sample_time, sample_time, rel_tol=1e-12, abs_tol=0.0):
        raise InvalidValueError(f"--uncertainty model: model {model.name} samples at {model.sample_time:g} s; the "
                                f"campaign's estimator effects (noise, GPS saw, lag) are defined at {sample_time:g} s")
    if with_inertias and model_inertias(model) is None:
        raise InvalidValueError(f"--uncertainty model: model {model.name} gives no inertias (neither "
                                "[disturbance.inertia_kg_m2] nor a symmetric positive definite disturbance matrix); "
                                "the minimax campaign varies Ix, Ixz and Iz")


def model_parameter_set(model: AircraftModel, with_inertias: bool) -> tuple[UncertainParameter, ...]:
    """The parameters of a model campaign in the thesis' order, with the model's nominal values.

    The eight derivatives (at the model's estimates; varied by the sampler, never by the level, and free to
    change sign: ``keep_sign=False``), then ``T_act = 1 / w_n``, ``xi_act``, ``T_d`` (the model's actuator and
    delay), for the minimax tracker ``Ix, Ixz, Iz`` (:func:`model_inertias`), and ``T_e``.
    """
    units = {"Lp": "1/s", "Lr": "1/s", "Np": "1/s", "Nr": "1/s"}
    derivatives = tuple(UncertainParameter(name, float(getattr(model.parameters, name)), 1.0,
                                           units.get(name, "1/s^2"), "derivative", keep_sign=False)
                        for name in DERIVATIVES)
    actuator = model.actuator
    rest = [UncertainParameter("T_act", 1.0 / actuator.natural_frequency, 1.0, "s", "actuator"),
            UncertainParameter("xi_act", float(actuator.damping or 0.0), 1.0, "-", "actuator"),
            UncertainParameter("T_d", float(model.input_delay), 1.0, "s", "delay")]
    if with_inertias:
        inertias = model_inertias(model)
        if inertias is None:
            raise InvalidValueError(f"model {model.name} gives no inertias for the minimax campaign")
        rest += [UncertainParameter(name, value, 1.0, "kg m^2", "inertia")
                 for name, value in zip(("Ix", "Ixz", "Iz"), inertias, strict=True)]
    rest.append(UncertainParameter("T_e", 0.0, 1.0, "s", "lag"))
    return (*derivatives, *rest)


def model_layout(model: AircraftModel) -> CornerLayout:
    """The corner-plant layout of a model: its 3-state order, its derivatives, limits, disturbance and washout."""
    return CornerLayout(states=tuple(model.lateral_model().state_names), derivatives=DERIVATIVES,
                        input_limits=tuple(float(v) for v in model.actuator.input_limits),
                        disturbance_matrix=tuple(map(tuple, np.asarray(model.disturbance_matrix).tolist())),
                        washout_corner=float(model.washout_corner))


def non_identified(parameters: Sequence[UncertainParameter]) -> tuple[UncertainParameter, ...]:
    """The parameters the thesis' level rules vary in a model campaign: every one but the derivatives."""
    return tuple(p for p in parameters if p.kind != "derivative")


def runs_per_sample(parameters: Sequence[UncertainParameter]) -> int:
    """``2^q``: the binary corners of the ``q`` non-identified parameters each derivative sample is flown with."""
    return corner_count(len(non_identified(parameters)))


def model_run_values(parameters: Sequence[UncertainParameter], uncertainty: DerivativeUncertainty, group: str,
                     level_pct: float, runs: ArrayLike, seed: int, te_rule: LagRule = "clamp") -> FloatArray:
    """Parameter values ``(N, n)`` (columns in ``parameters`` order) of runs ``c`` of one group at one level.

    Run ``c`` is derivative sample ``s = c // 2^q`` of ``group`` (:func:`derivative_samples`; the derivatives
    without uncertainty at their nominal values) with corner ``j = c % 2^q`` of the non-identified parameters
    at level ``L`` (:func:`~uavtrack.analysis.robustness.corners.corner_values`).

    Examples
    --------
    >>> from uavtrack.models.aircraft_file import load_aircraft_model
    >>> model = load_aircraft_model("NOMINAL")
    >>> params = model_parameter_set(model, with_inertias=False)
    >>> zero = DerivativeUncertainty(("Lp",), np.array([model.parameters.Lp]), np.zeros((1, 1)))
    >>> values = model_run_values(params, zero, "mc", 10.0, np.arange(16), seed=0)
    >>> values.shape, bool(np.all(values[:, 0] == model.parameters.Lp))
    ((16, 12), True)
    """
    params = tuple(parameters)
    ids = _sample_ids(runs)
    rest = non_identified(params)
    per_sample = corner_count(len(rest))
    sample_ids, corner_ids = ids // per_sample, ids % per_sample
    names = [p.name for p in params]
    values = np.empty((ids.size, len(params)))
    values[:, :] = np.array([p.nominal for p in params])[None, :]
    unique, inverse = np.unique(sample_ids, return_inverse=True)
    drawn = derivative_samples(uncertainty, group, unique, seed)[inverse]
    for j, name in enumerate(uncertainty.names):
        if name not in names:
            raise InvalidValueError(f"the uncertain derivative {name} is not a campaign parameter")
        values[:, names.index(name)] = drawn[:, j]
    columns = [names.index(p.name) for p in rest]
    values[:, columns] = corner_values(rest, level_pct, corner_ids, te_rule=te_rule)
    return values
