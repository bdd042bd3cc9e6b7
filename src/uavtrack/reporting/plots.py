"""Figures (the only package that imports matplotlib; the Agg backend, files written by callers)."""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from .._files import atomic_path
from ..analysis.comparison import ComparisonRun
from ..analysis.metrics import washout
from ..conventions import RAD_TO_DEG
from ..sim.linear.result import SimulationResult

SIGNALS = (
    ("phi", "roll angle phi [deg]"),
    ("r_bar", "washed-out yaw rate r_bar [deg/s]"),
    ("p", "roll rate p [deg/s]"),
    ("delta_a", "aileron delta_a [deg]"),
    ("delta_r", "rudder delta_r [deg]"),
)
"""Signals of the comparison figures: (key, axis label)."""


def signal(result: SimulationResult, key: str) -> np.ndarray:
    """A comparison signal in degrees (rates in deg/s) from a single run."""
    dt = float(result.t[1] - result.t[0])
    if key == "r_bar":
        return washout(result.output("r"), dt) * RAD_TO_DEG
    if key == "delta_a":
        return result.u[:, 0] * RAD_TO_DEG
    if key == "delta_r":
        return result.u[:, 1] * RAD_TO_DEG
    return result.output(key) * RAD_TO_DEG


def _label(run: ComparisonRun, by_plant: bool) -> str:
    return run.plant if by_plant else run.controller


def signal_figure(runs: Sequence[ComparisonRun], key: str, *, zoom: tuple[float, float] | None = None) -> Figure:
    """One signal against time for several runs (reference dashed on the roll angle).

    With ``zoom`` a second panel enlarges that time window (the first transient).
    """
    panels = 2 if zoom else 1
    fig, axes = plt.subplots(1, panels, figsize=(10 if zoom else 7, 3.6), squeeze=False)
    by_plant = len({run.plant for run in runs}) > 1
    label = dict(SIGNALS)[key]
    for axis_index, ax in enumerate(axes[0]):
        for run in runs:
            ax.plot(run.result.t, signal(run.result, key), lw=1.2, label=_label(run, by_plant))
        if key == "phi" and runs:
            ax.plot(runs[0].result.t, runs[0].result.ref[:, 0] * RAD_TO_DEG, "k--", lw=0.8, label="reference")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if axis_index == 1 and zoom:
            ax.set_xlim(*zoom)
            ax.set_title("first transient")
    axes[0][0].legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def overview_figure(runs: Sequence[ComparisonRun], title: str = "") -> Figure:
    """All five comparison signals stacked, one line per run."""
    fig, axes = plt.subplots(len(SIGNALS), 1, figsize=(8, 10), sharex=True)
    by_plant = len({run.plant for run in runs}) > 1
    for ax, (key, label) in zip(axes, SIGNALS, strict=True):
        for run in runs:
            ax.plot(run.result.t, signal(run.result, key), lw=1.0, label=_label(run, by_plant))
        if key == "phi" and runs:
            ax.plot(runs[0].result.t, runs[0].result.ref[:, 0] * RAD_TO_DEG, "k--", lw=0.8, label="reference")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=4, loc="lower left")
    axes[-1].set_xlabel("t [s]")
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    return fig


def group_figure(runs: Sequence[ComparisonRun], title: str, zoom: tuple[float, float] = (4.0, 9.0)) -> Figure:
    """Five signals (rows) for several controllers, the whole run and the enlarged first transient.

    ``compare`` draws one per figure group of the controller registry
    (:func:`uavtrack.experiments.registry.plot_groups`)."""
    fig, axes = plt.subplots(len(SIGNALS), 2, figsize=(12, 11), sharex="col",
                             gridspec_kw={"width_ratios": [2.2, 1]})
    for row, (key, label) in enumerate(SIGNALS):
        for column in range(2):
            ax = axes[row, column]
            for run in runs:
                ax.plot(run.result.t, signal(run.result, key), lw=1.0, label=run.controller)
            if key == "phi" and runs:
                ax.plot(runs[0].result.t, runs[0].result.ref[:, 0] * RAD_TO_DEG, "k--", lw=0.8, label="reference")
            ax.grid(True, alpha=0.3)
            if column == 0:
                ax.set_ylabel(label, fontsize=8)
            else:
                ax.set_xlim(*zoom)
    axes[0, 0].legend(fontsize=7, ncol=3, loc="lower left")
    axes[0, 0].set_title(title)
    axes[0, 1].set_title("first transient")
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def plot_simulation(result: SimulationResult, *, title: str = "") -> Figure:
    """Every measured output and command of a single run against time."""
    names = list(result.output_names) + [f"u{i}" for i in range(result.u.shape[-1])]
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 1.8 * len(names)), sharex=True, squeeze=False)
    for i, (ax, name) in enumerate(zip(axes[:, 0], names, strict=True)):
        values = result.y[:, i] if i < len(result.output_names) else result.u[:, i - len(result.output_names)]
        ax.plot(result.t, values, lw=1.0)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    if title:
        axes[0, 0].set_title(title)
    fig.tight_layout()
    return fig


RASTER_DPI = 110
"""Resolution [dots per inch] of the raster figure files (PNG)."""
_VECTOR_FORMATS = frozenset({"pdf", "svg", "eps", "ps"})


def save(fig: Figure, path: object, *, formats: Sequence[str] | None = None, tight: bool = False) -> list[Path]:
    """Write ``fig`` to one file per format, atomically, then close it (the one figure writer).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; it is closed afterwards, also when a write fails.
    path : str or os.PathLike
        The file to write. Without ``formats`` its suffix picks the format (``"a.png"``).
    formats : sequence of str, optional
        File types to write, e.g. ``("png", "pdf")``: one file each, ``path`` with that suffix, in this
        order. ``None`` (default) writes ``path`` alone.
    tight : bool, default False
        Crop every file to the figure's contents (``bbox_inches="tight"``).

    Returns
    -------
    list of Path
        The written files, one per format (a one-element list without ``formats``). A figure that
        fails to render leaves none of them; a failed write raises
        :class:`~uavtrack.errors.OutputPathError`.

    Notes
    -----
    Raster files are written at :data:`RASTER_DPI`; vector files (PDF, SVG, EPS, PS) at Matplotlib's
    default, which matters only for images embedded in them.

    Examples
    --------
    >>> import tempfile
    >>> import matplotlib.pyplot as plt
    >>> from uavtrack.reporting.plots import save
    >>> folder = Path(tempfile.mkdtemp())
    >>> fig, ax = plt.subplots()
    >>> _ = ax.plot([0, 1], [1, 0])
    >>> [p.name for p in save(fig, folder / "line.png", formats=("png", "pdf"))]
    ['line.png', 'line.pdf']
    >>> fig, ax = plt.subplots()
    >>> [p.name for p in save(fig, folder / "crop.png", tight=True)]
    ['crop.png']
    """
    base = Path(str(path))
    targets = [base] if formats is None else [base.with_suffix(f".{name.lower().lstrip('.')}") for name in formats]
    bbox = "tight" if tight else None
    try:
        with contextlib.ExitStack() as stack:
            for target in targets:
                tmp = stack.enter_context(atomic_path(target))
                if target.suffix.lower().lstrip(".") in _VECTOR_FORMATS:
                    fig.savefig(tmp, bbox_inches=bbox)
                else:
                    fig.savefig(tmp, dpi=RASTER_DPI, bbox_inches=bbox)
    finally:
        plt.close(fig)
    return targets
