"""Figures of ``uavtrack fly`` (docs/theory/nonlinear-flight.md, output; matplotlib with the Agg backend).

:func:`write_flight_figures` writes, into one folder:

* ``path.png``: the 3-D flight path (north, east, altitude) coloured by autopilot phase, with its ground
  track and the plan's waypoints;
* ``attitude.png``: roll (with the roll controller's reference), pitch and yaw against time, the phases
  shaded;
* ``surfaces.png``: the aileron, elevator and rudder positions (the commands dashed) and the throttle, with
  the surface limits.

Only plotting transforms are done here (degrees, yaw wrapped to ±180°, altitude = −down); the numbers come
from the flight record.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ..conventions import RAD_TO_DEG, wrap_angle
from ..sim.fixed_wing.record import FlightRecord
from .plots import save

__all__ = ["attitude_figure", "path_figure", "surfaces_figure", "write_flight_figures"]

_SURFACE_LIMITS_DEG = {"aileron": 25.0, "elevator": 25.0, "rudder": 10.0}


def _phase_spans(record: FlightRecord) -> list[tuple[str, float, float]]:
    spans = []
    change = np.flatnonzero(np.diff(record.phase) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [record.t.size]])
    for start, end in zip(starts, ends, strict=True):
        spans.append((record.phase_names[int(record.phase[start])], float(record.t[start]),
                      float(record.t[end - 1])))
    return spans


def _shade(axes: list, record: FlightRecord) -> None:
    colors = plt.get_cmap("tab20")
    for name, t0, t1 in _phase_spans(record):
        color = colors(record.phase_names.index(name) % 20)
        for ax in axes:
            ax.axvspan(t0, t1, color=color, alpha=0.12, lw=0)


def path_figure(record: FlightRecord) -> Figure:
    """The 3-D path coloured by phase, with the waypoints on the ground track."""
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    north, east, altitude = record.pos_ned[:, 0], record.pos_ned[:, 1], -record.pos_ned[:, 2]
    colors = plt.get_cmap("tab20")
    for i, name in enumerate(record.phase_names):
        mask = record.phase == i
        if mask.any():
            # one line per phase, broken where the aircraft is in another phase
            ax.plot(np.where(mask, east, np.nan), np.where(mask, north, np.nan), np.where(mask, altitude, np.nan),
                    color=colors(i % 20), lw=1.5, label=name)
    ax.plot(east, north, np.zeros_like(altitude), color="0.7", lw=0.6, label="ground track")
    waypoints = record.plan.waypoints
    if waypoints:
        ax.scatter([w.east_m for w in waypoints], [w.north_m for w in waypoints],
                   [w.altitude_m for w in waypoints], marker="x", color="k", s=30, label="waypoints")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_zlabel("altitude [m]")
    summary = record.summary
    ax.set_title(f"{record.controller}: {summary.waypoints_passed}/{summary.waypoints_total} waypoints, "
                 f"sink rate at touchdown {summary.max_sink_rate_mps:.2f} m/s")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    return fig


def attitude_figure(record: FlightRecord) -> Figure:
    """Roll with its reference, pitch and yaw [deg] against time, the phases shaded."""
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    labels = ("roll φ", "pitch θ", "yaw ψ")
    for j, ax in enumerate(axes):
        angle = wrap_angle(record.euler[:, j]) * RAD_TO_DEG
        if j == 2:  # yaw in (-180, 180], the line broken where it wraps
            angle = np.where(np.abs(np.diff(angle, prepend=angle[0])) > 180.0, np.nan, angle)
        ax.plot(record.t, angle, lw=0.8, label=labels[j])
        ax.set_ylabel(f"{labels[j]} [deg]")
        ax.grid(alpha=0.3)
    axes[0].plot(record.t, record.phi_ref * RAD_TO_DEG, "k--", lw=0.8, label="φ reference")
    axes[0].legend(loc="upper right", fontsize=8)
    _shade(list(axes), record)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"attitude of the flight ({record.controller} roll channel)")
    return fig


def surfaces_figure(record: FlightRecord) -> Figure:
    """Surface positions and commands [deg] with their limits, and the throttle."""
    fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True)
    for j, name in enumerate(("aileron", "elevator", "rudder")):
        ax = axes[j]
        if record.surfaces.shape[1] > j:
            ax.plot(record.t, record.surfaces[:, j] * RAD_TO_DEG, lw=0.8, label="position")
        ax.plot(record.t, record.command(name) * RAD_TO_DEG, "--", lw=0.6, label="command")
        limit = _SURFACE_LIMITS_DEG[name]
        for sign in (-1.0, 1.0):
            ax.axhline(sign * limit, color="r", lw=0.6, ls=":")
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[3].plot(record.t, record.throttle, lw=0.8, label="throttle")
    axes[3].plot(record.t, record.command("brake"), lw=0.8, label="brake")
    axes[3].set_ylabel("throttle, brake")
    axes[3].set_ylim(-0.05, 1.05)
    axes[3].legend(loc="upper right", fontsize=8)
    axes[3].grid(alpha=0.3)
    _shade(list(axes), record)
    axes[-1].set_xlabel("t [s]")
    return fig


def write_flight_figures(record: FlightRecord, folder: Path) -> list[Path]:
    """Write ``path.png``, ``attitude.png`` and ``surfaces.png`` into ``folder``; return their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, build in (("path", path_figure), ("attitude", attitude_figure), ("surfaces", surfaces_figure)):
        written += save(build(record), folder / f"{name}.png")
    return written
