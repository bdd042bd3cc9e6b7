"""Metrics of a nonlinear flight: its roll doublets and the on-board filter's error (docs/theory/nonlinear-flight.md).

:func:`flight_doublets` measures each roll doublet the autopilot flew (``+A`` then ``-A`` on the roll
reference) with the definitions of the linear comparison (thesis Tables 2.1 and 3.1,
:mod:`uavtrack.analysis.metrics`): ``Ts1``, ``Ts2`` the 5 % settling times of the true roll angle after the
two steps, and the steady error, the mean of ``|φ − φ_ref|`` over the last second of each half.
:func:`onboard_errors` compares the on-board filter's attitude with the truth, airborne.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..conventions import RAD_TO_DEG, wrap_angle
from ..sim.fixed_wing.record import FlightRecord
from .metrics import settling_time

__all__ = ["STEADY_WINDOW_S", "FlightDoublet", "OnboardErrors", "flight_doublets", "onboard_errors"]

STEADY_WINDOW_S = 1.0
"""The last part of each doublet half over which the steady error is taken [s]."""


@dataclass(frozen=True)
class FlightDoublet:
    """One roll doublet of a flight (times in s, angles in deg)."""

    start_s: float
    amplitude_deg: float
    Ts1_s: float
    Ts2_s: float
    steady_error_deg: float

    def to_json(self) -> dict[str, Any]:
        """The fields as plain JSON numbers (an infinite settling time, never settled, as None).

        Examples
        --------
        >>> FlightDoublet(100.0, 20.0, 1.2, math.inf, 0.5).to_json()["Ts2_s"] is None
        True
        """
        return {name: (round(value, 4) if math.isfinite(value) else None)
                for name, value in vars(self).items()}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` of each run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def flight_doublets(record: FlightRecord) -> tuple[FlightDoublet, ...]:
    """Every roll doublet of ``record``: the true roll angle against the doublet's reference (module docstring).

    A doublet is a run of the DOUBLET phase where the roll reference holds ``+A`` followed at once by a run
    where it holds ``-A`` (the plan's amplitude, ``A > 0``).

    Examples
    --------
    A hand-made record is long to build; see ``tests/analysis/test_flight_metrics.py``.
    """
    amplitude = math.radians(record.plan.doublet_amplitude_deg)
    doublet = record.phase_mask("doublet") if "doublet" in record.phase_names else np.zeros(record.t.size, bool)
    ref = np.nan_to_num(record.phi_ref, nan=0.0)
    up = doublet & np.isclose(ref, amplitude, rtol=0.0, atol=1e-9)
    down = doublet & np.isclose(ref, -amplitude, rtol=0.0, atol=1e-9)
    window = max(1, int(round(STEADY_WINDOW_S / record.dt)))
    phi = record.euler[:, 0]
    out = []
    downs = dict(_runs(down))
    for start, middle in _runs(up):
        if middle not in downs:
            continue  # the flight ended, or the phase left, inside the first half
        stop = downs[middle]
        steady = [np.mean(np.abs(phi[max(a, b - window):b] - ref[max(a, b - window):b])) for a, b in
                  ((start, middle), (middle, stop))]
        out.append(FlightDoublet(
            start_s=float(record.t[start]), amplitude_deg=float(amplitude * RAD_TO_DEG),
            Ts1_s=settling_time(record.t, phi, amplitude, start, middle),
            Ts2_s=settling_time(record.t, phi, -amplitude, middle, stop),
            steady_error_deg=float(np.mean(steady) * RAD_TO_DEG)))
    return tuple(out)


@dataclass(frozen=True)
class OnboardErrors:
    """The on-board filter's attitude error against the truth while airborne (deg; roll, pitch, yaw)."""

    rms_deg: tuple[float, float, float]
    max_deg: tuple[float, float, float]
    samples: int
    held_s: float
    """Time the roll channel held the wings level for want of an estimate [s]."""
    held_airborne_s: float
    """The part of ``held_s`` in the air [s]."""

    def to_json(self) -> dict[str, Any]:
        """Plain JSON values, rounded to 4 decimals."""
        return {"rms_deg": [round(v, 4) for v in self.rms_deg], "max_deg": [round(v, 4) for v in self.max_deg],
                "samples": self.samples, "held_s": round(self.held_s, 3),
                "held_airborne_s": round(self.held_airborne_s, 3)}


def _three(values: np.ndarray) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def onboard_errors(record: FlightRecord) -> OnboardErrors | None:
    """The error of ``record.onboard`` (the filter flown on) against the truth, airborne; None without one.

    The filter's rows are matched to the record rows of their IMU instants; rows where it reports no
    attitude are left out (and counted in ``held_s`` where the roll channel was held).
    """
    track = record.onboard
    if track is None:
        return None
    rows = np.clip(np.rint((track.t - record.t[0]) / record.dt).astype(int), 0, record.t.size - 1)
    airborne = ~record.on_ground[rows] & track.valid
    err = wrap_angle(track.euler[airborne] - record.euler[rows[airborne]]) * RAD_TO_DEG
    rms = _three(np.sqrt(np.mean(err**2, axis=0))) if err.size else (math.nan,) * 3
    peak = _three(np.max(np.abs(err), axis=0)) if err.size else (math.nan,) * 3
    held = record.estimate_held if record.estimate_held is not None else np.zeros(record.t.size, bool)
    return OnboardErrors(rms_deg=rms, max_deg=peak, samples=int(airborne.sum()),
                         held_s=float(held.sum() * record.dt),
                         held_airborne_s=float((held & ~record.on_ground).sum() * record.dt))
