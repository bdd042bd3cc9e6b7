"""Truth plants of the robustness corners, built for a whole chunk at once (thesis Sec. 5.1;
docs/theory/robustness-campaign.md: uncertain parameters, estimator effects, closed-loop assembly).

Each corner has its own aircraft derivatives, 2nd-order actuators ``1/(T_act² s² + 2 ξ T_act s + 1)``, a
model of its input delay ``T_d`` and the first-order lag of the roll estimate ``ℓ_k = a ℓ_{k−1} + (1 − a) φ_k``
(``a = exp(−Ts/T_e)``, the identity at ``T_e = 0``). The continuous blocks are assembled with array indexing
for all corners and ZOH-discretized with one stacked matrix exponential.

Delay models (docs/theory/robustness-campaign.md, closed-loop assembly):

* ``"pade2"`` (the thesis model, default): a 2nd-order Padé per input with the corner's ``T_d``. State order
  ``[p, r, φ, δa, δa', δr, δr', padé_a1, padé_a2, padé_r1, padé_r2, ℓ]``.
* ``"exact"``: ``T_d = (d + f) Ts`` with integer ``d`` and ``0 <= f < 1`` gives, exactly under ZOH,
  ``x⁺ = Φ x + Γ((1−f)Ts) u_{k−d} + Φ((1−f)Ts) Γ(f Ts) u_{k−d−1} + Γ_d d_k``.
* ``"integer"``: ``d = round(T_d / Ts)`` whole samples, ``x⁺ = Φ x + Γ u_{k−d} + Γ_d d_k``.

In the two buffer modes the delayed commands are plant states (a shift register ``u_{k−1} … u_{k−D}``, two
per sample), so the engine, the stability test and the steady-state solve treat every mode alike. The
register length ``D`` is fixed by the caller for a whole campaign (:func:`delay_buffer_length`), so the state
dimension, and with it every rounding, does not depend on which corners share a chunk. State order
``[p, r, φ, δa, δa', δr, δr', u_a(k−1), u_r(k−1), …, u_a(k−D), u_r(k−D), ℓ]``.

Inputs are the commanded surfaces ``[δa_cmd, δr_cmd]``; disturbances ``[d_L, d_N]`` (N m); measurement
``[p, r, φ̂]`` without noise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg import expm

from ..._types import FloatArray
from ...errors import DimensionError, InvalidValueError
from ...models.ultrastick import DISTURBANCE_MATRIX, INPUT_LIMITS, SAMPLE_TIME, WASHOUT_CORNER
from ..linear.batch import PlantBatch

__all__ = ["CORNER_KEYS", "CORNER_STATES", "DEFAULT_LAYOUT", "DELAY_MODELS", "DERIVATIVE_KEYS", "CornerLayout",
           "corner_plants", "corner_state_names", "delay_buffer_length", "delay_split", "inertia_disturbance_matrix"]

DelayModel = Literal["pade2", "exact", "integer"]
DELAY_MODELS: tuple[str, ...] = ("pade2", "exact", "integer")
"""The delay models of the corner plants (docs/theory/robustness-campaign.md, closed-loop assembly)."""

CORNER_KEYS = ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr", "T_act", "xi_act", "T_d", "T_e")
"""Values every corner needs (``Ix, Ixz, Iz`` are optional: without them the nominal disturbance matrix)."""

CORNER_STATES = ("p", "r", "phi", "delta_a", "delta_a_rate", "delta_r", "delta_r_rate",
                 "pade_a1", "pade_a2", "pade_r1", "pade_r2", "phi_lag")
"""State names of the corner plants (``delay="pade2"``)."""

DERIVATIVE_KEYS = ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr")
"""The stability and control derivatives of the 3-state airframe: ``L*`` rows ``p'``, ``N*`` rows ``r'``."""

_N_CONTINUOUS = 11
_N_AIRFRAME = 7  # p, r, phi and the two 2nd-order actuators
_ACTUATOR_STATES = (3, 5)  # delta_a, delta_r (each followed by its rate)
_INPUT_OF_SUFFIX = {"da": 0, "dr": 1}
_ROW_OF_PREFIX = {"L": "p", "N": "r"}


def _matrix(value: object, shape: tuple[int, ...], name: str) -> tuple[tuple[float, ...], ...] | tuple[float, ...]:
    array = np.asarray(value, dtype=float)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise InvalidValueError(f"CornerLayout.{name} must be finite with shape {shape}; got {array.shape}")
    if array.ndim == 2:
        return tuple(tuple(float(v) for v in row) for row in array)
    return tuple(float(v) for v in array)


@dataclass(frozen=True)
class CornerLayout:
    """The plant description the corner plants, the engine and the thesis-form measures read.

    Which airframe state is ``p``, ``r`` and ``phi``, which derivatives are set per corner and where they sit,
    and the parts that are not varied: the surface limits, the disturbance block (used when a corner gives no
    inertias) and the washout corner of the design model. :data:`DEFAULT_LAYOUT` is the Ultrastick 25e's
    (the package constants); an aircraft model gives its own (``uavtrack.analysis.robustness.model_uncertainty``).

    Parameters
    ----------
    states : tuple of str
        Names of the three airframe states in plant order, a permutation of ``("p", "r", "phi")``.
    derivatives : tuple of str
        The derivatives every corner sets, among :data:`DERIVATIVE_KEYS` (the others stay 0).
    input_limits : tuple of float
        ``[delta_a, delta_r]`` saturation [rad].
    disturbance_matrix : tuple of tuple of float
        Rows ``p'``, ``r'`` of ``G`` for ``[d_L, d_N]`` [1 / (kg m^2)].
    washout_corner : float
        Corner of the yaw-rate washout ``s / (s + a)`` of the design model [rad/s].
    """

    states: tuple[str, ...] = ("p", "r", "phi")
    derivatives: tuple[str, ...] = DERIVATIVE_KEYS
    input_limits: tuple[float, ...] = tuple(float(v) for v in INPUT_LIMITS)
    disturbance_matrix: tuple[tuple[float, ...], ...] = tuple(map(tuple, DISTURBANCE_MATRIX.tolist()))
    washout_corner: float = WASHOUT_CORNER

    def __post_init__(self) -> None:
        if sorted(self.states) != ["p", "phi", "r"]:
            raise InvalidValueError(f"CornerLayout.states must order p, r and phi; got {self.states!r}")
        unknown = [name for name in self.derivatives if name not in DERIVATIVE_KEYS]
        if unknown or len(set(self.derivatives)) != len(self.derivatives):
            raise InvalidValueError(f"CornerLayout.derivatives must be distinct names among {DERIVATIVE_KEYS}; "
                                    f"got {self.derivatives!r}")
        object.__setattr__(self, "states", tuple(self.states))
        object.__setattr__(self, "derivatives", tuple(self.derivatives))
        object.__setattr__(self, "input_limits", _matrix(self.input_limits, (2,), "input_limits"))
        object.__setattr__(self, "disturbance_matrix", _matrix(self.disturbance_matrix, (2, 2), "disturbance_matrix"))
        if not (math.isfinite(self.washout_corner) and self.washout_corner > 0):
            raise InvalidValueError(f"CornerLayout.washout_corner must be > 0; got {self.washout_corner!r}")

    @property
    def p(self) -> int:
        """Plant index of the roll rate ``p``."""
        return self.states.index("p")

    @property
    def r(self) -> int:
        """Plant index of the yaw rate ``r``."""
        return self.states.index("r")

    @property
    def phi(self) -> int:
        """Plant index of the roll angle ``phi``."""
        return self.states.index("phi")

    @property
    def signal_states(self) -> tuple[int, int, int]:
        """Plant indices of the engine's state signals ``(phi, r, p)`` (:data:`~.engine.ENVELOPE_SIGNALS`)."""
        return self.phi, self.r, self.p

    def limits(self) -> FloatArray:
        """:attr:`input_limits` as an array."""
        return np.array(self.input_limits, dtype=float)

    def disturbance(self) -> FloatArray:
        """:attr:`disturbance_matrix` as a (2, 2) array."""
        return np.array(self.disturbance_matrix, dtype=float)

    def position(self, name: str, inputs: tuple[int, int] = _ACTUATOR_STATES) -> tuple[int, int]:
        """``(row, column)`` of derivative ``name`` in the state matrix, the input columns at ``inputs``.

        ``Lp`` is the ``p`` column of the ``p'`` row, ``Nda`` the aileron column of the ``r'`` row, and so on.
        """
        if name not in DERIVATIVE_KEYS:
            raise InvalidValueError(f"no derivative named {name!r}; known: {DERIVATIVE_KEYS}")
        row = self.states.index(_ROW_OF_PREFIX[name[0]])
        suffix = name[1:]
        column = inputs[_INPUT_OF_SUFFIX[suffix]] if suffix in _INPUT_OF_SUFFIX else self.states.index(suffix)
        return row, column


DEFAULT_LAYOUT = CornerLayout()
"""The Ultrastick 25e layout: states ``[p, r, phi]``, all eight derivatives, the package's limits and matrices."""
_WHOLE_TOLERANCE = 1e-9  # T_d / Ts within this of a whole number counts as whole (0.2 / 0.04 = 5.000000000000001)


def _delay_model(delay: object) -> DelayModel:
    if delay not in DELAY_MODELS:
        raise InvalidValueError(f"delay must be one of {DELAY_MODELS}; got {delay!r}")
    return delay  # type: ignore[return-value]


def delay_split(T_d: FloatArray, dt: float, delay: DelayModel) -> tuple[np.ndarray, FloatArray]:
    """Whole samples ``d`` and fraction ``f`` of the delays ``T_d = (d + f) dt`` (the ``"exact"`` model).

    ``"exact"`` keeps the fraction (``0 <= f < 1``); ``"integer"`` rounds half up to whole samples (``f = 0``).
    """
    mode = _delay_model(delay)
    if mode == "pade2":
        raise InvalidValueError("delay_split: the 'pade2' model has no sample split; use 'exact' or 'integer'")
    ratio = np.asarray(T_d, dtype=float) / dt
    if mode == "integer":
        whole = np.floor(ratio + 0.5 + _WHOLE_TOLERANCE).astype(np.int64)
        return whole, np.zeros_like(ratio)
    whole = np.floor(ratio + _WHOLE_TOLERANCE).astype(np.int64)
    fraction = np.clip(ratio - whole, 0.0, None)
    return whole, np.where(fraction < _WHOLE_TOLERANCE, 0.0, fraction)


def delay_buffer_length(max_delay: float, dt: float, delay: DelayModel) -> int:
    """Register length ``D`` (samples) that holds every delay up to ``max_delay`` seconds.

    ``"exact"`` needs ``u_{k−d−1}``, so ``D = d_max + 1``; ``"integer"`` needs ``D = d_max``; ``"pade2"`` none.
    """
    mode = _delay_model(delay)
    if not (math.isfinite(max_delay) and max_delay > 0):
        raise InvalidValueError(f"max_delay must be a positive delay in s; got {max_delay!r}")
    if mode == "pade2":
        return 0
    whole, _ = delay_split(np.array([max_delay]), dt, mode)
    return int(whole[0]) + (1 if mode == "exact" else 0)


def corner_state_names(delay: DelayModel = "pade2", buffer_length: int = 0) -> tuple[str, ...]:
    """State names of the corner plants for a delay model and register length."""
    if _delay_model(delay) == "pade2":
        return CORNER_STATES
    register = tuple(f"u_{axis}_k-{j}" for j in range(1, buffer_length + 1) for axis in ("a", "r"))
    return (*CORNER_STATES[:_N_AIRFRAME], *register, "phi_lag")


def inertia_disturbance_matrix(Ix: FloatArray, Ixz: FloatArray, Iz: FloatArray) -> FloatArray:
    """``G = [[Iz, Ixz], [Ixz, Ix]] / (Ix Iz − Ixz²)`` mapping ``[d_L, d_N]`` (N m) to ``[ṗ, ṙ]`` (thesis Sec. 5.1)."""
    det = Ix * Iz - Ixz * Ixz
    G = np.empty((np.size(det), 2, 2))
    G[:, 0, 0], G[:, 0, 1] = Iz / det, Ixz / det
    G[:, 1, 0], G[:, 1, 1] = Ixz / det, Ix / det
    return G


def _column(values: Mapping[str, FloatArray], key: str, n: int) -> FloatArray:
    if key not in values:
        raise InvalidValueError(f"corner values: missing {key!r}; expected the keys {CORNER_KEYS}")
    column = np.asarray(values[key], dtype=float).reshape(-1)
    if column.size != n:
        raise DimensionError(f"corner values[{key!r}]: expected {n} entries, found {column.size}")
    return column


def corner_plants(values: Mapping[str, FloatArray], dt: float = SAMPLE_TIME, name: str = "corners", *,
                  delay: DelayModel = "pade2", buffer_length: int | None = None,
                  layout: CornerLayout = DEFAULT_LAYOUT) -> PlantBatch:
    """Discrete truth plants of ``N`` corners (docs/theory/robustness-campaign.md, closed-loop assembly).

    Parameters
    ----------
    values
        ``(N,)`` arrays under :data:`CORNER_KEYS` (per-rad derivatives in the package sign convention,
        seconds) and optionally ``Ix, Ixz, Iz`` (kg m²).
    dt
        Sample time (0.04 s).
    delay
        ``"pade2"`` (default), ``"exact"`` or ``"integer"`` (module docstring).
    buffer_length
        Command register length ``D`` of the buffer modes; default: the shortest that holds the largest
        ``T_d`` given (pass :func:`delay_buffer_length` of the campaign's largest delay so that chunks agree).
    layout
        Which state is which, the derivatives set and the fixed limits and disturbance block
        (:class:`CornerLayout`; default the Ultrastick 25e's).

    Raises
    ------
    InvalidValueError
        Non-positive ``T_act`` or ``T_d``, negative ``T_e``, an unknown ``delay``, or a delay longer than
        the register.
    """
    mode = _delay_model(delay)
    keys = (*layout.derivatives, *CORNER_KEYS[len(DERIVATIVE_KEYS):])
    first = layout.derivatives[0] if layout.derivatives else "T_act"
    n = np.size(values[first]) if first in values else 0
    col = {key: _column(values, key, n) for key in keys}
    if np.any(col["T_act"] <= 0) or np.any(col["T_d"] <= 0) or np.any(col["T_e"] < 0):
        raise InvalidValueError("corner values: T_act and T_d must be positive and T_e non-negative")
    if mode != "pade2":
        return _buffered_plants(col, values, n, dt, name, mode, buffer_length, layout)
    A = np.zeros((n, _N_CONTINUOUS, _N_CONTINUOUS))
    B = np.zeros((n, _N_CONTINUOUS, 2))
    G = np.zeros((n, _N_CONTINUOUS, 2))
    # airframe, thesis eq. (1.3): [p, r, phi]' = A [p, r, phi] + B [delta_a, delta_r] + G d
    _airframe(A, G, col, values, n, layout)
    T, xi, Td = col["T_act"], col["xi_act"], col["T_d"]
    a1, a0 = 6.0 / Td, 12.0 / Td**2
    for i, (actuator, pade) in enumerate(((3, 7), (5, 9))):
        # Padé (1 - sT/2 + s²T²/12)/(1 + sT/2 + s²T²/12) = 1 - 2 a1 s / (s² + a1 s + a0), output u - 2 a1 z2
        A[:, pade, pade + 1] = 1.0
        A[:, pade + 1, pade] = -a0
        A[:, pade + 1, pade + 1] = -a1
        B[:, pade + 1, i] = 1.0
        # actuator T² δ'' + 2 ξ T δ' + δ = padé output
        A[:, actuator, actuator + 1] = 1.0
        A[:, actuator + 1, actuator] = -1.0 / T**2
        A[:, actuator + 1, actuator + 1] = -2.0 * xi / T
        A[:, actuator + 1, pade + 1] = -2.0 * a1 / T**2
        B[:, actuator + 1, i] = 1.0 / T**2
    block = np.zeros((n, _N_CONTINUOUS + 4, _N_CONTINUOUS + 4))
    block[:, :_N_CONTINUOUS, :_N_CONTINUOUS] = A
    block[:, :_N_CONTINUOUS, _N_CONTINUOUS:_N_CONTINUOUS + 2] = B
    block[:, :_N_CONTINUOUS, _N_CONTINUOUS + 2:] = G
    discrete = expm(block * dt)
    size = _N_CONTINUOUS + 1
    Ad = np.zeros((n, size, size))
    Bd = np.zeros((n, size, 2))
    Gd = np.zeros((n, size, 2))
    Ad[:, :_N_CONTINUOUS, :_N_CONTINUOUS] = discrete[:, :_N_CONTINUOUS, :_N_CONTINUOUS]
    Bd[:, :_N_CONTINUOUS] = discrete[:, :_N_CONTINUOUS, _N_CONTINUOUS:_N_CONTINUOUS + 2]
    Gd[:, :_N_CONTINUOUS] = discrete[:, :_N_CONTINUOUS, _N_CONTINUOUS + 2:]
    return _with_lag(Ad, Bd, Gd, col["T_e"], dt, name, layout)


def _airframe(A: FloatArray, G: FloatArray, col: Mapping[str, FloatArray], values: Mapping[str, FloatArray], n: int,
              layout: CornerLayout) -> None:
    """Write the airframe rows (derivatives at the layout's positions, ``phi' = p``) and the disturbance block."""
    for derivative in layout.derivatives:
        row, column = layout.position(derivative)
        A[:, row, column] = col[derivative]
    A[:, layout.phi, layout.p] = 1.0
    if {"Ix", "Ixz", "Iz"} <= set(values):
        block = inertia_disturbance_matrix(_column(values, "Ix", n), _column(values, "Ixz", n),
                                           _column(values, "Iz", n))
    else:
        block = np.broadcast_to(layout.disturbance(), (n, 2, 2))
    G[:, layout.p, :] = block[:, 0, :]
    G[:, layout.r, :] = block[:, 1, :]


def _with_lag(Ad: FloatArray, Bd: FloatArray, Gd: FloatArray, T_e: FloatArray, dt: float, name: str,
              layout: CornerLayout = DEFAULT_LAYOUT) -> PlantBatch:
    """Close the plant with the φ̂ lag in its last state and the measurement ``[p, r, φ̂]`` (estimator effects)."""
    n, size = Ad.shape[0], Ad.shape[1]
    with np.errstate(divide="ignore", over="ignore"):
        a = np.where(T_e > 0, np.exp(-dt / np.where(T_e > 0, T_e, 1.0)), 0.0)
    # ℓ_k = a ℓ_{k-1} + (1 - a) φ_k is both the measured φ̂ and the next stored lag state
    phi = layout.phi
    Ad[:, -1, phi] = 1.0 - a
    Ad[:, -1, -1] = a
    C = np.zeros((n, 3, size))
    C[:, 0, layout.p] = 1.0
    C[:, 1, layout.r] = 1.0
    C[:, 2, phi] = 1.0 - a
    C[:, 2, -1] = a
    limits = np.asarray(INPUT_LIMITS) if layout is DEFAULT_LAYOUT else layout.limits()
    return PlantBatch(A=Ad, B=Bd, G=Gd, C=C, dt=dt, input_delay=0, input_limits=limits, name=name)


def _airframe_block(col: Mapping[str, FloatArray], values: Mapping[str, FloatArray], n: int,
                    layout: CornerLayout = DEFAULT_LAYOUT) -> FloatArray:
    """The continuous ``[A | B | G]`` of airframe and actuators (7 states, driven by the delayed command)."""
    size = _N_AIRFRAME
    block = np.zeros((n, size + 4, size + 4))
    A = block[:, :size, :size]
    G = block[:, :size, size + 2:]
    _airframe(A, G, col, values, n, layout)
    T, xi = col["T_act"], col["xi_act"]
    for i, actuator in enumerate((3, 5)):
        A[:, actuator, actuator + 1] = 1.0
        A[:, actuator + 1, actuator] = -1.0 / T**2
        A[:, actuator + 1, actuator + 1] = -2.0 * xi / T
        block[:, actuator + 1, size + i] = 1.0 / T**2
    return block


def _buffered_plants(col: Mapping[str, FloatArray], values: Mapping[str, FloatArray], n: int, dt: float,
                     name: str, mode: DelayModel, buffer_length: int | None,
                     layout: CornerLayout = DEFAULT_LAYOUT) -> PlantBatch:
    """The ``"exact"`` and ``"integer"`` plants: airframe, command register and lag."""
    whole, fraction = delay_split(col["T_d"], dt, mode)
    needed = int(whole.max(initial=0)) + (1 if mode == "exact" else 0)
    length = needed if buffer_length is None else int(buffer_length)
    if length < needed:
        raise InvalidValueError(f"buffer_length = {length} samples is shorter than the longest delay needs "
                                f"({needed} samples for T_d = {float(col['T_d'].max()):.4g} s)")
    block = _airframe_block(col, values, n, layout)
    full = expm(block * dt)
    Phi = full[:, :_N_AIRFRAME, :_N_AIRFRAME]
    Gamma_d = full[:, :_N_AIRFRAME, _N_AIRFRAME + 2:]
    late = expm(block * ((1.0 - fraction) * dt)[:, None, None])  # Φ((1−f)Ts) and Γ((1−f)Ts)
    early = expm(block * (fraction * dt)[:, None, None])  # Γ(f Ts)
    gamma_now = late[:, :_N_AIRFRAME, _N_AIRFRAME:_N_AIRFRAME + 2]
    gamma_before = late[:, :_N_AIRFRAME, :_N_AIRFRAME] @ early[:, :_N_AIRFRAME, _N_AIRFRAME:_N_AIRFRAME + 2]
    size = _N_AIRFRAME + 2 * length + 1
    Ad = np.zeros((n, size, size))
    Bd = np.zeros((n, size, 2))
    Gd = np.zeros((n, size, 2))
    Ad[:, :_N_AIRFRAME, :_N_AIRFRAME] = Phi
    Gd[:, :_N_AIRFRAME] = Gamma_d
    if length:
        Bd[:, _N_AIRFRAME:_N_AIRFRAME + 2] = np.eye(2)  # the register's first slot takes u_k
        for j in range(1, length):
            rows = slice(_N_AIRFRAME + 2 * j, _N_AIRFRAME + 2 * j + 2)
            Ad[:, rows, _N_AIRFRAME + 2 * (j - 1):_N_AIRFRAME + 2 * j] = np.eye(2)
    corners = np.arange(n)
    for lag_samples, gain in ((whole, gamma_now), (whole + 1, gamma_before)):
        if mode == "integer" and gain is gamma_before:
            break
        direct = lag_samples == 0
        Bd[corners[direct], :_N_AIRFRAME] += gain[direct]
        for j in np.unique(lag_samples[~direct]):
            members = corners[lag_samples == j]
            columns = slice(_N_AIRFRAME + 2 * (int(j) - 1), _N_AIRFRAME + 2 * int(j))
            Ad[members, :_N_AIRFRAME, columns] += gain[members]
    return _with_lag(Ad, Bd, Gd, col["T_e"], dt, name, layout)
