"""Figures and ``comparison.md`` of a robustness campaign (thesis Figs. 5.2-5.5).

See docs/theory/robustness-campaign.md (outputs).

Figures are written atomically (:func:`uavtrack.reporting.plots.save`): a failed write leaves no file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..analysis.robustness.comparison import thesis_comparison
from ..errors import OutputPathError
from .plots import save

__all__ = [
    "comparison_markdown",
    "model_comparison_markdown",
    "write_envelope_figure",
    "write_model_campaign_figures",
    "write_model_runs_figure",
    "write_replay_figure",
    "write_robustness_figures",
]


def _save(fig: Any, path: Path) -> Path:
    """Write a figure as a cropped PNG atomically (a failed write leaves no file), creating its folder; its path.

    Raises
    ------
    OutputPathError
        The folder cannot be created (a file in the way) or the write failed (disk full...).
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        plt.close(fig)
        raise OutputPathError(f"{path.parent}: cannot create the figure folder ({exc.strerror or exc})") from exc
    (written,) = save(fig, path, tight=True)
    return written


def _array(summary: dict[str, Any], key: str) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in summary[key]], dtype=float)


def comparison_markdown(summary: dict[str, Any]) -> str:
    """``comparison.md``: our campaign next to the thesis' numbers, and the per-level table."""
    lines = [
        f"# Robustness campaign: {summary['controller']}",
        "",
        "Our model is rebuilt from public UMN data and our gains are our own designs, so these numbers may",
        "legitimately differ from the thesis; the table shows the differences, it does not force agreement.",
        "",
    ]
    if summary.get("limited"):
        first = summary["corners_per_level"]
        lines += [f"Only the first {first} corners of each level (in corner-id order) were run.", ""]
    lines += ["| metric | thesis | ours |", "|---|---|---|"]
    lines += [f"| {row.metric} | {row.thesis} | {row.ours} |" for row in thesis_comparison(summary)]
    header = ("level %", "T_e s", "n_valid", "n_unstable", "PI", "PI upper 95 %", "P_sat", "P_NS", "Ts1 max s",
              "Ts2 max s", "Gr11 min", "Gr11 max")
    lines += ["", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]

    for i, level in enumerate(summary["levels_pct"]):
        keys = ("T_e_s", "n_valid", "n_unstable", "PI", "PI_upper", "P_sat", "P_NS", "Ts1_max_s", "Ts2_max_s",
                "Gr11_min", "Gr11_max")
        lines.append(f"| {level:g} | " + " | ".join(_cell(summary[key][i]) for key in keys) + " |")
    return "\n".join(lines) + "\n"


def write_robustness_figures(out: Path, summary: dict[str, Any]) -> list[Path]:
    """``probabilities.png`` (PI and P_sat with 95 % bands), ``settling.png`` and ``gains.png``."""
    levels = np.asarray(summary["levels_pct"], dtype=float)
    written = []
    fig, ax = plt.subplots(figsize=(7, 4))
    for key, label, color in (("PI", "PI (instability)", "C3"), ("P_sat", "P_sat (saturation)", "C0")):
        value = _array(summary, key)
        ax.plot(levels, value, "o-", color=color, label=label)
        lower, upper = _array(summary, f"{key}_lower"), _array(summary, f"{key}_upper")
        ax.fill_between(levels, lower, upper, color=color, alpha=0.2)
    ax.set_xlabel("uncertainty level L [%] (Np at 2L)")
    ax.set_ylabel("probability")
    ax.set_title(f"{summary['controller']}: probabilities with 95 % Clopper-Pearson bands")
    ax.grid(alpha=0.3)
    ax.legend()
    written.append(_save(fig, out / "probabilities.png"))

    fig, ax = plt.subplots(figsize=(7, 4))
    for key, label in (("Ts1_max_s", "max Ts1 (0 → +20°)"), ("Ts2_max_s", "max Ts2 (+20 → −20°)")):
        ax.plot(levels, _array(summary, key), "o-", label=label)
    ax.set_xlabel("uncertainty level L [%]")
    ax.set_ylabel("settling time [s] (settled corners)")
    ax.grid(alpha=0.3)
    ax.legend()
    written.append(_save(fig, out / "settling.png"))

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.fill_between(levels, _array(summary, "Gr11_min"), _array(summary, "Gr11_max"), alpha=0.3, label="Gr(1,1) range")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("uncertainty level L [%]")
    ax.set_ylabel("steady roll per unit roll reference")
    ax.grid(alpha=0.3)
    ax.legend()
    written.append(_save(fig, out / "gains.png"))
    return written


def write_replay_figure(path: Path, replay: dict[str, Any]) -> Path:
    """One corner's roll, rates and commands against the reference (``uavtrack robustness replay``)."""
    t, traces = replay["t"], replay["traces"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(t, np.degrees(traces["phi"]), label="φ")
    axes[0].plot(t, np.degrees(replay["reference"][:, 0]), "k--", lw=0.8, label="φ_ref")
    axes[0].set_ylabel("roll [deg]")
    axes[1].plot(t, np.degrees(traces["p"]), label="p")
    axes[1].plot(t, np.degrees(traces["r"]), label="r")
    axes[1].set_ylabel("rate [deg/s]")
    axes[2].plot(t, np.degrees(traces["delta_a"]), label="δa")
    axes[2].plot(t, np.degrees(traces["delta_r"]), label="δr")
    axes[2].set_ylabel("command [deg]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    ts = ", ".join(f"{v:.2f}" for v in replay["settling_s"])
    fig.suptitle(f"level {replay['level_pct']:g} %, corner {replay['corner']}: Ts = {ts} s, "
                 f"saturated {replay['saturated']}, diverged {replay['diverged']}")
    return _save(fig, path)


_ENVELOPE_LABELS = (("φ [deg]", 0), ("r [deg/s]", 1), ("p [deg/s]", 2), ("δa [deg]", 3), ("δr [deg]", 4))


def write_envelope_figure(path: Path, t: np.ndarray, envelopes: dict[float, tuple[np.ndarray, np.ndarray]],
                          level: float) -> Path | None:
    """Per-sample min / max over the corners of one level with the nominal response (level 0).

    Returns None when the campaign has no such level.
    """
    if level not in envelopes:
        return None
    low, high = envelopes[level]
    nominal = envelopes.get(0.0)
    fig, axes = plt.subplots(len(_ENVELOPE_LABELS), 1, figsize=(8, 9), sharex=True)
    for ax, (label, j) in zip(axes, _ENVELOPE_LABELS, strict=True):
        ax.fill_between(t, np.degrees(low[:, j]), np.degrees(high[:, j]), alpha=0.3, label=f"{level:g} % envelope")
        if nominal is not None:
            ax.plot(t, np.degrees(nominal[0][:, j]), "k", lw=0.8, label="nominal")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"every simulated corner of the {level:g} % level lies inside the band")
    return _save(fig, path)


def write_model_runs_figure(path: Path, runs: dict[str, Any]) -> Path:
    """Roll responses of the MOD1 / NOMINAL / MOD2 / MOD3 sets run one by one (thesis Figs. 5.3 and 5.5)."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for k, label in enumerate(runs["labels"]):
        name = f"{label} (synthetic corner)" if label == "MOD3" else label
        ts = ", ".join(f"{v:.2f}" for v in runs["settling"][k])
        ax.plot(runs["t"], np.degrees(runs["phi"][k]), label=f"{name}: Ts {ts} s")
    ax.plot(runs["t"], np.degrees(runs["reference"][:, 0]), "k--", lw=0.8, label="φ_ref")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("roll [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _cell(value: Any, digits: int = 4) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


MODEL_TABLE = (("group", "group"), ("level %", "levels_pct"), ("T_e s", "T_e_s"), ("n_valid", "n_valid"),
               ("n_unstable", "n_unstable"), ("PI", "PI"), ("PI upper 95 %", "PI_upper"), ("P_sat", "P_sat"),
               ("P_sat upper 95 %", "P_sat_upper"), ("P_NS", "P_NS"), ("Ts1 max s", "Ts1_max_s"),
               ("Ts2 max s", "Ts2_max_s"), ("Gr11 min", "Gr11_min"), ("Gr11 max", "Gr11_max"))
"""Columns of the per-group table of a model campaign: heading and summary key."""


def model_comparison_markdown(summary: dict[str, Any]) -> str:
    """``comparison.md`` of a model campaign (``--uncertainty model``): the model, the rules, the per-group table."""
    model = summary["model"]
    errors = ", ".join(f"{name} {value:.4g}" for name, value in summary["standard_errors"].items())
    lines = [
        f"# Robustness campaign on an identified model: {summary['controller']}",
        "",
        f"Model {model['name']} ({model['source']}, sha256 {model['sha256']}). The derivatives "
        f"{', '.join(summary['varied'])} are drawn from the identified covariance (standard errors {errors}; "
        f"rank {summary['covariance_rank']}); the others stay at their estimates.",
        "",
        "Groups: " + "; ".join(f"{key}: {label}" for key, label in summary["group_labels"].items())
        + f"; {summary['samples']} derivative samples (or ellipsoid points) per group, each flown with "
        f"{summary['runs_per_sample']} corners of the non-identified parameters.",
        "",
        f"Note: {summary['non_identified']}.",
        "",
    ]
    if summary.get("limited"):
        lines += [f"Only the first {summary['corners_per_level']} runs of each group (in run-id order) were run.", ""]
    lines += ["| " + " | ".join(heading for heading, _ in MODEL_TABLE) + " |", "|" + "---|" * len(MODEL_TABLE)]
    for i in range(len(summary["group"])):
        cells = [_cell(summary[key][i]) if key != "levels_pct" else f"{summary[key][i]:g}" for _, key in MODEL_TABLE]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_model_campaign_figures(out: Path, summary: dict[str, Any], t: np.ndarray,
                                 envelopes: dict[str, tuple[np.ndarray, np.ndarray]]) -> list[Path]:
    """``probabilities.png`` (PI and P_sat per group with 95 % bands) and ``envelopes_L<level>.png`` (per group).

    ``envelopes`` maps ``"<group>_L<level>"`` to the per-sample min / max ``(K, 5)`` of the group's runs.
    """
    written = []
    labels = [f"{g}\n{level:g} %" for g, level in zip(summary["group"], summary["levels_pct"], strict=True)]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(labels)), 4))
    for offset, (key, label, color) in zip((-0.1, 0.1), (("PI", "PI (instability)", "C3"),
                                                         ("P_sat", "P_sat (saturation)", "C0")), strict=True):
        value = _array(summary, key)
        lower, upper = _array(summary, f"{key}_lower"), _array(summary, f"{key}_upper")
        ax.errorbar(x + offset, value, yerr=[value - lower, upper - value], fmt="o", color=color, capsize=3,
                    label=label)
    ax.set_xticks(x, labels)
    ax.set_ylabel("probability")
    ax.set_title(f"{summary['controller']} on {summary['model']['name']}: 95 % Clopper-Pearson bands")
    ax.grid(alpha=0.3)
    ax.legend()
    written.append(_save(fig, out / "probabilities.png"))
    for level in dict.fromkeys(summary["levels_pct"]):
        groups = [g for g, lv in zip(summary["group"], summary["levels_pct"], strict=True) if lv == level]
        fig, axes = plt.subplots(len(_ENVELOPE_LABELS), 1, figsize=(8, 9), sharex=True)
        for ax, (label, j) in zip(axes, _ENVELOPE_LABELS, strict=True):
            for k, group in enumerate(reversed(groups)):
                low, high = envelopes[f"{group}_L{level:g}"]
                ax.fill_between(t, np.degrees(low[:, j]), np.degrees(high[:, j]), alpha=0.25, color=f"C{k}",
                                label=group)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("t [s]")
        fig.suptitle(f"envelopes per group at level {level:g} % (non-identified parameters)")
        written.append(_save(fig, out / f"envelopes_L{level:g}.png"))
    return written
