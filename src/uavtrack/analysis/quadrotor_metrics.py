"""Metrics of the quadrotor experiments (docs/theory/quadrotor-experiments.md, metrics); pure functions of arrays.

Every metric is evaluated over the full window (``k = 0..N``) and the steady window (``t_k >= 7 s``).
The tracking error is ``e_k = C x_k - r_k`` with the yaw error wrapped to ``(-pi, pi]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray
from ..conventions import wrap_angle
from .metrics import settling_time as _settling_time

STEADY_START = 7.0
"""Start of the steady window [s] (docs/theory/quadrotor-experiments.md, scenarios)."""
SETTLING_BAND = 0.05
"""Position band of the settling time [m] (docs/theory/quadrotor-experiments.md, metrics)."""
POSITION = (0, 1, 2)
"""State indices of the world position."""
VELOCITY = (6, 7, 8)
"""State indices of the world velocity."""
YAW = 5
"""State index of the yaw angle psi."""

Relation = Literal["<=", "<", ">=", ">", "==", "in"]


@dataclass(frozen=True)
class Check:
    """One pass/fail check of a scenario (the ``checks`` list of ``metrics.json``).

    Attributes
    ----------
    name : str
        What is checked.
    value : float, str or None
        The measured value (``None`` when it could not be computed, e.g. an empty window).
    threshold : float, str or None
        The threshold of the check (a status string for status checks).
    relation : str
        How ``value`` is compared with ``threshold``.
    passed : bool
        Whether the check holds.
    """

    name: str
    value: float | str | None
    threshold: float | str | None
    relation: str
    passed: bool

    def to_json(self) -> dict[str, Any]:
        """The JSON form ``{name, value, threshold, relation, passed}`` (plain JSON types).

        Examples
        --------
        >>> Check("rms error", 0.1, 0.5, "<=", True).to_json()["passed"]
        True
        """
        return {"name": self.name, "value": self.value, "threshold": self.threshold, "relation": self.relation,
                "passed": self.passed}


def check(name: str, value: float | None, threshold: float, relation: Relation = "<=") -> Check:
    """Compare a number with a threshold; a missing or non-finite value fails.

    Parameters
    ----------
    name : str
        Name of the check.
    value : float or None
        Measured value.
    threshold : float
        Threshold.
    relation : {"<=", "<", ">=", ">", "=="}
        Comparison ``value <relation> threshold``.

    Returns
    -------
    Check
    """
    number = None if value is None else float(value)
    if number is None or not np.isfinite(number):
        return Check(name, None if number is None or np.isnan(number) else number, float(threshold), relation, False)
    passed = {"<=": number <= threshold, "<": number < threshold, ">=": number >= threshold,
              ">": number > threshold, "==": number == threshold}[relation]
    return Check(name, number, float(threshold), relation, bool(passed))


def status_check(name: str, status: str, allowed: Sequence[str]) -> Check:
    """Check that a terminal status is one of ``allowed``."""
    return Check(name, status, " or ".join(allowed), "in", status in allowed)


def tracking_error(x: ArrayLike, reference: ArrayLike, outputs: Sequence[int]) -> FloatArray:
    """``e_k = x_k[outputs] - r_k`` with a yaw output wrapped to ``(-pi, pi]``.

    Parameters
    ----------
    x : array_like, shape (K + 1, 12)
        State trajectory.
    reference : array_like, shape (K + 1, 12)
        Full-state reference (only the ``outputs`` columns are used).
    outputs : sequence of int
        Tracked state indices (the rows of ``C``, which select states).

    Returns
    -------
    ndarray, shape (K + 1, len(outputs))
    """
    idx = list(outputs)
    e = np.asarray(x, dtype=float)[:, idx] - np.asarray(reference, dtype=float)[:, idx]
    for j, i in enumerate(idx):
        if i == YAW:
            e[:, j] = wrap_angle(e[:, j])  # the package's one convention, [-pi, pi)
    return e


def _rms(values: FloatArray) -> float | None:
    return None if values.size == 0 else float(np.sqrt(np.mean(values**2)))


def position_rms(x: ArrayLike, reference: ArrayLike, t: ArrayLike, start: float = 0.0) -> float | None:
    """Position RMS ``sqrt(mean_k ||e_pos,k||^2)`` over ``t_k >= start`` (``None`` for an empty window)."""
    e = tracking_error(x, reference, POSITION)
    window = np.asarray(t) >= start - 1e-9
    if not np.any(window):
        return None
    return float(np.sqrt(np.mean(np.sum(e[window] ** 2, axis=1))))


def position_max(x: ArrayLike, reference: ArrayLike, t: ArrayLike, start: float = 0.0) -> float | None:
    """``max_k ||e_pos,k||_2`` over ``t_k >= start`` (``None`` for an empty window)."""
    e = tracking_error(x, reference, POSITION)
    window = np.asarray(t) >= start - 1e-9
    return float(np.max(np.linalg.norm(e[window], axis=1))) if np.any(window) else None


def settling_time(x: ArrayLike, reference: ArrayLike, t: ArrayLike, band: float = SETTLING_BAND) -> float:
    """Time from which ``max_i |e_pos,i| <= band`` [m] holds to the end (0 if always; the final time if never).

    :func:`uavtrack.analysis.metrics.settling_time` with an absolute band around 0, the final time for
    "never settles" and times ``t_k - t_0`` (the runs start at ``t_0 = 0``). A NaN error counts as inside
    here (as this metric always did), unlike the roll-doublet settling times.

    Examples
    --------
    >>> t = np.arange(4) * 1.0
    >>> x = np.zeros((4, 12)); x[:, 0] = [1.0, 0.2, 0.01, 0.0]
    >>> settling_time(x, np.zeros((4, 12)), t)
    2.0
    """
    e = np.max(np.abs(tracking_error(x, reference, POSITION)), axis=1)
    e = np.where(np.isnan(e), 0.0, e)
    return _settling_time(np.asarray(t, dtype=float), e, 0.0, band=band, band_kind="absolute", never="final",
                          clock="samples")


def control_energy(du: ArrayLike, R: ArrayLike, dt: float) -> float:
    """``E_u = dt sum_k du_k^T R du_k``."""
    d = np.asarray(du, dtype=float)
    return float(dt * np.einsum("ki,ij,kj->", d, np.asarray(R, dtype=float), d))


def channel_energies(du: ArrayLike, dt: float) -> list[float]:
    """Per-channel ``dt sum_k du_{k,i}^2`` (N^2 s for the thrust, N^2 m^2 s for the torques)."""
    return [float(v) for v in dt * np.sum(np.asarray(du, dtype=float) ** 2, axis=0)]


def overshoot(x: ArrayLike, reference: ArrayLike, axes: Sequence[int] = POSITION) -> list[float]:
    """Per-axis overshoot [m] past a constant final reference, in the direction of the initial error."""
    xs, rs = np.asarray(x, dtype=float), np.asarray(reference, dtype=float)
    result = []
    for i in axes:
        direction = np.sign(rs[-1, i] - xs[0, i])
        result.append(float(max(0.0, np.max(direction * (xs[:, i] - rs[-1, i])))) if direction else 0.0)
    return result


def output_statistics(x: ArrayLike, reference: ArrayLike, t: ArrayLike, outputs: Sequence[int],
                      names: Sequence[str], start: float = STEADY_START) -> dict[str, dict[str, float | None]]:
    """Per-output RMS and max ``|e|`` over the full and the steady window.

    Returns
    -------
    dict
        ``{output name: {"rms": ..., "max": ..., "rms_steady": ..., "max_steady": ...}}``.
    """
    e = tracking_error(x, reference, outputs)
    window = np.asarray(t) >= start - 1e-9
    stats: dict[str, dict[str, float | None]] = {}
    for j, i in enumerate(outputs):
        column, steady = e[:, j], e[window, j]
        stats[names[i]] = {"rms": _rms(column), "max": float(np.max(np.abs(column))),
                           "rms_steady": _rms(steady),
                           "max_steady": float(np.max(np.abs(steady))) if steady.size else None}
    return stats


def max_discrepancy(x_a: ArrayLike, x_b: ArrayLike, names: Sequence[str]) -> dict[str, float]:
    """``max_k |x_a - x_b|`` per state over the common samples (e.g. nonlinear against linear)."""
    a, b = np.asarray(x_a, dtype=float), np.asarray(x_b, dtype=float)
    count = min(a.shape[0], b.shape[0])
    diff = np.max(np.abs(a[:count] - b[:count]), axis=0)
    return {name: float(v) for name, v in zip(names, diff, strict=True)}


def yaw_drift_std(n_steps: int, sigma_psi: float, sigma_psi_rate: float, dt: float) -> float:
    """Predicted standard deviation of an undriven noisy yaw double integrator after ``n_steps``.

    ``Var psi_N = N s_psi^2 + s_rate^2 dt^2 (N - 1) N (2N - 1) / 6`` (noisy sine tracking, quadrotor paper Figs. 8-9).
    """
    N = float(n_steps)
    return float(np.sqrt(N * sigma_psi**2 + sigma_psi_rate**2 * dt**2 * (N - 1.0) * N * (2.0 * N - 1.0) / 6.0))


def block_rms(errors: ArrayLike, indices: Sequence[int], mask: ArrayLike | None = None) -> float | None:
    """``sqrt(mean over samples and indices of errors^2)``, optionally over the samples in ``mask``."""
    e = np.asarray(errors, dtype=float)[:, list(indices)]
    if mask is not None:
        e = e[np.asarray(mask, dtype=bool)]
    return _rms(e)
