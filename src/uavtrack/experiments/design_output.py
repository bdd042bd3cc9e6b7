"""What ``uavtrack design`` and ``uavtrack compare`` write about a design (docs/architecture.md, the commands).

:func:`design_json` is the ``--json`` object (and ``DIR/<controller>.json``) of ``uavtrack design``:
the design model of the configuration followed by the design result's own ``to_json()``.
:func:`design_notes` are the one-line design summaries of ``comparison.md`` and of the
``design`` command's printout.
"""

from __future__ import annotations

from typing import Any

from ..design.json_values import matrix_json
from ..design.result import DesignResult
from .config import ControllerConfig

__all__ = ["complex_text", "design_json", "design_notes", "diagnostic_lines"]


def design_json(config: ControllerConfig, design: DesignResult) -> dict[str, Any]:
    """The ``--json`` object of ``uavtrack design``: the design model, then the design's ``to_json()``.

    Parameters
    ----------
    config : ControllerConfig
        The configuration that was designed (its :meth:`~ControllerConfig.model` is the design model).
    design : DesignResult
        ``config.design()`` (every design result offers ``to_json()``,
        :class:`~uavtrack.design.result.DesignResult`).

    Returns
    -------
    dict
        ``dt``, ``A``, ``B``, ``C_r`` (nested lists) and the design's mapping; plain JSON types only.

    Examples
    --------
    >>> import json
    >>> from uavtrack.experiments.registry import CONFIGS
    >>> config = CONFIGS["pid"]()
    >>> data = design_json(config, config.design())
    >>> list(data)[:4], data["closed_loop_eigenvalues"]
    (['dt', 'A', 'B', 'C_r'], [])
    >>> json.loads(json.dumps(data)) == data
    True
    """
    model = config.model()
    payload: dict[str, Any] = {"dt": model.dt, "A": matrix_json(model.A), "B": matrix_json(model.B),
                               "C_r": matrix_json(model.C)}
    payload.update(design.to_json())
    return payload


def diagnostic_lines(design: DesignResult) -> list[str]:
    """The diagnostics line ``uavtrack design`` prints: the design's notes, then its named residuals.

    Parameters
    ----------
    design : DesignResult
        A design result; its optional ``diagnostic_notes`` (the minimax tracker's gammas) come first.

    Returns
    -------
    list of str
        One line, ``"<notes>; <name> residual <value>"``, or none for a design without residuals.

    Examples
    --------
    >>> from uavtrack.experiments.registry import CONFIGS
    >>> diagnostic_lines(CONFIGS["lq-tracker"]().design())[0].startswith("DARE residual ")
    True
    >>> diagnostic_lines(CONFIGS["pid"]().design())
    []
    """
    residuals = design.residuals
    if not residuals:
        return []
    parts = [*getattr(design, "diagnostic_notes", ()), *(f"{name} residual {value:.2e}"
                                                         for name, value in residuals.items())]
    return ["; ".join(parts)]


def design_notes(configs: dict[str, ControllerConfig]) -> list[str]:
    """One Markdown list item per design: its settings and its four slowest closed-loop poles.

    Parameters
    ----------
    configs : dict of str to ControllerConfig
        Controller id to configuration; a design whose optional dependency is missing is left out.

    Returns
    -------
    list of str
        ``"- <id>: <summary>[; slowest closed-loop poles on the design model: ...]"``.

    Examples
    --------
    >>> from uavtrack.experiments.registry import CONFIGS
    >>> design_notes({"pid": CONFIGS["pid"]()})[0].startswith("- pid: ")
    True
    """
    notes = []
    for name, config in configs.items():
        try:
            design = config.design()
        except ImportError:
            continue
        eigenvalues = design.closed_loop_eigenvalues
        if len(eigenvalues) == 0:  # output feedback (the PID): no loop on the design model
            notes.append(f"- {name}: {config.summary()}")
            continue
        poles = ", ".join(complex_text(z) for z in sorted(eigenvalues, key=abs, reverse=True)[:4])
        notes.append(f"- {name}: {config.summary()}; slowest closed-loop poles on the design model: {poles}")
    return notes


def complex_text(z: complex) -> str:
    """A pole with four decimals, ``0.9000`` or ``0.9000+0.1000j``.

    Examples
    --------
    >>> complex_text(0.9 + 0j), complex_text(0.9 - 0.1j)
    ('0.9000', '0.9000-0.1000j')
    """
    return f"{z.real:.4f}" if abs(z.imag) < 1e-12 else f"{z.real:.4f}{z.imag:+.4f}j"
