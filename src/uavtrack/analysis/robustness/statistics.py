"""Binomial bounds and settling times of the robustness campaigns (docs/theory/robustness-campaign.md).

Every yes/no outcome of a corner (unstable, saturated, not settled) is a Bernoulli trial, so
exact Clopper–Pearson bounds apply (thesis eq. 5.1, after Stengel & Ray). Settling times follow the thesis
definition (P. Bauer, 2013, ch. 5): the time from a reference change until ``φ`` enters the
band ``±5 %`` of the new value and stays there until the next change.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from ..._types import FloatArray
from ...conventions import DEG
from ...errors import DimensionError, InvalidValueError
from ...models.ultrastick import SAMPLE_TIME
from ..metrics import settling_index

__all__ = [
    "DOUBLET_WINDOWS",
    "SETTLING_BAND",
    "SettlingTracker",
    "SettlingWindow",
    "clopper_pearson",
    "settling_time",
]

SETTLING_BAND = 0.05
"""Relative settling band: ``|φ - y_ref| <= 0.05 |y_ref|`` (±1° for ±20°)."""
_TIME_TOL = 1e-9  # fraction of a sample: a sample at t_change (to rounding) belongs to the window


def _integer_array(name: str, value: ArrayLike) -> NDArray[np.int64]:
    array = np.asarray(value)
    if array.dtype.kind == "b" or (array.dtype.kind not in "iuf"):
        raise InvalidValueError(f"{name} must be whole numbers; got {value!r}")
    if array.dtype.kind == "f" and (not np.all(np.isfinite(array)) or np.any(array != np.round(array))):
        raise InvalidValueError(f"{name} must be whole numbers; got {value!r}")
    return array.astype(np.int64)


@overload
def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]: ...
@overload
def clopper_pearson(k: ArrayLike, n: ArrayLike, confidence: float = 0.95) -> tuple[FloatArray, FloatArray]: ...
def clopper_pearson(
    k: ArrayLike, n: ArrayLike, confidence: float = 0.95
) -> tuple[float, float] | tuple[FloatArray, FloatArray]:
    """Exact (Clopper–Pearson) two-sided confidence bounds of a binomial proportion (thesis eq. 5.1).

    Parameters
    ----------
    k : int or array_like of int
        Number of events (e.g. unstable corners), ``0 <= k <= n``.
    n : int or array_like of int
        Number of trials (e.g. valid corners); broadcast against ``k``.
    confidence : float
        Confidence level ``1 - α`` in ``(0, 1)``, default 0.95.

    Returns
    -------
    (lower, upper) : floats for scalar inputs, else arrays of the broadcast shape
        ``lower = B(α/2; k, n - k + 1)`` and ``upper = B(1 - α/2; k + 1, n - k)`` with
        ``scipy.stats.beta.ppf``; ``lower = 0`` at ``k = 0`` and ``upper = 1`` at ``k = n``
        (``n = 0`` gives ``(0, 1)``). With all 4096 LQ corners stable, the upper bound of PI is
        ``1 - 0.025^(1/4096) = 9.002e-4``; for 32 768 MM corners it is 1.13e-4. Under
        exhaustive enumeration of the binary distribution these are labelled "binomial bound,
        exhaustive enumeration" (as the thesis counts corners).
    """
    level = float(confidence)
    if not math.isfinite(level) or not 0.0 < level < 1.0:
        raise InvalidValueError(f"confidence must lie in (0, 1); got {confidence!r}")
    events = _integer_array("k", k)
    trials = _integer_array("n", n)
    events, trials = np.broadcast_arrays(events, trials)
    if np.any(trials < 0) or np.any(events < 0) or np.any(events > trials):
        raise InvalidValueError(f"need 0 <= k <= n; got k={k!r}, n={n!r}")
    alpha = 1.0 - level
    none, every = events == 0, events == trials
    lower = np.where(none, 0.0, stats.beta.ppf(alpha / 2.0, np.where(none, 1, events), trials - events + 1))
    upper = np.where(every, 1.0, stats.beta.ppf(1.0 - alpha / 2.0, events + 1, np.where(every, 1, trials - events)))
    if np.ndim(k) == 0 and np.ndim(n) == 0:
        return float(lower), float(upper)
    return np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)


def _target(target: float) -> float:
    value = float(target)
    if not math.isfinite(value) or value == 0.0:
        raise InvalidValueError(
            f"settling target must be finite and nonzero (the band is relative to it); got {target!r}"
        )
    return value


def _band(band: float) -> float:
    value = float(band)
    if not math.isfinite(value) or value <= 0.0:
        raise InvalidValueError(f"settling band must be a finite positive fraction; got {band!r}")
    return value


def settling_time(t: ArrayLike, y: ArrayLike, t_change: float, t_end: float, target: float,
                  band: float = SETTLING_BAND) -> float | FloatArray:
    """Settling time after a reference change, per corner (thesis definition, Chapter 5).

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times [s], strictly increasing.
    y : array_like, shape (K,) or (N, K)
        Response (e.g. ``φ`` in rad), one row per corner.
    t_change : float
        Time of the reference change [s]; the window starts at the first sample at or after it.
    t_end : float
        End of the window [s], exclusive (the next change, or past the end of the run); the
        window is cut at the last sample.
    target : float
        New reference value (nonzero).
    band : float
        Relative half-width: inside means ``|y - target| <= band |target|`` (so ±1° around
        −20°). Non-finite samples count as outside (the band test of
        :func:`uavtrack.analysis.metrics.settling_index`).

    Returns
    -------
    float or ndarray of shape (N,)
        ``t[j] - t_change`` for the first window sample ``j`` after which ``y`` stays inside
        until the window ends (resolution one sample, 0 if always inside); ``+inf`` if ``y`` is
        outside at the last window sample ("not settled", P_NS).
    """
    times = np.asarray(t, dtype=float)
    values = np.asarray(y, dtype=float)
    if times.ndim != 1 or times.size < 2:
        raise DimensionError(f"t must be 1-D with at least 2 samples; got shape {times.shape}")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0.0):
        raise InvalidValueError("t must be finite and strictly increasing")
    single = values.ndim == 1
    rows = values[None, :] if single else values
    if rows.ndim != 2 or rows.shape[1] != times.size:
        raise DimensionError(f"y must have shape (K,) or (N, K) with K = {times.size}; got {values.shape}")
    goal, width = _target(target), _band(band)
    dt = float(times[1] - times[0])
    start = int(np.searchsorted(times, float(t_change) - _TIME_TOL * dt, side="left"))
    stop = min(int(np.searchsorted(times, float(t_end) - _TIME_TOL * dt, side="left")), times.size)
    if not start < stop:
        raise InvalidValueError(f"settling window [{t_change}, {t_end}) holds no sample of t")
    first_good = settling_index(rows, goal, start, stop, band=width)
    result = _settled(first_good, stop, times[np.minimum(first_good, times.size - 1)], float(t_change))
    return float(result[0]) if single else result


def _settled(first_good: NDArray[np.int64], stop: int, t_first_good: FloatArray, t_change: float) -> FloatArray:
    return np.where(first_good >= stop, np.inf, np.maximum(t_first_good - t_change, 0.0))


@dataclass(frozen=True)
class SettlingWindow:
    """One settling window: reference change at ``t_change`` to ``target``, watched until ``t_end`` (exclusive)."""

    t_change: float
    t_end: float
    target: float

    def __post_init__(self) -> None:
        for name in ("t_change", "t_end"):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value < 0.0:
                raise InvalidValueError(f"SettlingWindow.{name} must be finite and >= 0; got {value!r}")
            object.__setattr__(self, name, value)
        if self.t_end <= self.t_change:
            raise InvalidValueError(f"SettlingWindow needs t_end > t_change; got [{self.t_change}, {self.t_end})")
        object.__setattr__(self, "target", _target(self.target))


DOUBLET_WINDOWS = (SettlingWindow(5.0, 32.0, 20.0 * DEG), SettlingWindow(32.0, 50.0, -20.0 * DEG))
"""Ts1 (0 → +20° at 5 s, until 32 s) and Ts2 (+20 → −20° at 32 s, until the end) of the doublet (thesis Fig. 2.3)."""


class SettlingTracker:
    """Streaming settling times for the batched engine: O(N) per step, no history.

    Keeps ``last_outside`` per corner and window. Sample ``k`` is at ``t_k = k dt``; a window
    covers the samples ``k`` with ``t_change <= k dt < t_end``, cut at the last sample passed to
    :meth:`update`. :meth:`result` equals :func:`settling_time` on the full trajectory with
    ``t = arange(K) * dt`` bitwise.

    Parameters
    ----------
    n_corners : int
        Number of corners ``N``.
    windows : sequence of SettlingWindow or (t_change, t_end, target) tuples
        Default: :data:`DOUBLET_WINDOWS` (Ts1, Ts2).
    dt : float
        Sample time [s], default 0.04.
    band : float
        Relative band (default 0.05).
    """

    def __init__(self, n_corners: int, windows: Sequence[SettlingWindow | tuple[float, float, float]] = DOUBLET_WINDOWS,
                 dt: float = SAMPLE_TIME, band: float = SETTLING_BAND) -> None:
        if isinstance(n_corners, bool) or int(n_corners) != n_corners or n_corners < 0:
            raise InvalidValueError(f"n_corners must be a whole number >= 0; got {n_corners!r}")
        step = float(dt)
        if not math.isfinite(step) or step <= 0.0:
            raise InvalidValueError(f"dt must be a finite positive number; got {dt!r}")
        self.windows = tuple(w if isinstance(w, SettlingWindow) else SettlingWindow(*w) for w in windows)
        if not self.windows:
            raise InvalidValueError("SettlingTracker needs at least one window")
        self.n_corners = int(n_corners)
        self.dt = step
        self.band = _band(band)
        self._start = np.array([math.ceil(w.t_change / step - _TIME_TOL) for w in self.windows], dtype=np.int64)
        self._stop = np.array([math.ceil(w.t_end / step - _TIME_TOL) for w in self.windows], dtype=np.int64)
        self._targets = np.array([w.target for w in self.windows])
        self._widths = self.band * np.abs(self._targets)
        self.last_outside = np.repeat((self._start - 1)[None, :], self.n_corners, axis=0)
        self._last_k = -1

    def update(self, k: int, y_k: ArrayLike) -> None:
        """Record sample ``k`` (increasing) of the response ``y_k`` of shape ``(N,)``."""
        if k <= self._last_k:
            raise InvalidValueError(f"samples must be passed in increasing order; got k={k} after {self._last_k}")
        values = np.asarray(y_k, dtype=float)
        if values.shape != (self.n_corners,):
            raise DimensionError(f"y_k must have shape ({self.n_corners},); got {values.shape}")
        self._last_k = int(k)
        active = np.flatnonzero((self._start <= k) & (k < self._stop))
        for w in active:
            with np.errstate(invalid="ignore"):
                outside = ~(np.abs(values - self._targets[w]) <= self._widths[w])
            self.last_outside[outside, w] = k

    def result(self) -> FloatArray:
        """Settling times ``(N, n_windows)`` [s]; ``+inf`` where still outside at the window end."""
        stop = np.minimum(self._stop, self._last_k + 1)
        if np.any(stop <= self._start):
            raise InvalidValueError(f"a settling window has no sample yet (last sample k = {self._last_k})")
        first_good = self.last_outside + 1
        t_first_good = first_good * self.dt
        out = np.empty((self.n_corners, len(self.windows)))
        for w, window in enumerate(self.windows):
            out[:, w] = _settled(first_good[:, w], int(stop[w]), t_first_good[:, w], window.t_change)
        return out
