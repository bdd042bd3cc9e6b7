"""Comparison metrics of the roll-doublet runs (thesis Tables 2.1 and 3.1; docs/theory/baseline-controllers.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._types import FloatArray
from ..conventions import RAD_TO_DEG
from ..errors import InvalidValueError
from ..models.ultrastick import WASHOUT_CORNER
from ..sim.linear.result import SimulationResult
from ..sim.linear.scenario import ROLL_DOUBLET_TIMES

SETTLING_BAND = 0.05
"""Settling band: within 5 % of the new reference value."""
STEADY_ERROR_TIME = 31.0
"""Time [s] of the first steady roll-error sample (after the 20 s disturbance, before 32 s)."""


@dataclass(frozen=True)
class RollDoubletMetrics:
    """One row of the comparison table; angles in deg, rates in deg/s, times in s."""

    Ts1_s: float
    Ts2_s: float
    mean_abs_e_phi_deg: float
    mean_abs_rbar_dps: float
    norm_p_dps: float
    norm_da_deg: float
    norm_dr_deg: float
    rms_p_dps: float
    rms_da_deg: float
    rms_dr_deg: float
    peak_da_deg: float
    peak_dr_deg: float
    saturated: bool
    e_phi_31s_deg: float
    e_phi_end_deg: float


def settling_index(y: ArrayLike, target: float, start: int, stop: int, *, band: float = SETTLING_BAND,
                   band_kind: Literal["relative", "absolute"] = "relative") -> NDArray[np.int64]:
    """Sample from which ``y`` stays inside the settling band up to sample ``stop`` (exclusive).

    The one definition of "settled" shared by every settling time of the package: inside means
    ``|y - target| <= band |target|`` (``band_kind="relative"``) or ``|y - target| <= band``
    (``"absolute"``); non-finite samples count as outside.

    Parameters
    ----------
    y : array_like, shape (..., K)
        Responses, one per leading index; samples along the last axis.
    target : float
        Value the response settles to.
    start, stop : int
        The window is samples ``start <= k < stop`` with ``0 <= start < stop <= K``.
    band : float
        Half-width of the band, a fraction of ``|target|`` or an absolute value (see ``band_kind``).
    band_kind : {"relative", "absolute"}
        How ``band`` is read.

    Returns
    -------
    ndarray of int64, shape (...)
        ``start`` when ``y`` is inside over the whole window, the sample after its last one outside
        otherwise, and ``stop`` when it is outside at ``stop - 1`` (it never settles).

    Examples
    --------
    >>> settling_index([0.0, 0.5, 0.97, 1.2, 0.99, 1.01], 1.0, 0, 6).item()
    4
    """
    values = np.asarray(y, dtype=float)
    if values.ndim == 0 or not 0 <= start < stop <= values.shape[-1]:
        raise InvalidValueError(f"need 0 <= start < stop <= {values.shape[-1] if values.ndim else 0}; "
                                f"got start={start}, stop={stop}")
    if band_kind not in ("relative", "absolute"):
        raise InvalidValueError(f"band_kind must be 'relative' or 'absolute'; got {band_kind!r}")
    width = band * abs(target) if band_kind == "relative" else band
    with np.errstate(invalid="ignore"):
        outside = ~(np.abs(values[..., start:stop] - target) <= width)
    last = (stop - 1) - np.argmax(outside[..., ::-1], axis=-1)
    return np.asarray(np.where(outside.any(axis=-1), last + 1, start), dtype=np.int64)


def settling_time(t: FloatArray, y: FloatArray, target: float, start: int = 0, stop: int | None = None,
                  band: float = SETTLING_BAND, *, band_kind: Literal["relative", "absolute"] = "relative",
                  never: Literal["inf", "final"] = "inf", clock: Literal["steps", "samples"] = "steps") -> float:
    """Time after sample ``start`` until ``y`` enters the band around ``target`` for good.

    "For good" means it does not leave the band again before sample ``stop`` (exclusive); the band
    is that of :func:`settling_index`. The roll-doublet metrics (thesis Tables 2.1 and 3.1) use the
    defaults; the quadrotor metrics pass ``band_kind="absolute", never="final", clock="samples"``.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Sample times [s].
    y : ndarray, shape (K,)
        Response.
    target : float
        Value the response settles to.
    start, stop : int
        Window ``start <= k < stop`` (``stop`` defaults to ``K``).
    band : float
        Half-width of the band (relative to ``|target|`` or absolute, see ``band_kind``).
    band_kind : {"relative", "absolute"}
        How ``band`` is read.
    never : {"inf", "final"}
        Result when ``y`` is outside at ``stop - 1``: ``inf``, or the elapsed time of sample ``stop - 1``.
    clock : {"steps", "samples"}
        Elapsed time of sample ``k``: ``(k - start) (t[1] - t[0])`` (uniform sampling) or ``t[k] - t[start]``.

    Returns
    -------
    float
        0 when ``y`` is inside over the whole window.

    Examples
    --------
    >>> t = np.arange(6) * 0.1
    >>> y = np.array([0.0, 0.5, 0.97, 1.2, 0.99, 1.01])
    >>> round(settling_time(t, y, 1.0), 12)
    0.4
    >>> settling_time(t, y, 1.0, stop=4), settling_time(t, y, 1.0, stop=4, never="final", clock="samples")
    (inf, 0.30000000000000004)
    >>> settling_time(t, y, 1.0, band=0.25, band_kind="absolute", clock="samples")
    0.2
    """
    end = len(y) if stop is None else stop
    if never not in ("inf", "final") or clock not in ("steps", "samples"):
        raise InvalidValueError(f"never must be 'inf' or 'final' and clock 'steps' or 'samples'; got {never!r}, "
                                f"{clock!r}")
    first_good = int(settling_index(y, target, start, end, band=band, band_kind=band_kind))
    if first_good >= end:
        if never == "inf":
            return float("inf")
        first_good = end - 1
    if clock == "steps":
        return float((first_good - start) * (t[1] - t[0]))
    return float(t[first_good] - t[start])


def washout(r: FloatArray, dt: float, corner: float = WASHOUT_CORNER) -> FloatArray:
    """``r_bar`` of the washout ``s / (s + a)`` applied to samples of ``r`` (ZOH of the filter).

    ``xF[k+1] = e^(-a dt) xF[k] + (1 - e^(-a dt)) / a r[k]``, ``r_bar[k] = r[k] - a xF[k]``; over
    the last axis of a ``(..., T)`` array.
    """
    decay = np.exp(-corner * dt)
    gain = (1.0 - decay) / corner
    state = np.zeros(r.shape[:-1])
    out = np.empty_like(r)
    for k in range(r.shape[-1]):
        out[..., k] = r[..., k] - corner * state
        state = decay * state + gain * r[..., k]
    return out


def roll_doublet_metrics(result: SimulationResult) -> RollDoubletMetrics:
    """Metrics of a single roll-doublet run (outputs ``p``, ``r``, ``phi``; inputs ``delta_a, delta_r``)."""
    if np.ndim(result.status) != 0:
        raise InvalidValueError("roll_doublet_metrics takes a single run; index the batch first")
    t = result.t
    dt = float(t[1] - t[0])
    phi, p, r = (result.output(name) for name in ("phi", "p", "r"))
    phi_ref = result.ref[:, 0]
    up, down = (int(round(time / dt)) for time in ROLL_DOUBLET_TIMES)
    steps = len(t)
    e_phi = (phi - phi_ref) * RAD_TO_DEG
    r_bar = washout(r, dt) * RAD_TO_DEG
    delta_a, delta_r = result.u[:, 0] * RAD_TO_DEG, result.u[:, 1] * RAD_TO_DEG
    p_dps = p * RAD_TO_DEG

    def norm(v: FloatArray) -> float:
        return float(np.sqrt(np.sum(v**2)))

    def rms(v: FloatArray) -> float:
        return float(np.sqrt(np.mean(v**2)))

    return RollDoubletMetrics(
        Ts1_s=settling_time(t, phi, float(phi_ref[up]), up, down),
        Ts2_s=settling_time(t, phi, float(phi_ref[down]), down, steps),
        mean_abs_e_phi_deg=float(np.mean(np.abs(e_phi))),
        mean_abs_rbar_dps=float(np.mean(np.abs(r_bar))),
        norm_p_dps=norm(p_dps), norm_da_deg=norm(delta_a), norm_dr_deg=norm(delta_r),
        rms_p_dps=rms(p_dps), rms_da_deg=rms(delta_a), rms_dr_deg=rms(delta_r),
        peak_da_deg=float(np.max(np.abs(delta_a))), peak_dr_deg=float(np.max(np.abs(delta_r))),
        saturated=bool(np.any(result.saturated)),
        e_phi_31s_deg=float(e_phi[min(int(round(STEADY_ERROR_TIME / dt)), steps - 1)]),
        e_phi_end_deg=float(e_phi[-1]),
    )
