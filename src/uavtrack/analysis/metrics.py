"""Comparison metrics of the roll-doublet runs (thesis Tables 2.1 and 3.1; docs/theory/baseline-controllers.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..conventions import RAD_TO_DEG
from ..errors import InvalidValueError
from ..models.ultrastick import WASHOUT_CORNER
from ..sim.result import SimulationResult
from ..sim.scenario import ROLL_DOUBLET_TIMES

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


def settling_time(t: FloatArray, y: FloatArray, target: float, start: int, stop: int,
                  band: float = SETTLING_BAND) -> float:
    """Time after sample ``start`` until ``y`` enters ``target +- band |target|`` for good.

    "For good" means it does not leave the band again before sample ``stop`` (exclusive).
    Returns ``inf`` when ``y`` is outside the band at ``stop - 1`` (it never settles).
    """
    if not 0 <= start < stop <= len(y):
        raise InvalidValueError(f"need 0 <= start < stop <= {len(y)}; got start={start}, stop={stop}")
    inside = np.abs(y[start:stop] - target) <= band * abs(target)
    if not inside[-1]:
        return float("inf")
    outside = np.flatnonzero(~inside)
    first_good = 0 if outside.size == 0 else int(outside[-1]) + 1
    return float(first_good * (t[1] - t[0]))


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
