"""Scores of an attitude estimate: errors against a reference and the reference-free checks.

Pure functions on :class:`~uavtrack.estimation.attitude.AttitudeResult` and
:class:`~uavtrack.estimation.logs.types.FlightLog`; the target tables that use them live in
:mod:`uavtrack.experiments.estimate.targets`. The checks and targets are described in
docs/theory/attitude-filters.md (real flights, consistency checks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.conventions import quaternion_to_euler, wrap_angle
from uavtrack.estimation.attitude.kernels import KERNELS
from uavtrack.estimation.attitude.result import AttitudeResult
from uavtrack.estimation.logs.types import FlightLog, ReferenceStream

__all__ = [
    "AngleErrors",
    "accelerometer_tilt_blocks",
    "angle_errors",
    "gyro_only_departure",
    "mag_heading",
    "reference_at",
    "vector_wind_mean",
]


@dataclass(frozen=True)
class AngleErrors:
    """Statistics of ``wrap(estimate − reference)`` per Euler angle (rad): RMS, mean, std, signed min/max, |mean|."""

    rms: FloatArray
    mean: FloatArray
    std: FloatArray
    minimum: FloatArray
    maximum: FloatArray
    mean_abs: FloatArray
    samples: int


def reference_at(t: FloatArray, reference: ReferenceStream | None, max_gap_s: float = 0.05) -> FloatArray:
    """Reference Euler angles ``(N, 3)`` at times ``t``: nearest valid sample within ``max_gap_s``, else NaN."""
    out = np.full((np.size(t), 3), np.nan)
    if reference is None or reference.t.size == 0:
        return out
    euler = quaternion_to_euler(reference.q_wxyz)
    right = np.clip(np.searchsorted(reference.t, t), 0, reference.t.size - 1)
    left = np.clip(right - 1, 0, reference.t.size - 1)
    nearest = np.where(np.abs(reference.t[left] - t) <= np.abs(reference.t[right] - t), left, right)
    close = np.abs(reference.t[nearest] - t) <= max_gap_s
    use = close & reference.valid[nearest]
    out[use] = euler[nearest[use]]
    return out


def angle_errors(estimate: FloatArray, reference: FloatArray, mask: np.ndarray | None = None) -> AngleErrors:
    """Error statistics of Euler angles ``(N, 3)`` where both are finite (and ``mask`` holds)."""
    err = wrap_angle(np.asarray(estimate) - np.asarray(reference))
    use = np.isfinite(err).all(axis=1)
    if mask is not None:
        use &= mask
    e = err[use]
    if e.shape[0] == 0:
        nan = np.full(3, np.nan)
        return AngleErrors(nan, nan, nan, nan, nan, nan, 0)
    return AngleErrors(
        rms=np.sqrt(np.mean(e**2, axis=0)),
        mean=e.mean(axis=0),
        std=e.std(axis=0),
        minimum=e.min(axis=0),
        maximum=e.max(axis=0),
        mean_abs=np.abs(e).mean(axis=0),
        samples=int(e.shape[0]),
    )


def accelerometer_tilt_blocks(log: FlightLog, windows: list[tuple[float, float]], block_s: float = 1.0) -> FloatArray:
    """Tilt from 1 s means of the accelerometer in each window: rows ``(t_mid, φ, θ)`` (thesis eq. 4.4)."""
    rows = []
    t, f = log.imu.t, log.imu.accel
    for t0, t1 in windows:
        start = t0
        while start + block_s <= t1 + 1e-9:
            sel = (t >= start) & (t < start + block_s) & np.isfinite(f).all(axis=1)
            if sel.any():
                mean = f[sel].mean(axis=0)
                phi = np.arctan2(-mean[1], -mean[2])
                theta = np.arctan2(mean[0], np.hypot(mean[1], mean[2]))
                rows.append((start + 0.5 * block_s, phi, theta))
            start += block_s
    return np.array(rows).reshape(-1, 3)


def mag_heading(field: FloatArray, phi: FloatArray, theta: FloatArray, declination: float = 0.0) -> FloatArray:
    """Tilt-compensated magnetic heading of body fields ``(N, 3)`` plus the declination (thesis eq. 4.5)."""
    out = np.array([KERNELS.level_heading(m, a, b) for m, a, b in zip(field, phi, theta, strict=True)])
    return wrap_angle(out + declination)


def block_means(t: FloatArray, values: FloatArray, centres: FloatArray, block_s: float = 1.0) -> FloatArray:
    """Mean of ``values`` over ``[c − block/2, c + block/2)`` for each centre (NaN where empty)."""
    out = np.full((centres.size, *values.shape[1:]), np.nan)
    for i, c in enumerate(centres):
        sel = (t >= c - 0.5 * block_s) & (t < c + 0.5 * block_s)
        if sel.any():
            out[i] = np.nanmean(values[sel], axis=0)
    return out


def gyro_only_departure(result: AttitudeResult, log: FlightLog, t_switch: float, horizons: tuple[float, ...]) -> list:
    """Largest |ψ̂ − ψ_gyro| within each horizon after ``t_switch`` (target T6).

    ``ψ_gyro`` propagates the estimate at ``t_switch`` with the raw gyro minus the bias estimated then,
    using the same closed-form Heun step as the filter.
    """
    k0 = int(np.searchsorted(result.t, t_switch))
    if k0 >= result.t.size or not np.isfinite(result.q_wxyz[k0]).all():
        return [float("nan")] * len(horizons)
    q = result.q_wxyz[k0].copy()
    b = result.bias[k0]
    gyro_t, gyro = log.imu.t, log.imu.gyro
    j0 = int(np.searchsorted(gyro_t, result.t[k0]))
    t_end = result.t[k0] + max(horizons)
    worst = dict.fromkeys(horizons, 0.0)
    j = j0
    while j + 1 < gyro_t.size and gyro_t[j + 1] <= t_end:
        q, _, _ = KERNELS.heun_step(q, gyro[j] - b, gyro[j + 1] - b, gyro_t[j + 1] - gyro_t[j])
        q = q / np.linalg.norm(q)
        j += 1
        k = int(np.searchsorted(result.t, gyro_t[j]))
        if k >= result.t.size or result.t[k] != gyro_t[j]:
            continue
        psi_gyro = KERNELS.euler_of(q)[2]
        departure = abs(float(wrap_angle(result.euler[k, 2] - psi_gyro)))
        for h in horizons:
            if gyro_t[j] - result.t[k0] <= h:
                worst[h] = max(worst[h], departure)
    return [worst[h] for h in horizons]


def vector_wind_mean(result: AttitudeResult, t0: float, t1: float) -> tuple[float, float, float]:
    """Vector-averaged wind over ``[t0, t1]``: speed (m/s), "from" direction (rad, [0, 2π)) and mean pitot scale."""
    if result.wind is None:
        return float("nan"), float("nan"), float("nan")
    sel = (result.t >= t0) & (result.t <= t1) & np.isfinite(result.wind.speed)
    if not sel.any():
        return float("nan"), float("nan"), float("nan")
    w_n = np.mean(result.wind.speed[sel] * np.cos(result.wind.direction_to[sel]))
    w_e = np.mean(result.wind.speed[sel] * np.sin(result.wind.direction_to[sel]))
    direction_from = float(np.mod(np.arctan2(w_e, w_n) + np.pi, 2 * np.pi))
    return float(np.hypot(w_n, w_e)), direction_from, float(np.mean(result.wind.scale[sel]))
