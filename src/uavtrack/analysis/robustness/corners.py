"""Uncertainty levels, corner enumeration and Monte Carlo draws (docs/theory/robustness-campaign.md).

Levels are given in percent. The thesis grid is ``L = 0, 5, …, 90 %`` (19 levels, index
``i = L / 5``). Corner ``c`` of a set of ``n`` parameters puts parameter ``j`` at its upper side
when bit ``j`` of ``c`` is set::

    s_j = +1 if (c >> j) & 1 else -1;   p_j = p_nom_j (1 + s_j L scale_j)
    T_e = T_e(L) if its bit is set else 0

Random streams are addressed, never chained: sample ``s`` of level ``i`` draws from
``SeedSequence(seed, spawn_key=(2, i, s))``, which equals the corresponding
child of ``SeedSequence(seed).spawn`` and costs O(1) per corner.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._types import FloatArray
from ..._validation import whole_number
from ...errors import InvalidValueError
from .parameters import UncertainParameter

__all__ = [
    "GRID_STEP_PCT",
    "LAG_CAP",
    "LAG_STEP",
    "MAX_CORNER_PARAMETERS",
    "MC_STREAM",
    "OFF_GRID_INDEX_BASE",
    "LevelGrid",
    "OffGridLevelWarning",
    "check_level",
    "corner_count",
    "corner_seed",
    "corner_signs",
    "corner_values",
    "lag_time",
    "monte_carlo_values",
    "parse_levels",
    "valid_mask",
]

GRID_STEP_PCT = 5.0
"""Step of the thesis level grid [%]."""
LAG_STEP = 0.012
"""Increase of the estimate lag per 5 % level [s]: ``T_e(i) = 0.012 i``."""
LAG_CAP = 0.18
"""Printed maximum of ``T_e`` [s], reached at 75 %; applied by ``rule="clamp"``."""
MAX_CORNER_PARAMETERS = 20
"""Largest parameter count that corners mode enumerates (2^20 corners per level)."""
MC_STREAM = 2
"""First spawn-key entry of the Monte Carlo sample streams."""
MC_NORMAL_KAPPA = 2.0
"""Default width of ``±L`` in standard deviations of the ``"normal"`` Monte Carlo draw [A]."""
OFF_GRID_INDEX_BASE = 100_000
"""Level index of an off-grid level: ``OFF_GRID_INDEX_BASE + round(100 L_pct)``, disjoint from grid indices."""

_GRID_TOL = 1e-9
LagRule = Literal["clamp", "linear"]
Distribution = Literal["uniform", "normal", "corner"]


class OffGridLevelWarning(UserWarning):
    """A level is not a multiple of 5 %; its lag is interpolated as ``0.012 s L / 5 %``."""


def _grid_position(level_pct: float) -> int | None:
    """``L / 5`` when ``level_pct`` is on the 5 % grid, else ``None``."""
    ratio = level_pct / GRID_STEP_PCT
    nearest = round(ratio)
    return int(nearest) if abs(ratio - nearest) <= _GRID_TOL * max(1.0, abs(ratio)) else None


@dataclass(frozen=True)
class LevelGrid:
    """A validated, strictly increasing grid of uncertainty levels in percent.

    Parameters
    ----------
    levels_pct : tuple of float
        Levels ``L`` in percent, strictly increasing, non-negative, finite, at least one.
        Levels off the 5 % grid are allowed with an :class:`OffGridLevelWarning`.

    Raises
    ------
    InvalidValueError
        For an empty grid, a non-finite, negative, duplicated or out-of-order entry; the
        message names the entry (position and value).

    Notes
    -----
    ``indices`` addresses corners and random streams: ``i = L / 5`` on the thesis grid (so
    35 % is level 7 in any grid, and ``T_e(i) = 0.012 i``), and
    ``OFF_GRID_INDEX_BASE + round(100 L)`` for an off-grid level.
    """

    levels_pct: tuple[float, ...]

    def __post_init__(self) -> None:
        raw = tuple(self.levels_pct)
        if not raw:
            raise InvalidValueError("level grid is empty; give at least one level, e.g. '0:90:5' or '0,35'")
        levels: list[float] = []
        for position, entry in enumerate(raw):
            try:
                value = float(entry)
            except (TypeError, ValueError) as exc:
                raise InvalidValueError(f"level entry {position} ({entry!r}) is not a number") from exc
            if not math.isfinite(value):
                raise InvalidValueError(f"level entry {position} ({entry!r}) is not finite")
            if value < 0.0:
                raise InvalidValueError(f"level entry {position} ({value:g} %) is negative; levels must be >= 0 %")
            if value in levels:
                raise InvalidValueError(
                    f"level entry {position} ({value:g} %) duplicates entry {levels.index(value)}"
                )
            if levels and value < levels[-1]:
                raise InvalidValueError(
                    f"level entry {position} ({value:g} %) is below entry {position - 1} ({levels[-1]:g} %); "
                    "levels must be sorted in increasing order"
                )
            levels.append(value)
        indices = [_level_index(value) for value in levels]
        if len(set(indices)) != len(indices):
            raise InvalidValueError(f"levels {levels} are closer than 0.01 % and cannot be told apart")
        off_grid = [value for value in levels if _grid_position(value) is None]
        if off_grid:
            warnings.warn(
                f"levels {off_grid} % are off the 5 % grid; their lag is T_e = 0.012 s * L / 5 % (capped by the rule)",
                OffGridLevelWarning,
                stacklevel=3,
            )
        object.__setattr__(self, "levels_pct", tuple(levels))

    def __len__(self) -> int:
        return len(self.levels_pct)

    @property
    def fractions(self) -> FloatArray:
        """Levels as fractions ``L`` (0.35 for 35 %), shape ``(n_levels,)``."""
        return np.array(self.levels_pct) / 100.0

    @property
    def indices(self) -> tuple[int, ...]:
        """Level index of each level (``L / 5`` on the grid; see the class notes)."""
        return tuple(_level_index(value) for value in self.levels_pct)

    @property
    def on_grid(self) -> tuple[bool, ...]:
        """Whether each level is a multiple of 5 %."""
        return tuple(_grid_position(value) is not None for value in self.levels_pct)

    def lag_times(self, rule: LagRule = "clamp") -> FloatArray:
        """``T_e(L)`` of each level [s]."""
        return np.array([lag_time(level_pct=value, rule=rule) for value in self.levels_pct])

    def check_parameters(self, parameters: Sequence[UncertainParameter]) -> None:
        """Refuse levels at which a keep-sign parameter would reach zero (``L scale >= 1``)."""
        for value in self.levels_pct:
            check_level(parameters, value)


def _level_index(level_pct: float) -> int:
    position = _grid_position(level_pct)
    return position if position is not None else OFF_GRID_INDEX_BASE + round(100.0 * level_pct)


def _number(entry: str, text: str) -> float:
    try:
        return float(entry)
    except ValueError as exc:
        raise InvalidValueError(f"level entry {entry.strip()!r} of {text!r} is not a number") from exc


def parse_levels(text: str, parameters: Sequence[UncertainParameter] | None = None) -> LevelGrid:
    """Parse a ``--levels`` option: a range ``"start:stop:step"`` or a list ``"0,35"`` in percent.

    Parameters
    ----------
    text : str
        ``"0:90:5"`` (inclusive of ``stop`` when it lies on the range), ``"0,35"`` or ``"35"``.
    parameters : sequence of UncertainParameter, optional
        When given, also refuse levels with ``L scale >= 1`` for a keep-sign parameter.

    Returns
    -------
    LevelGrid
        The validated grid.

    Raises
    ------
    InvalidValueError
        For an unparsable, empty, unsorted, duplicated or negative entry (naming it), a
        non-positive range step, or a level a keep-sign parameter cannot take.
    """
    if not isinstance(text, str):
        raise InvalidValueError(f"levels must be a string such as '0:90:5' or '0,35'; got {text!r}")
    stripped = text.strip()
    if not stripped:
        raise InvalidValueError("level grid is empty; give at least one level, e.g. '0:90:5' or '0,35'")
    if ":" in stripped:
        parts = stripped.split(":")
        if len(parts) != 3:
            raise InvalidValueError(f"level range {text!r} must be 'start:stop:step' in percent")
        start, stop, step = (_number(part, text) for part in parts)
        if not all(math.isfinite(v) for v in (start, stop, step)):
            raise InvalidValueError(f"level range {text!r} must have finite start, stop and step")
        if step <= 0.0:
            raise InvalidValueError(f"step of level range {text!r} must be positive; got {step:g}")
        if stop < start:
            raise InvalidValueError(f"level range {text!r} is empty: stop {stop:g} is below start {start:g}")
        count = math.floor((stop - start) / step + _GRID_TOL) + 1
        levels: tuple[float, ...] = tuple(round(start + k * step, 9) for k in range(count))
    else:
        entries = stripped.split(",")
        for position, entry in enumerate(entries):
            if not entry.strip():
                raise InvalidValueError(f"level entry {position} of {text!r} is empty")
        levels = tuple(_number(entry, text) for entry in entries)
    grid = LevelGrid(levels)
    if parameters is not None:
        grid.check_parameters(parameters)
    return grid


def check_level(parameters: Sequence[UncertainParameter], level_pct: float) -> float:
    """Return ``L`` as a fraction after the level checks; refuse ``L scale >= 1`` for keep-sign parameters.

    Raises
    ------
    InvalidValueError
        For a negative or non-finite level, or a keep-sign parameter whose lower side would
        reach or cross zero; the message names the parameter and the level.
    """
    level = float(level_pct)
    if not math.isfinite(level) or level < 0.0:
        raise InvalidValueError(f"level must be a finite percentage >= 0; got {level_pct!r}")
    fraction = level / 100.0
    for parameter in parameters:
        if parameter.kind != "lag" and parameter.keep_sign and fraction * parameter.scale >= 1.0:
            raise InvalidValueError(
                f"level {level:g} % would make {parameter.name} reach zero or change sign "
                f"(L * scale = {fraction * parameter.scale:g} >= 1); {parameter.name} keeps its sign, "
                f"so use levels below {100.0 / parameter.scale:g} %"
            )
    return fraction


def lag_time(level_index: int | None = None, *, level_pct: float | None = None, rule: LagRule = "clamp") -> float:
    """Estimate lag ``T_e`` of a level [s].

    Parameters
    ----------
    level_index : int, optional
        Grid index ``i`` (``L = 5 i %``): ``T_e = 0.012 s * i``.
    level_pct : float, optional
        Level in percent (any, also off the grid): ``T_e = 0.012 s * L / 5 %``.
    rule : {"clamp", "linear"}
        ``"clamp"`` (default) caps ``T_e`` at the printed maximum 0.18 s, reached at 75 %;
        ``"linear"`` drops the cap (0.216 s at 90 %).

    Returns
    -------
    float
        ``T_e`` in seconds. Exactly one of ``level_index`` and ``level_pct`` must be given.
    """
    if (level_index is None) == (level_pct is None):
        raise InvalidValueError("give exactly one of level_index and level_pct")
    if rule not in ("clamp", "linear"):
        raise InvalidValueError(f"te_rule must be 'clamp' or 'linear'; got {rule!r}")
    if level_index is not None:
        steps = float(whole_number("level_index", level_index))
    else:
        value = float(level_pct)  # type: ignore[arg-type]
        if not math.isfinite(value) or value < 0.0:
            raise InvalidValueError(f"level_pct must be a finite percentage >= 0; got {level_pct!r}")
        steps = value / GRID_STEP_PCT
    lag = LAG_STEP * steps
    return min(lag, LAG_CAP) if rule == "clamp" else lag


def corner_count(n: int) -> int:
    """Number of corners ``2^n`` of ``n`` parameters; refuses ``n > 20``."""
    count = whole_number("number of parameters", n)
    if count > MAX_CORNER_PARAMETERS:
        raise InvalidValueError(
            f"corners mode enumerates 2^n corners per level and refuses n = {count} > {MAX_CORNER_PARAMETERS} "
            f"(2^{count} = {2**count} corners); use Monte Carlo mode instead: --mode mc --samples N "
            "(N ≈ 3000 bounds PI below 0.1 %)"
        )
    return 1 << count


def _corner_ids(corner_ids: ArrayLike, n: int) -> NDArray[np.int64]:
    ids = np.asarray(corner_ids)
    if ids.dtype.kind not in "iu":
        if ids.size == 0:
            ids = ids.astype(np.int64)
        else:
            raise InvalidValueError(f"corner_ids must be integers; got dtype {ids.dtype}")
    ids = np.atleast_1d(ids).astype(np.int64)
    if ids.ndim != 1:
        raise InvalidValueError(f"corner_ids must be 1-D; got shape {ids.shape}")
    total = corner_count(n)
    if ids.size and (ids.min() < 0 or ids.max() >= total):
        bad = ids[(ids < 0) | (ids >= total)][0]
        raise InvalidValueError(f"corner id {int(bad)} is outside [0, 2^{n}) = [0, {total})")
    return ids


def corner_signs(corner_ids: ArrayLike, n: int) -> NDArray[np.int8]:
    """Sign matrix ``(N, n)`` of the corners: ``+1`` where bit ``j`` is set (upper side), else ``-1``."""
    ids = _corner_ids(corner_ids, n)
    bits = (ids[:, None] >> np.arange(n, dtype=np.int64)[None, :]) & 1
    return (2 * bits - 1).astype(np.int8)


def corner_values(
    parameters: Sequence[UncertainParameter],
    level_pct: float,
    corner_ids: ArrayLike,
    te_rule: LagRule = "clamp",
) -> FloatArray:
    """Parameter values ``(N, n)`` of the corners ``corner_ids`` at level ``level_pct``.

    Parameters
    ----------
    parameters : sequence of UncertainParameter
        The set, e.g. :data:`LQ_PARAMETERS` or :data:`MM_PARAMETERS`; ``n <= 20``.
    level_pct : float
        Level ``L`` in percent.
    corner_ids : array_like of int
        Corner indices ``c`` in ``[0, 2^n)``.
    te_rule : {"clamp", "linear"}
        Lag rule of :func:`lag_time`.

    Returns
    -------
    ndarray
        ``values[k, j] = p_nom_j (1 + s_j L scale_j)`` with ``s_j = +1`` if bit ``j`` of
        ``corner_ids[k]`` is set and ``-1`` otherwise; lag columns hold ``T_e(L)`` when their bit
        is set and 0 otherwise.
    """
    params = tuple(parameters)
    fraction = check_level(params, level_pct)
    signs = corner_signs(corner_ids, len(params)).astype(float)
    nominal = np.array([p.nominal for p in params])
    scale = np.array([p.scale for p in params])
    values = nominal[None, :] * (1.0 + signs * (fraction * scale)[None, :])
    lag = np.array([p.kind == "lag" for p in params])
    if lag.any():
        lag_value = lag_time(level_pct=float(level_pct), rule=te_rule)
        values[:, lag] = np.where(signs[:, lag] > 0, lag_value, 0.0)
    return values


def valid_mask(values: ArrayLike, parameters: Sequence[UncertainParameter]) -> NDArray[np.bool_]:
    """Physically valid realisations, shape ``(N,)``.

    A row is valid when all its values are finite, every keep-sign parameter has the sign of
    its nonzero nominal, lags are ``>= 0``, and, when the set holds ``Ix``, ``Ixz`` and ``Iz``,
    the inertia determinant ``Ix Iz - Ixz^2`` is positive. Enumerated corners never change sign
    (``L scale < 1`` is enforced), so for them only the inertia test can fail: 1/8 of the MM
    corners above ``L = 76.4 %`` (``Ixz / sqrt(Ix Iz) = 0.1336``).
    """
    params = tuple(parameters)
    array = np.asarray(values, dtype=float)
    if array.ndim != 2 or array.shape[1] != len(params):
        raise InvalidValueError(f"values must have shape (N, {len(params)}); got {array.shape}")
    with np.errstate(all="ignore"):
        valid = np.all(np.isfinite(array), axis=1)
        for j, parameter in enumerate(params):
            if parameter.kind == "lag":
                valid &= array[:, j] >= 0.0
            elif parameter.keep_sign and parameter.nominal != 0.0:
                valid &= array[:, j] * np.sign(parameter.nominal) > 0.0
        names = [p.name for p in params]
        if {"Ix", "Ixz", "Iz"} <= set(names):
            ix, ixz, iz = (array[:, names.index(name)] for name in ("Ix", "Ixz", "Iz"))
            valid &= ix * iz - ixz * ixz > 0.0
    return np.asarray(valid, dtype=bool)


def corner_seed(seed: int, stream: int, level_index: int, corner: int) -> np.random.SeedSequence:
    """``SeedSequence(seed, spawn_key=(stream, i, c))`` (docs/theory/robustness-campaign.md, determinism).

    Equals ``SeedSequence(seed).spawn(stream + 1)[stream].spawn(i + 1)[i].spawn(c + 1)[c]``
    without building the tree. Streams: 1 per-corner noise, 2 Monte Carlo samples.
    """
    keys = (
        whole_number("stream", stream),
        whole_number("level_index", level_index),
        whole_number("corner", corner),
    )
    return np.random.SeedSequence(whole_number("seed", seed), spawn_key=keys)


def monte_carlo_values(
    parameters: Sequence[UncertainParameter],
    level_pct: float,
    level_index: int,
    samples: int | ArrayLike,
    seed: int,
    dist: Distribution = "uniform",
    kappa: float = MC_NORMAL_KAPPA,
    te_rule: LagRule = "clamp",
) -> FloatArray:
    """Monte Carlo realisations ``(N, n)`` at one level.

    Parameters
    ----------
    parameters : sequence of UncertainParameter
        The set (any size).
    level_pct : float
        Level ``L`` in percent.
    level_index : int
        Level index ``i`` used in the stream address.
    samples : int or array_like of int
        A count ``N`` (samples ``0 … N-1``) or explicit sample ids ``s`` (for chunks).
    seed : int
        Campaign seed.
    dist : {"uniform", "normal", "corner"}
        ``"uniform"``: ``ξ ~ U[-1, 1]``, ``p = p_nom (1 + L scale ξ)``; ``"normal"``:
        ``ξ ~ N(0, 1)``, ``p = p_nom (1 + L scale ξ / κ)`` (±L is the κσ band); ``"corner"``:
        random signs ``ξ = ±1``.
    kappa : float
        Width of ``±L`` in standard deviations for ``"normal"`` [A].
    te_rule : {"clamp", "linear"}
        Lag rule of :func:`lag_time`.

    Returns
    -------
    ndarray
        One row per sample; sample ``s`` draws ``n`` variates from
        ``SeedSequence(seed, spawn_key=(2, i, s))`` only, so rows do not depend on chunking.
        A lag column takes ``T_e(L) (1 + ξ) / 2`` (uniform), ``T_e(L) |ξ| / κ`` (normal) or
        ``T_e(L)`` when ``ξ = +1`` and 0 otherwise (corner) [A]. Unphysical samples are kept and
        flagged by :func:`valid_mask`, not redrawn.
    """
    params = tuple(parameters)
    fraction = float(level_pct) / 100.0
    if not math.isfinite(fraction) or fraction < 0.0:
        raise InvalidValueError(f"level must be a finite percentage >= 0; got {level_pct!r}")
    if dist not in ("uniform", "normal", "corner"):
        raise InvalidValueError(f"dist must be 'uniform', 'normal' or 'corner'; got {dist!r}")
    if dist != "normal":
        check_level(params, level_pct)
    kappa_value = float(kappa)
    if not math.isfinite(kappa_value) or kappa_value <= 0.0:
        raise InvalidValueError(f"kappa must be a finite positive number; got {kappa!r}")
    index = whole_number("level_index", level_index)
    base_seed = whole_number("seed", seed)
    if np.ndim(samples) == 0:
        ids = np.arange(whole_number("samples", samples), dtype=np.int64)
    else:
        ids = np.asarray(samples)
        if ids.ndim != 1 or (ids.size and ids.dtype.kind not in "iu") or (ids.size and ids.min() < 0):
            raise InvalidValueError(f"samples must be a count or a 1-D array of sample ids >= 0; got {samples!r}")
        ids = ids.astype(np.int64)
    n = len(params)
    xi = np.empty((ids.size, n))
    for row, sample in enumerate(ids):
        rng = np.random.default_rng(np.random.SeedSequence(base_seed, spawn_key=(MC_STREAM, index, int(sample))))
        if dist == "uniform":
            xi[row] = rng.uniform(-1.0, 1.0, n)
        elif dist == "normal":
            xi[row] = rng.standard_normal(n)
        else:
            xi[row] = 2.0 * rng.integers(0, 2, n) - 1.0
    nominal = np.array([p.nominal for p in params])
    scale = np.array([p.scale for p in params])
    spread = xi / kappa_value if dist == "normal" else xi
    values = nominal[None, :] * (1.0 + fraction * scale[None, :] * spread)
    lag = np.array([p.kind == "lag" for p in params], dtype=bool)
    if lag.any():
        lag_value = lag_time(level_pct=float(level_pct), rule=te_rule)
        if dist == "uniform":
            values[:, lag] = lag_value * 0.5 * (1.0 + xi[:, lag])
        elif dist == "normal":
            values[:, lag] = lag_value * np.abs(xi[:, lag]) / kappa_value
        else:
            values[:, lag] = np.where(xi[:, lag] > 0, lag_value, 0.0)
    return values
