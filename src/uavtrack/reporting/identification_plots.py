"""Figures of ``uavtrack identify`` (docs/theory/identification.md; matplotlib with the Agg backend).

:func:`write_identification_figures` writes, into one folder:

* ``fit_identification.png``, ``fit_validation.png``: measured and simulated ``p``, ``r``, ``phi`` and
  (4-state) the sideslip ``beta = v / V`` on every window, each window from its own initial state;
* ``residuals.png``: the residuals of the identification windows and their normalised autocorrelation
  (white residuals stay inside the ``+-2 / sqrt(N)`` band; the coloured-residual correction of the
  standard errors exists because real ones do not).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ..conventions import RAD_TO_DEG
from ..estimation.identification.lateral import LateralIdentification, SegmentsFit
from .plots import save

__all__ = ["fit_figure", "residual_figure", "write_identification_figures"]

_LABELS = {"p": "p [deg/s]", "r": "r [deg/s]", "phi": "phi [deg]", "v": "beta [deg]"}


def _scale(result: LateralIdentification, output: str) -> float:
    return RAD_TO_DEG / result.structure.airspeed if output == "v" else RAD_TO_DEG


def _joined(times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Windows (W, L) joined with a NaN between them, so that lines break at window starts."""
    W = times.shape[0]
    t = np.concatenate([times, np.full((W, 1), np.nan)], axis=1).ravel()
    v = np.concatenate([values, np.full((W, 1), np.nan)], axis=1).ravel()
    return t, v


def fit_figure(result: LateralIdentification, part: SegmentsFit, title: str) -> Figure:
    """Measured (black) and simulated (colour) outputs of the windows of ``part``."""
    outputs = result.outputs
    fig, axes = plt.subplots(len(outputs), 1, figsize=(11, 2.2 * len(outputs)), sharex=True, squeeze=False)
    for j, output in enumerate(outputs):
        ax = axes[j, 0]
        k = _scale(result, output)
        ax.plot(*_joined(part.times, part.data.y[:, :, j] * k), color="0.2", lw=0.8, label="measured")
        ax.plot(*_joined(part.times, part.fit.simulated[:, :, j] * k), color="tab:red", lw=0.9, label="model")
        ax.set_ylabel(_LABELS[output])
        ax.text(0.01, 0.92, f"fit {part.fit_percent[j]:.1f} %", transform=ax.transAxes, va="top", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def residual_figure(result: LateralIdentification) -> Figure:
    """Residuals of the identification windows and their normalised autocorrelation."""
    part = result.identification
    outputs = result.outputs
    fig, axes = plt.subplots(len(outputs), 2, figsize=(11, 2.2 * len(outputs)), squeeze=False,
                             gridspec_kw={"width_ratios": [3, 1]})
    length = part.data.length
    lags = np.arange(min(length, int(round(2.0 / max(np.nanmedian(np.diff(part.times[0])), 1e-9)))))
    for j, output in enumerate(outputs):
        e = part.fit.residual[:, :, j] * _scale(result, output)
        axes[j, 0].plot(*_joined(part.times, e), color="tab:blue", lw=0.6)
        axes[j, 0].set_ylabel(_LABELS[output].replace("[", "residual ["))
        axes[j, 0].grid(alpha=0.3)
        centred = e - e.mean()
        power = float(np.sum(centred * centred))
        rho = [float(np.sum(centred[:, : length - lag] * centred[:, lag:])) / power for lag in lags]
        dt = float(np.nanmedian(np.diff(part.times[0])))
        axes[j, 1].plot(lags * dt, rho, color="tab:blue", lw=0.9)
        band = 2.0 / np.sqrt(e.size)
        axes[j, 1].axhspan(-band, band, color="0.8", alpha=0.6, lw=0)
        axes[j, 1].set_ylim(-0.5, 1.0)
        axes[j, 1].grid(alpha=0.3)
    axes[0, 0].set_title("residuals, identification windows")
    axes[0, 1].set_title("autocorrelation")
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("lag [s]")
    fig.tight_layout()
    return fig


def write_identification_figures(result: LateralIdentification, out: Path) -> list[Path]:
    """Write the figures of an identification into ``out``; returns the paths."""
    paths = save(fit_figure(result, result.identification, "identification windows"), out / "fit_identification.png")
    if result.validation is not None:
        paths += save(fit_figure(result, result.validation, "validation windows (model held)"),
                      out / "fit_validation.png")
    paths += save(residual_figure(result), out / "residuals.png")
    return paths
