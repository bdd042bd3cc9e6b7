"""Figures of the quadrotor experiments (docs/theory/quadrotor-experiments.md; matplotlib, Agg backend).

``states.png`` (position, Euler angles, velocity and Euler rates, references dashed),
``tracking_error.png`` (position and velocity errors, plus the wrapped yaw error) and ``inputs.png``
(``dT``, the torques, and the rotor speeds with the ``omega_max`` line when clipping is on). The
functions take duck-typed runs (``label``, ``plant``, ``t``, ``x``, ``du``, ``omega``, ``reference``,
``outputs``, ``clipping``) and return figures; :func:`uavtrack.reporting.plots.save` with ``formats=FORMATS``
writes them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ..analysis.quadrotor_metrics import tracking_error
from .plots import save as save_figure

_GROUPS = (("position [m]", (0, 1, 2), ("x", "y", "z")),
           ("Euler angles [rad]", (3, 4, 5), ("phi", "theta", "psi")),
           ("velocity [m/s]", (6, 7, 8), ("x'", "y'", "z'")),
           ("Euler rates [rad/s]", (9, 10, 11), ("phi'", "theta'", "psi'")))
_STYLES = ("-", "--", ":", "-.")


def _name(run: Any) -> str:
    return f"{run.label} ({run.plant})"


def states_figure(runs: Sequence[Any], title: str) -> Figure:
    """Four panels of states; references dashed in black."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (label, idx, names) in zip(axes.flat, _GROUPS, strict=True):
        for r, run in enumerate(runs):
            for j, (i, name) in enumerate(zip(idx, names, strict=True)):
                ax.plot(run.t, run.x[:, i], color=colors[j % len(colors)], linestyle=_STYLES[r % len(_STYLES)],
                        linewidth=1.2, label=f"{name}: {_name(run)}" if len(runs) > 1 else name)
                if r == 0 and np.any(np.isfinite(run.reference[:, i])):
                    ax.plot(run.t, run.reference[:, i], color="k", linestyle="--", linewidth=0.8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6, ncol=1 + (len(runs) > 2))
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def error_figure(runs: Sequence[Any], title: str) -> Figure:
    """Position and velocity errors, and the wrapped yaw error ``psi - psi_r`` (``psi_r = 0`` if untracked)."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for r, run in enumerate(runs):
        ref = np.where(np.isfinite(run.reference), run.reference, 0.0)
        e = tracking_error(run.x, ref, tuple(range(12)))
        for ax, (idx, names) in zip(axes[:2], (((0, 1, 2), ("x", "y", "z")), ((6, 7, 8), ("x'", "y'", "z'"))),
                                    strict=True):
            for i, name in zip(idx, names, strict=True):
                ax.plot(run.t, e[:, i], linestyle=_STYLES[r % len(_STYLES)], linewidth=1.1,
                        label=f"{name}: {_name(run)}")
        axes[2].plot(run.t, e[:, 5], linestyle=_STYLES[r % len(_STYLES)], label=_name(run))
    for ax, label in zip(axes, ("position error [m]", "velocity error [m/s]", "yaw error [rad]"), strict=True):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def inputs_figure(runs: Sequence[Any], title: str, omega_max: float | None = None) -> Figure:
    """``dT``, the three torques and, when any run clips its rotors, the rotor speeds with ``omega_max``."""
    rotors = any(getattr(run, "clipping", False) for run in runs)
    fig, axes = plt.subplots(3 if rotors else 2, 1, figsize=(10, 8 if rotors else 6), sharex=True)
    for r, run in enumerate(runs):
        t = run.t[: run.du.shape[0]]
        style = _STYLES[r % len(_STYLES)]
        axes[0].step(t, run.du[:, 0], where="post", linestyle=style, label=_name(run))
        for j, name in enumerate(("tau_phi", "tau_theta", "tau_psi"), start=1):
            axes[1].step(t, run.du[:, j], where="post", linestyle=style, label=f"{name}: {_name(run)}")
        if rotors:
            for i in range(4):
                axes[2].step(t, run.omega[:, i], where="post", linestyle=style, label=f"omega_{i + 1}: {_name(run)}")
    if rotors and omega_max is not None:
        axes[2].axhline(omega_max, color="k", linestyle="--", linewidth=0.8, label="omega_max")
        axes[2].set_ylabel("rotor speed [rad/s]")
    axes[0].set_ylabel("dT [N]")
    axes[1].set_ylabel("torque [N m]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


FORMATS = ("png", "pdf")
"""File types of every quadrotor figure (``states.png`` and ``states.pdf``...)."""


def save(fig: Figure, path: Path) -> list[Path]:
    """Kept for old callers: :func:`uavtrack.reporting.plots.save` with ``formats=FORMATS`` (PNG, then PDF)."""
    return save_figure(fig, path, formats=FORMATS)
