"""A lateral-directional aircraft model as read from a model file (docs/theory/aircraft-models.md).

:class:`AircraftModel` holds what the design and the truth plants of :mod:`uavtrack.models.ultrastick`
take: the 3-state derivatives (:class:`~uavtrack.models.ultrastick.LateralParameters`), the optional
4-state model ``[v, p, r, phi]``, the disturbance matrix, the actuator, the input delay, the washout and
the sample time, plus the trim airspeed, the sign conventions, the provenance and the optional
uncertainty of the derivatives. Building one checks it: every (A, B) stabilizable, the covariance
symmetric and positive semidefinite. The file format and its loader are in
:mod:`uavtrack.models.aircraft_file`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._types import FloatArray
from .._validation import readonly
from ..conventions import DEG
from ..errors import DimensionError, InvalidValueError, NotStabilizableError
from ..linalg.structure import matrix_rank
from .linear import LinearSystem, block_diagonal, second_order_lag
from .plant import SampledPlant
from .ultrastick import INPUTS, LateralParameters, design_model, lateral_model, sideslip_model, truth_plant

__all__ = ["Actuator", "AircraftModel", "Provenance", "beta_to_v_form", "uncontrollable_modes"]

DERIVATIVES = ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr")
"""Names of the 3-state derivatives, in the order of :class:`LateralParameters`."""

STABILITY_MARGIN = 1e-9
"""A continuous mode with ``Re(lambda) >= -STABILITY_MARGIN * max(1, |A|)`` counts as unstable or marginal."""

PSD_RTOL = 1e-10
"""Relative tolerance of the symmetry and positive-semidefiniteness checks of a covariance."""


@dataclass(frozen=True)
class Actuator:
    """Surface actuator of both inputs: a unit-DC-gain lag, the limits and an optional rate limit.

    ``order`` 2 is ``w^2 / (s^2 + 2 zeta w s + w^2)`` (the package's), ``order`` 1 is ``w / (s + w)``
    (``damping`` is then ``None``); ``w = 2 pi natural_frequency_hz``. The linear truth plants apply
    the limits but not the rate limit, which is recorded for the nonlinear loops.
    """

    order: int
    natural_frequency_hz: float
    damping: float | None
    aileron_limit_deg: float
    rudder_limit_deg: float
    rate_limit_deg_s: float | None = None

    @property
    def natural_frequency(self) -> float:
        """``w`` [rad/s]: ``2 pi`` times :attr:`natural_frequency_hz`."""
        return 2.0 * np.pi * self.natural_frequency_hz

    @property
    def input_limits(self) -> FloatArray:
        """``[delta_a, delta_r]`` limits [rad]."""
        return np.array([self.aileron_limit_deg * DEG, self.rudder_limit_deg * DEG])

    def system(self) -> LinearSystem:
        """The continuous actuator from ``[delta_a_cmd, delta_r_cmd]`` to ``[delta_a, delta_r]``."""
        if self.order == 2:
            return second_order_lag(self.natural_frequency, float(self.damping or 0.0), INPUTS)
        lags = [LinearSystem(A=np.array([[-self.natural_frequency]]), B=np.array([[self.natural_frequency]]),
                             C=np.array([[1.0]]), state_names=(f"{s}_act",), input_names=(f"{s}_cmd",),
                             output_names=(s,)) for s in INPUTS]
        return block_diagonal(*lags)


@dataclass(frozen=True)
class Provenance:
    """Where a model comes from: a short ``source``, the full ``citation``, the ``date`` (ISO) and ``notes``."""

    source: str
    citation: str
    date: str
    notes: str = ""


@dataclass(frozen=True)
class AircraftModel:
    """A validated lateral-directional model: what the designs and truth plants take, and its record.

    Attributes
    ----------
    name : str
        The model's name (``NOMINAL`` for the packaged ``ultrastick-nominal.toml``).
    parameters : LateralParameters
        The 3-state derivatives (package signs); from the 4-state model's ``p`` and ``r`` rows when
        the file gives only that form.
    sideslip_A, sideslip_B : ndarray or None
        The 4-state model ``[v, p, r, phi]`` (v in m/s), shapes (4, 4) and (4, 2), or ``None``.
    disturbance_matrix : ndarray, shape (2, 2)
        Rows ``p'``, ``r'`` of ``G`` for the torques ``[d_L, d_N]`` [1 / (kg m^2)].
    trim_airspeed : float
        Trim airspeed [m/s].
    sample_time, input_delay, washout_corner : float
        [s], [s], [rad/s].
    actuator : Actuator
        The surface actuators and limits.
    covariance : ndarray or None
        Covariance of the derivatives ``covariance_names`` (square, symmetric, positive semidefinite).
    """

    name: str
    description: str
    parameters: LateralParameters
    disturbance_matrix: FloatArray
    trim_airspeed: float
    sample_time: float
    input_delay: float
    washout_corner: float
    actuator: Actuator
    provenance: Provenance
    conventions: dict[str, str]
    three_state_given: bool = True
    sideslip_A: FloatArray | None = None
    sideslip_B: FloatArray | None = None
    inertia_kg_m2: dict[str, float] | None = None
    covariance: FloatArray | None = None
    covariance_names: tuple[str, ...] = ()
    origin: str = ""
    format_version: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "disturbance_matrix", readonly(self.disturbance_matrix, float))
        if self.disturbance_matrix.shape != (2, 2):
            raise DimensionError(f"disturbance matrix must be 2 x 2; got shape {self.disturbance_matrix.shape}")
        if (self.sideslip_A is None) != (self.sideslip_B is None):
            raise InvalidValueError("sideslip_A and sideslip_B must be given together")
        if self.sideslip_A is not None and self.sideslip_B is not None:
            object.__setattr__(self, "sideslip_A", readonly(self.sideslip_A, float))
            object.__setattr__(self, "sideslip_B", readonly(self.sideslip_B, float))
            if self.sideslip_A.shape != (4, 4) or self.sideslip_B.shape != (4, 2):
                raise DimensionError(f"the 4-state model must have A (4, 4) and B (4, 2); got "
                                     f"{self.sideslip_A.shape} and {self.sideslip_B.shape}")
        steps = self.input_delay / self.sample_time
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
            raise InvalidValueError(f"delay.input_delay_s must be a whole number (>= 1) of samples of "
                                    f"{self.sample_time} s; got {self.input_delay} s = {steps:.6g} samples")
        if self.covariance is not None:
            object.__setattr__(self, "covariance", readonly(_checked_covariance(self.covariance,
                                                                                self.covariance_names)))
        self._check_stabilizable()

    @property
    def input_delay_steps(self) -> int:
        """The input delay in whole samples (the truth plants' integer delay)."""
        return int(round(self.input_delay / self.sample_time))

    @property
    def states(self) -> str:
        """Which forms the file gave: ``"3"``, ``"4"`` or ``"3+4"``."""
        forms = (["3"] if self.three_state_given else []) + (["4"] if self.sideslip_A is not None else [])
        return "+".join(forms)

    @property
    def standard_errors(self) -> dict[str, float]:
        """Standard error of each derivative that has one (the square roots of the covariance's diagonal)."""
        if self.covariance is None:
            return {}
        return {name: float(np.sqrt(self.covariance[i, i])) for i, name in enumerate(self.covariance_names)}

    def lateral_model(self) -> LinearSystem:
        """The continuous 3-state model ``[p, r, phi]`` (:func:`~uavtrack.models.ultrastick.lateral_model`)."""
        return lateral_model(self.parameters, disturbance=self.disturbance_matrix)

    def sideslip_model(self) -> LinearSystem:
        """The continuous 4-state model ``[v, p, r, phi]``; :class:`InvalidValueError` when the file has none."""
        if self.sideslip_A is None or self.sideslip_B is None:
            raise InvalidValueError(f"model {self.name} has no 4-state form ([four_state] or [four_state_beta])")
        return sideslip_model(A=self.sideslip_A, B=self.sideslip_B, disturbance=self.disturbance_matrix)

    def design_model(self) -> LinearSystem:
        """The 8-state discrete design model (:func:`~uavtrack.models.ultrastick.design_model`)."""
        return design_model(self.parameters, self.sample_time, self.input_delay, washout=self.washout_corner,
                            disturbance=self.disturbance_matrix)

    def truth_plant(self, kind: str) -> SampledPlant:
        """The truth plant ``kind`` (``design``, ``thesis``, ``sideslip``) of this model.

        Examples
        --------
        >>> from uavtrack.models.aircraft_file import load_aircraft_model
        >>> plant = load_aircraft_model("nominal").truth_plant("thesis")
        >>> plant.input_delay, plant.system.A.shape
        (5, (7, 7))
        """
        sideslip = self.sideslip_model() if kind == "sideslip" else None
        actuator = None if self.actuator.order == 2 else self.actuator.system()
        return truth_plant(kind, self.parameters, dt=self.sample_time,
                           natural_frequency=self.actuator.natural_frequency,
                           damping=float(self.actuator.damping or 0.0) if actuator is None else 1.0,
                           delay_steps=self.input_delay_steps, delay=self.input_delay, washout=self.washout_corner,
                           disturbance=self.disturbance_matrix, input_limits=self.actuator.input_limits,
                           sideslip=sideslip, actuator=actuator)

    def to_json(self) -> dict[str, Any]:
        """Every value as plain JSON types (what ``uavtrack models show --json`` prints)."""
        def matrix(value: FloatArray | None) -> list[list[float]] | None:
            return None if value is None else np.asarray(value).tolist()

        return {
            "name": self.name, "origin": self.origin, "format_version": self.format_version,
            "description": self.description, "states": self.states,
            "three_state": asdict(self.parameters), "four_state": {"A": matrix(self.sideslip_A),
                                                                    "B": matrix(self.sideslip_B)},
            "disturbance_matrix_per_kg_m2": matrix(self.disturbance_matrix), "inertia_kg_m2": self.inertia_kg_m2,
            "trim_airspeed_mps": self.trim_airspeed, "sample_time_s": self.sample_time,
            "input_delay_s": self.input_delay, "input_delay_steps": self.input_delay_steps,
            "washout_corner_rad_s": self.washout_corner, "actuator": asdict(self.actuator),
            "conventions": dict(self.conventions), "provenance": asdict(self.provenance),
            "uncertainty": None if self.covariance is None else {
                "names": list(self.covariance_names), "covariance": matrix(self.covariance),
                "standard_errors": self.standard_errors},
        }

    def _check_stabilizable(self) -> None:
        pairs = [("three_state", self.parameters.state_matrix(), self.parameters.input_matrix())]
        if self.sideslip_A is not None and self.sideslip_B is not None:
            pairs.append(("four_state", self.sideslip_A, self.sideslip_B))
        for form, A, B in pairs:
            modes = uncontrollable_modes(A, B)
            if modes:
                shown = ", ".join(f"{complex(m).real:.4g}{complex(m).imag:+.4g}j" for m in modes)
                raise NotStabilizableError(f"{form}: (A, B) must be stabilizable; the unstable or marginal "
                                           f"mode(s) {shown} are not reached by [delta_a, delta_r] "
                                           "(check the control derivatives)")


def uncontrollable_modes(A: FloatArray, B: FloatArray) -> list[complex]:
    """The unstable or marginal modes of the continuous pair ``(A, B)`` that the inputs do not reach.

    A mode ``lambda`` counts when ``Re(lambda) >= -STABILITY_MARGIN * max(1, ||A||)`` and
    ``rank([A - lambda I, B]) < n`` (the PBH test); an empty list means ``(A, B)`` is stabilizable.

    Examples
    --------
    >>> import numpy as np
    >>> from uavtrack.models.ultrastick import NOMINAL
    >>> uncontrollable_modes(NOMINAL.state_matrix(), NOMINAL.input_matrix())
    []
    >>> uncontrollable_modes(NOMINAL.state_matrix(), np.zeros((3, 2)))  # the roll-angle integrator
    [0j]
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[0]
    bound = -STABILITY_MARGIN * max(1.0, float(np.linalg.norm(A)))
    found: list[complex] = []
    for eigenvalue in np.linalg.eigvals(A):
        value = complex(eigenvalue)
        if value.real < bound or any(abs(value - kept) <= 1e-9 * max(1.0, abs(kept)) for kept in found):
            continue
        if matrix_rank(np.hstack([A - value * np.eye(n), B.astype(complex)])) < n:
            found.append(value)
    return found


def beta_to_v_form(A_beta: FloatArray, B_beta: FloatArray, airspeed: float) -> tuple[FloatArray, FloatArray]:
    """The 4-state model in ``[v, p, r, phi]`` (v in m/s) from the one in ``[beta, p, r, phi]`` (beta in rad).

    For small sideslip ``v = V beta``, so with ``T = diag(V, 1, 1, 1)``: ``A_v = T A_beta T^-1`` and
    ``B_v = T B_beta``; the ``v'`` row is ``V`` times the ``beta'`` row (its ``beta`` entry unchanged) and
    the ``v`` column of the ``p'`` and ``r'`` rows is ``L_beta / V`` and ``N_beta / V``.

    Parameters
    ----------
    A_beta : ndarray, shape (4, 4)
        State matrix of ``[beta, p, r, phi]``.
    B_beta : ndarray, shape (4, 2)
        Input matrix for ``[delta_a, delta_r]``.
    airspeed : float
        Trim airspeed ``V`` [m/s], > 0.

    Returns
    -------
    tuple of ndarray
        ``(A_v, B_v)``.

    Examples
    --------
    >>> import numpy as np
    >>> A_beta = np.zeros((4, 4)); A_beta[0, 0] = -0.05; A_beta[1, 0] = -48.0; A_beta[0, 3] = 0.576
    >>> A_v, B_v = beta_to_v_form(A_beta, np.zeros((4, 2)), 17.0)
    >>> float(A_v[0, 0]), float(A_v[1, 0]), float(A_v[0, 3])  # Yv = Ybeta, Lv = Lbeta / V, Yphi V
    (-0.05, -2.823529411764706, 9.792)
    """
    V = float(airspeed)
    if not np.isfinite(V) or V <= 0.0:
        raise InvalidValueError(f"airspeed must be a finite number > 0 [m/s]; got {airspeed!r}")
    scale = np.array([V, 1.0, 1.0, 1.0])
    A_v = scale[:, None] * np.asarray(A_beta, dtype=float) / scale[None, :]
    B_v = scale[:, None] * np.asarray(B_beta, dtype=float)
    return A_v, B_v


def _checked_covariance(covariance: FloatArray, names: tuple[str, ...]) -> FloatArray:
    """The covariance of ``names`` when it is square of their size, symmetric and positive semidefinite."""
    P = np.asarray(covariance, dtype=float)
    if len(set(names)) != len(names) or not set(names) <= set(DERIVATIVES):
        raise InvalidValueError(f"uncertainty.names must be distinct names among {', '.join(DERIVATIVES)}; "
                                f"got {list(names)}")
    if P.ndim != 2 or P.shape != (len(names), len(names)):
        raise DimensionError(f"uncertainty.covariance must be {len(names)} x {len(names)} (one row per name); "
                             f"got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise InvalidValueError("uncertainty.covariance must be finite; got a non-finite entry")
    scale = max(float(np.max(np.abs(P))) if P.size else 0.0, np.finfo(float).tiny)
    if not np.allclose(P, P.T, rtol=0.0, atol=PSD_RTOL * scale):
        raise InvalidValueError(f"uncertainty.covariance must be symmetric; largest |P - P^T| is "
                                f"{float(np.max(np.abs(P - P.T))):.3g}")
    smallest = float(np.min(np.linalg.eigvalsh((P + P.T) / 2.0))) if P.size else 0.0
    if smallest < -PSD_RTOL * scale * len(names):
        raise InvalidValueError(f"uncertainty.covariance must be positive semidefinite; its smallest "
                                f"eigenvalue is {smallest:.3g}")
    return (P + P.T) / 2.0
