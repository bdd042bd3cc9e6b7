"""The attitude estimator's effects on the roll estimate, as the robustness campaign models them
(docs/theory/attitude-filters.md, estimator effects; docs/theory/robustness-campaign.md, estimator and sensor effects).

* **Lag** ``T_e``: the first-order lag ``ℓ_k = a ℓ_{k−1} + (1 − a) φ_k``, ``a = exp(−dt/T_e)``, that brings the
  true roll angle closest (RMS) to the estimate over the chosen samples (the roll doublets).
* **Saw**: the roll error folded over the time since the last GPS epoch (0-0.25 s at 4 Hz) and averaged per
  bin; its peak-to-peak value is what the campaign's 4 Hz saw stands for.

Pure functions on arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..conventions import wrap_angle
from ..errors import DimensionError, InvalidValueError

__all__ = ["LagFit", "SawProfile", "fit_roll_lag", "saw_profile"]


@dataclass(frozen=True)
class LagFit:
    """The best lag ``T_e`` [s] and the RMS [rad] of ``φ̂ − L_Te(φ)`` at it and at ``T_e = 0``."""

    time_constant_s: float
    rms_rad: float
    rms_without_lag_rad: float
    samples: int


@dataclass(frozen=True)
class SawProfile:
    """Mean roll error [rad] per bin of the time since the last GPS epoch, and its peak-to-peak value."""

    bin_edges_s: FloatArray
    mean_error_rad: FloatArray
    counts: np.ndarray
    peak_to_peak_rad: float


def _lagged(truth: FloatArray, dt: FloatArray, time_constant: float) -> FloatArray:
    a = np.exp(-dt / time_constant) if time_constant > 0 else np.zeros_like(dt)
    out = np.empty_like(truth)
    state = truth[0]
    for k in range(truth.size):
        state = a[k] * state + (1.0 - a[k]) * truth[k]
        out[k] = state
    return out


def _series(t: FloatArray, estimate: FloatArray, truth: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    arrays = [np.asarray(v, dtype=float) for v in (t, estimate, truth)]
    if any(a.ndim != 1 for a in arrays) or len({a.size for a in arrays}) != 1:
        raise DimensionError("t, estimate and truth must be 1-D arrays of one length; got shapes "
                             f"{[a.shape for a in arrays]}")
    if arrays[0].size < 3 or np.any(np.diff(arrays[0]) <= 0):
        raise InvalidValueError("t must hold at least 3 strictly increasing times")
    return arrays[0], arrays[1], arrays[2]


def fit_roll_lag(t: FloatArray, estimate: FloatArray, truth: FloatArray, mask: np.ndarray, *,
                 grid_s: FloatArray | None = None) -> LagFit:
    """The ``T_e`` on ``grid_s`` (default 0-0.2 s in 1 ms) minimizing the RMS of ``φ̂ − L_Te(φ)`` where ``mask``.

    The lag runs over the whole series (so it starts settled) and is scored on the masked samples; samples
    where the estimate is not finite are skipped.
    """
    t, estimate, truth = _series(t, estimate, truth)
    use = np.asarray(mask, dtype=bool) & np.isfinite(estimate) & np.isfinite(truth)
    if use.sum() < 3:
        raise InvalidValueError(f"mask selects {int(use.sum())} usable samples; at least 3 are needed")
    grid = np.arange(0.0, 0.2005, 0.001) if grid_s is None else np.asarray(grid_s, dtype=float)
    dt = np.diff(t, prepend=t[0] - (t[1] - t[0]))
    filled = np.where(np.isfinite(truth), truth, 0.0)
    rms = np.array([np.sqrt(np.mean(wrap_angle(estimate - _lagged(filled, dt, float(tc)))[use] ** 2))
                    for tc in grid])
    best = int(np.argmin(rms))
    base = float(np.sqrt(np.mean(wrap_angle(estimate - truth)[use] ** 2)))
    return LagFit(float(grid[best]), float(rms[best]), base, int(use.sum()))


def saw_profile(t: FloatArray, error: FloatArray, gps_t: FloatArray, mask: np.ndarray, *, period_s: float = 0.25,
                bins: int = 10) -> SawProfile:
    """Fold ``error`` over the time since the last GPS epoch before each sample and average it per bin."""
    t = np.asarray(t, dtype=float)
    error = np.asarray(error, dtype=float)
    gps = np.sort(np.asarray(gps_t, dtype=float))
    if error.shape != t.shape:
        raise DimensionError(f"error must have the shape of t {t.shape}; got {error.shape}")
    if gps.size == 0:
        raise InvalidValueError("gps_t holds no epochs")
    last = np.searchsorted(gps, t, side="right") - 1
    since = np.where(last >= 0, t - gps[np.clip(last, 0, None)], np.nan)
    use = np.asarray(mask, dtype=bool) & np.isfinite(error) & (since >= 0) & (since < period_s)
    edges = np.linspace(0.0, period_s, bins + 1)
    index = np.clip(np.digitize(since[use], edges) - 1, 0, bins - 1)
    counts = np.bincount(index, minlength=bins)
    sums = np.bincount(index, weights=error[use], minlength=bins)
    means = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    finite = means[np.isfinite(means)]
    spread = float(finite.max() - finite.min()) if finite.size else float("nan")
    return SawProfile(edges, means, counts, spread)
