"""Figures of ``uavtrack estimate`` (docs/theory/attitude-filters.md; matplotlib with the Agg backend).

:func:`write_estimate_figures` writes, into one folder:

* ``attitude.png``: φ, θ, ψ against time for our estimate, the reference and the compared estimators, with the
  background shaded by mode (thesis Section 4.2) and vertical lines at the mode events;
* ``errors.png``: ``wrap(estimate − reference)`` per angle, with a ±2σ band for our estimate (the body-axis
  attitude σ used as a proxy for the Euler-angle σ) and the RMS over the valid reference in the legend;
* ``modes.png``: the mode timeline, the 3A course updates inside mode 3, and the events with time and reason;
* ``nis.png``: NIS/dof per sensor (gating and consistency checks), accepted and rejected attempts, the 95 % χ²
  bound per dof and a running mean of the accepted attempts, on a log scale;
* ``wind.png`` (only with a wind track holding finite values, thesis Section 4.5.1): wind speed, "from"
  direction and pitot scale ``k``, each with a ±1σ band, and the period in which the wind filter reports ``ready``.

Only plotting transforms are done here (degrees, angle wrapping, breaking lines at wraps, nearest-sample lookup of
the reference, RMS and running means for the legends); the numbers come from the estimator.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..conventions import RAD_TO_DEG, wrap_angle
from ..estimation.attitude.flags import Mode, Sensor, Submode
from ..estimation.attitude.result import AttitudeResult, ModeEvent
from .plots import save

__all__ = [
    "MODE_COLORS",
    "MODE_LABELS",
    "attitude_figure",
    "error_figure",
    "mode_figure",
    "nis_figure",
    "wind_figure",
    "write_estimate_figures",
]

Compared = Mapping[str, tuple[np.ndarray, np.ndarray]]
"""Other estimators: name -> (t (M,), euler (M, 3) in rad)."""

MODE_LABELS = {
    int(Mode.INIT): "1 init",
    int(Mode.GROUND): "2 ground",
    int(Mode.AIR_GPS): "3 air+GPS",
    int(Mode.AIR_NO_GPS): "4 air no GPS",
    int(Mode.LANDED): "5 landed",
}
"""Legend text of the modes (thesis Section 4.2, MODE 1-5)."""

MODE_COLORS = {
    int(Mode.INIT): "#9e9e9e",
    int(Mode.GROUND): "#c49a5a",
    int(Mode.AIR_GPS): "#4caf50",
    int(Mode.AIR_NO_GPS): "#ff9800",
    int(Mode.LANDED): "#5c6bc0",
}
"""One colour per mode, shared by every figure."""

_ANGLES = ("φ", "θ", "ψ")
_CHI2_95 = {1: 3.841458820694124, 2: 5.991464547107979, 3: 7.814727903251178}
"""95 % quantiles of χ²_dof (the bound of the NIS consistency check)."""
_NIS_FLOOR = 1e-6
"""NIS/dof values below this are drawn at it, so that the log scale can show them."""
_RUNNING_WINDOW = 50
"""Number of accepted attempts in the running mean of NIS/dof."""
_SHADE_ALPHA = 0.12


# ---------------------------------------------------------------------------------------------------------- helpers


def _mode_label(mode: int) -> str:
    return MODE_LABELS.get(mode, f"{mode} ?")


def _mode_color(mode: int) -> str:
    return MODE_COLORS.get(mode, "#ffffff")


def _runs(values: np.ndarray) -> list[tuple[int, int, int]]:
    """Runs of equal values as ``(value, start, stop)`` index triples (``stop`` exclusive)."""
    v = np.asarray(values)
    if v.size == 0:
        return []
    change = np.flatnonzero(v[1:] != v[:-1]) + 1
    starts = np.concatenate(([0], change))
    stops = np.concatenate((change, [v.size]))
    return [(int(v[a]), int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def _spans(t: np.ndarray, values: np.ndarray) -> list[tuple[int, float, float]]:
    """Time spans ``(value, t_start, t_end)`` of the runs of ``values``; a run ends where the next begins."""
    n = t.size
    return [(value, float(t[a]), float(t[b] if b < n else t[-1])) for value, a, b in _runs(values)]


def _shade_modes(ax: Axes, t: np.ndarray, mode: np.ndarray) -> None:
    """Shade the background of ``ax`` by mode."""
    for value, t0, t1 in _spans(t, mode):
        ax.axvspan(t0, t1, color=_mode_color(value), alpha=_SHADE_ALPHA, linewidth=0)


def _mode_handles(modes: np.ndarray) -> list[Patch]:
    """Legend patches of the modes that occur (all five when none do)."""
    present = sorted({int(m) for m in np.unique(modes)} & set(MODE_LABELS)) or sorted(MODE_LABELS)
    return [Patch(facecolor=_mode_color(m), alpha=0.5, label=_mode_label(m)) for m in present]


def _event_lines(ax: Axes, events: tuple[ModeEvent, ...]) -> None:
    for event in events:
        ax.axvline(event.t, color="k", linestyle=":", linewidth=0.8, alpha=0.7)


def _break_wraps(t: np.ndarray, y: np.ndarray, period: float = 360.0) -> tuple[np.ndarray, np.ndarray]:
    """Insert a NaN between samples that jump by more than half a ``period``, so wrapped angles draw no verticals."""
    if y.size < 2:
        return t, y
    jumps = np.flatnonzero(np.abs(np.diff(np.nan_to_num(y, nan=0.0))) > 0.5 * period) + 1
    jumps = jumps[np.isfinite(y[jumps]) & np.isfinite(y[jumps - 1])]
    if jumps.size == 0:
        return t, y
    return np.insert(t.astype(float), jumps, np.nan), np.insert(y.astype(float), jumps, np.nan)


def _angle_deg(euler: np.ndarray, axis: int) -> np.ndarray:
    """One Euler angle in degrees; ψ wrapped to ``[-180, 180)`` so that every source uses the same range."""
    values = np.asarray(euler, dtype=float)[:, axis]
    if axis == 2:
        values = wrap_angle(values)
    return values * RAD_TO_DEG


def _as_euler(values: np.ndarray | None, n: int) -> np.ndarray:
    """``values`` as an ``(n, 3)`` float array, all NaN when missing."""
    if values is None:
        return np.full((n, 3), np.nan)
    out = np.asarray(values, dtype=float)
    return out.reshape(n, 3) if out.size == 3 * n else np.full((n, 3), np.nan)


def _nearest(t_from: np.ndarray, t_to: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nearest ``t_from`` sample for each ``t_to`` time, and whether it lies within one step."""
    if t_from.size == 0:
        return np.zeros(t_to.size, dtype=int), np.zeros(t_to.size, dtype=bool)
    right = np.clip(np.searchsorted(t_from, t_to), 0, t_from.size - 1)
    left = np.clip(right - 1, 0, t_from.size - 1)
    pick = np.where(np.abs(t_from[left] - t_to) <= np.abs(t_from[right] - t_to), left, right)
    step = float(np.median(np.diff(t_from))) if t_from.size > 1 else np.inf
    return pick, np.abs(t_from[pick] - t_to) <= step


def _reference_on(t: np.ndarray, reference: np.ndarray, t_other: np.ndarray) -> np.ndarray:
    """The reference (given on ``t``) at the times ``t_other``: the nearest sample within one step, else NaN."""
    if t_other.shape == t.shape and np.array_equal(t_other, t):
        return reference
    pick, close = _nearest(t, t_other)
    out = reference[pick] if t.size else np.full((t_other.size, 3), np.nan)
    return np.where(close[:, None], out, np.nan)


def _rms_text(error_deg: np.ndarray) -> str:
    finite = error_deg[np.isfinite(error_deg)]
    if finite.size == 0:
        return "RMS n/a"
    return f"RMS {float(np.sqrt(np.mean(finite**2))):.2f}°"


def _suptitle(fig: Figure, title: str, what: str) -> None:
    fig.suptitle(f"{title}: {what}" if title else what)


def _compared_items(compared: Compared | None) -> list[tuple[str, np.ndarray, np.ndarray]]:
    items = []
    for name, (t_other, euler_other) in (compared or {}).items():
        t_arr = np.asarray(t_other, dtype=float).reshape(-1)
        items.append((name, t_arr, _as_euler(euler_other, t_arr.size)))
    return items


# ---------------------------------------------------------------------------------------------------------- figures


def attitude_figure(result: AttitudeResult, reference_euler: np.ndarray | None, compared: Compared | None = None,
                    *, title: str = "") -> Figure:
    """φ, θ, ψ in degrees: ours, the reference (black dashed) and the compared estimators, shaded by mode.

    Parameters
    ----------
    result : AttitudeResult
        Our estimate; ``euler`` is NaN during mode 1.
    reference_euler : (N, 3) ndarray or None
        Reference angles in rad on ``result.t`` (NaN where no valid reference).
    compared : mapping, optional
        Other estimators: name -> ``(t, euler)`` with ``euler`` in rad.
    title : str
        Prefix of the figure title.

    Returns
    -------
    Figure
    """
    t = np.asarray(result.t, dtype=float)
    reference = _as_euler(reference_euler, t.size)
    others = _compared_items(compared)
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for axis, ax in enumerate(axes):
        _shade_modes(ax, t, result.mode)
        ax.plot(*_break_wraps(t, _angle_deg(result.euler, axis)), color="C0", linewidth=1.2,
                label=result.label or "estimate")
        if np.any(np.isfinite(reference[:, axis])):
            ax.plot(*_break_wraps(t, _angle_deg(reference, axis)), color="k", linestyle="--", linewidth=0.8,
                    label="reference")
        for i, (name, t_other, euler_other) in enumerate(others, start=1):
            ax.plot(*_break_wraps(t_other, _angle_deg(euler_other, axis)), color=f"C{i % 10}", linewidth=0.9,
                    alpha=0.85, label=name)
        _event_lines(ax, result.events)
        ax.set_ylabel(f"{_ANGLES[axis]} [deg]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left", ncol=2 + len(others))
    fig.legend(handles=_mode_handles(result.mode), loc="lower center", ncol=5, fontsize=7, title="mode",
               title_fontsize=7)
    axes[-1].set_xlabel("t [s]")
    _suptitle(fig, title, "attitude")
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    return fig


def error_figure(result: AttitudeResult, reference_euler: np.ndarray | None, compared: Compared | None = None,
                 *, title: str = "") -> Figure:
    """``wrap(estimate − reference)`` in degrees, a ±2σ band for ours, and the RMS of each estimator in the legend.

    The band uses the attitude σ of ``result.sigma[:, :3]`` (body axes) as a proxy for the σ of the Euler angles;
    the axis labels say so. The RMS is taken over the times where both the reference and the estimate are finite.
    The reference of a compared estimator is the nearest sample of ``reference_euler`` within one IMU step.

    Parameters
    ----------
    result : AttitudeResult
        Our estimate.
    reference_euler : (N, 3) ndarray or None
        Reference angles in rad on ``result.t``.
    compared : mapping, optional
        Other estimators: name -> ``(t, euler)``.
    title : str
        Prefix of the figure title.

    Returns
    -------
    Figure
    """
    t = np.asarray(result.t, dtype=float)
    reference = _as_euler(reference_euler, t.size)
    sigma_deg = np.asarray(result.sigma, dtype=float)[:, :3] * RAD_TO_DEG
    ours = wrap_angle(np.asarray(result.euler, dtype=float) - reference) * RAD_TO_DEG
    others = [(name, t_other, wrap_angle(euler_other - _reference_on(t, reference, t_other)) * RAD_TO_DEG)
              for name, t_other, euler_other in _compared_items(compared)]
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for axis, ax in enumerate(axes):
        _shade_modes(ax, t, result.mode)
        band = np.where(np.isfinite(ours[:, axis]), 2.0 * sigma_deg[:, axis], np.nan)
        ax.fill_between(t, -band, band, color="C0", alpha=0.2, linewidth=0, label="±2σ ours (body-axis σ)")
        label = result.label or "estimate"
        ax.plot(t, ours[:, axis], color="C0", linewidth=1.0, label=f"{label} ({_rms_text(ours[:, axis])})")
        for i, (name, t_other, error) in enumerate(others, start=1):
            ax.plot(t_other, error[:, axis], color=f"C{i % 10}", linewidth=0.9, alpha=0.85,
                    label=f"{name} ({_rms_text(error[:, axis])})")
        ax.axhline(0.0, color="k", linewidth=0.6)
        _event_lines(ax, result.events)
        ax.set_ylabel(f"{_ANGLES[axis]} error [deg]\nband ±2σ: body-axis σ\nas Euler-σ proxy", fontsize=7)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", ncol=2 + len(others))
    fig.legend(handles=_mode_handles(result.mode), loc="lower center", ncol=5, fontsize=7, title="mode",
               title_fontsize=7)
    axes[-1].set_xlabel("t [s]")
    _suptitle(fig, title, "attitude error wrap(estimate − reference)")
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    return fig


def mode_figure(result: AttitudeResult, *, title: str = "") -> Figure:
    """The mode timeline: a bar per mode, the 3A course updates as ticks in mode 3, and the annotated events.

    Parameters
    ----------
    result : AttitudeResult
        ``mode``, ``submode`` and ``events`` are drawn.
    title : str
        Prefix of the figure title.

    Returns
    -------
    Figure
    """
    t = np.asarray(result.t, dtype=float)
    mode = np.asarray(result.mode)
    submode = np.asarray(result.submode)
    fig, ax = plt.subplots(figsize=(10, 5))
    for value, t0, t1 in _spans(t, mode):
        ax.broken_barh([(t0, max(t1 - t0, 0.0))], (value - 0.35, 0.7), facecolors=_mode_color(value), alpha=0.6)
    if t.size:
        ax.step(t, mode, where="post", color="k", linewidth=0.8)
    in_a = (mode == int(Mode.AIR_GPS)) & (submode == int(Submode.A))
    handles: list[Any] = _mode_handles(mode)
    if np.any(in_a):
        ticks = ax.scatter(t[in_a], np.full(int(in_a.sum()), float(Mode.AIR_GPS)), marker="|", s=60,
                           color="#1b5e20", linewidths=0.8, label="3A course update (3B between ticks)", zorder=3)
        handles.append(ticks)
    for event in result.events:
        ax.axvline(event.t, color="k", linestyle=":", linewidth=0.8)
        ax.text(event.t, 0.99, f"{event.t:.1f} s\n{event.reason} {event.from_mode}→{event.to_mode}",
                transform=ax.get_xaxis_transform(), rotation=90, va="top", ha="right", fontsize=7)
    ax.set_yticks(sorted(MODE_LABELS), [MODE_LABELS[m] for m in sorted(MODE_LABELS)])
    ax.set_ylim(0.4, 8.5)  # the band above mode 5 holds the event annotations
    ax.set_xlabel("t [s]")
    ax.set_ylabel("mode")
    ax.grid(True, axis="x", alpha=0.3)
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 7), fontsize=7)
    _suptitle(fig, title, "modes")
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    return fig


def _running_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last ``window`` samples (fewer at the start)."""
    if values.size == 0:
        return values
    csum = np.concatenate(([0.0], np.cumsum(values)))
    idx = np.arange(1, values.size + 1)
    lo = np.maximum(idx - window, 0)
    return (csum[idx] - csum[lo]) / (idx - lo)


def nis_figure(result: AttitudeResult, *, title: str = "") -> Figure:
    """NIS/dof per sensor on a log scale: accepted (coloured by mode) and rejected attempts, bounds, running mean.

    The 95 % χ² bound is drawn as ``χ²_dof(0.95)/dof`` for each dof of the sensor, the expected mean 1 as a
    thin line, and the running mean over the last ``50`` accepted attempts in black. Recovery attempts
    (lockout recovery) are marked with triangles.

    Parameters
    ----------
    result : AttitudeResult
        ``innovations`` (one row per update attempt) are drawn.
    title : str
        Prefix of the figure title.

    Returns
    -------
    Figure
    """
    inn = result.innovations
    names = inn.dtype.names or ()
    required = {"t_s", "sensor", "mode", "dof", "nis", "accepted"}
    sensors: list[int] = []
    if inn.size and required <= set(names):
        sensors = [s.value for s in Sensor if np.any(inn["sensor"] == s.value)]
    rows = max(len(sensors), 1)
    fig, axes = plt.subplots(rows, 1, figsize=(12, 1.0 + 2.0 * rows), sharex=True, squeeze=False)
    if not sensors:
        ax = axes[0, 0]
        ax.text(0.5, 0.5, "no innovations", transform=ax.transAxes, ha="center", va="center")
        ax.set_yscale("log")
        ax.set_ylim(1e-3, 1e2)
        ax.set_ylabel("NIS/dof")
    for ax, sensor in zip(axes[: len(sensors), 0], sensors, strict=True):
        sel = inn[inn["sensor"] == sensor]
        dof = np.maximum(sel["dof"], 1.0)
        nis = sel["nis"] / dof
        finite = np.isfinite(nis) & np.isfinite(sel["t_s"])
        shown = np.maximum(np.where(finite, nis, _NIS_FLOOR), _NIS_FLOOR)
        accepted = (sel["accepted"] > 0.5) & finite
        rejected = ~(sel["accepted"] > 0.5) & finite
        for mode in sorted({int(m) for m in sel["mode"][accepted]}):
            pick = accepted & (sel["mode"] == mode)
            ax.scatter(sel["t_s"][pick], shown[pick], s=6, marker="o", color=_mode_color(mode), edgecolors="none",
                       label=f"accepted, {_mode_label(mode)}")
        if np.any(rejected):
            ax.scatter(sel["t_s"][rejected], shown[rejected], s=14, marker="x", color="C3", linewidths=0.8,
                       label="rejected")
        if "recovery" in names and np.any(recovery := (sel["recovery"] > 0.5) & finite):
            ax.scatter(sel["t_s"][recovery], shown[recovery], s=24, marker="^", facecolors="none",
                       edgecolors="k", linewidths=0.8, label="recovery")
        for d in sorted({int(v) for v in dof[finite]}):
            if d in _CHI2_95:
                ax.axhline(_CHI2_95[d] / d, color="C3", linestyle="--", linewidth=0.9,
                           label=f"χ²({d}) 95 % bound / dof")
        ax.axhline(1.0, color="0.4", linewidth=0.6)
        if np.any(accepted):
            ax.plot(sel["t_s"][accepted], _running_mean(nis[accepted], _RUNNING_WINDOW), color="k", linewidth=1.0,
                    label=f"running mean ({_RUNNING_WINDOW} accepted)")
        _event_lines(ax, result.events)
        ax.set_yscale("log")
        top = float(np.max(shown[finite])) if np.any(finite) else 10.0
        ax.set_ylim(max(_NIS_FLOOR, float(np.min(shown[finite])) if np.any(finite) else 1e-3) * 0.5,
                    max(top, 10.0) * 2.0)
        ax.set_ylabel(f"{Sensor(sensor).name.lower().replace('_', ' ')}\nNIS/dof", fontsize=8)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.005, 1.0), borderaxespad=0.0)
    axes[-1, 0].set_xlabel("t [s]")
    _suptitle(fig, title, "normalized innovation squared per dof")
    fig.tight_layout()
    return fig


def _has_wind(result: AttitudeResult) -> bool:
    wind = result.wind
    return wind is not None and bool(np.any(np.isfinite(np.asarray(wind.speed, dtype=float))))


def wind_figure(result: AttitudeResult, *, title: str = "") -> Figure:
    """Wind speed, "from" direction and pitot scale ``k``, each with ±1σ, and the ``ready`` period shaded.

    Parameters
    ----------
    result : AttitudeResult
        Its ``wind`` track must not be None.
    title : str
        Prefix of the figure title.

    Returns
    -------
    Figure
    """
    wind = result.wind
    if wind is None:
        raise ValueError("wind_figure: the result has no wind track")
    t = np.asarray(result.t, dtype=float)
    sigma = np.asarray(wind.sigma, dtype=float).reshape(t.size, 3)
    ready = np.asarray(wind.ready).reshape(-1) > 0.5
    direction = np.asarray(wind.direction_from, dtype=float) * RAD_TO_DEG
    series = (
        (np.asarray(wind.speed, dtype=float), sigma[:, 0], "wind speed V_W [m/s]", None),
        (direction, sigma[:, 1] * RAD_TO_DEG, 'direction "from" [deg]', 360.0),
        (np.asarray(wind.scale, dtype=float), sigma[:, 2], "pitot scale k (TAS = k·IAS)", None),
    )
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    ready_spans = [(t0, t1) for value, t0, t1 in _spans(t, ready.astype(int)) if value == 1]
    for row, (ax, (value, sd, label, period)) in enumerate(zip(axes, series, strict=True)):
        for i, (t0, t1) in enumerate(ready_spans):
            ax.axvspan(t0, t1, color="#a5d6a7", alpha=0.35, linewidth=0, label="ready" if i == 0 else None)
        if period is None:
            ax.fill_between(t, value - sd, value + sd, color="C0", alpha=0.25, linewidth=0, label="±1σ")
            ax.plot(t, value, color="C0", linewidth=1.1, label="estimate")
        else:
            # a band would cross the 0/360° seam: draw its edges as wrapped dashed lines instead
            ax.plot(*_break_wraps(t, np.mod(value - sd, period), period), color="C0", linewidth=0.6,
                    linestyle="--", alpha=0.7, label="±1σ")
            ax.plot(*_break_wraps(t, np.mod(value + sd, period), period), color="C0", linewidth=0.6,
                    linestyle="--", alpha=0.7)
            ax.plot(*_break_wraps(t, value, period), color="C0", linewidth=1.1, label="estimate")
            ax.set_ylim(0.0, period)
            ax.set_yticks(np.arange(0.0, period + 1.0, 90.0))
        _event_lines(ax, result.events)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
        if row == 0:
            ax.legend(fontsize=7, loc="upper left", ncol=3)
    axes[-1].set_xlabel("t [s]")
    state = "ready" if np.any(ready) else "not converged"
    _suptitle(fig, title, f"wind and airspeed scale ({state})")
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------------------- writer


def write_estimate_figures(out: Path, result: AttitudeResult, reference_euler: np.ndarray | None,
                           compared: Compared | None = None, *, title: str = "") -> list[Path]:
    """Write the PNG figures of ``uavtrack estimate`` into ``out`` and return their paths.

    Parameters
    ----------
    out : Path
        Folder for the files (created when missing).
    result : AttitudeResult
        Our estimator run.
    reference_euler : (N, 3) ndarray or None
        Reference ZYX Euler angles in rad on ``result.t``, NaN where no valid reference.
    compared : mapping, optional
        Other estimators: name -> ``(t (M,), euler (M, 3))`` in s and rad; may be empty.
    title : str
        Prefix of every figure title (``result.label`` when empty).

    Returns
    -------
    list of Path
        ``attitude.png``, ``errors.png``, ``modes.png``, ``nis.png`` and, when the result has a wind track with
        finite values, ``wind.png``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    title = title or result.label
    written = [
        *save(attitude_figure(result, reference_euler, compared, title=title), out / "attitude.png"),
        *save(error_figure(result, reference_euler, compared, title=title), out / "errors.png"),
        *save(mode_figure(result, title=title), out / "modes.png"),
        *save(nis_figure(result, title=title), out / "nis.png"),
    ]
    if _has_wind(result):
        written += save(wind_figure(result, title=title), out / "wind.png")
    return written
