"""Run quadrotor scenarios and write their folders (the only file-owning step of the quadrotor track)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

from .config import SCENARIOS, QuadrotorConfig
from .outputs import write_scenario
from .scenarios import ScenarioResult, run_scenario


def resolve_scenarios(name: str) -> tuple[str, ...]:
    """The scenario ids selected by ``name`` (a scenario id or ``all``)."""
    return SCENARIOS if name == "all" else (name,)


def run_and_write(
    names: Sequence[str],
    base: QuadrotorConfig,
    out: Path,
    progress: Callable[[str], None] | None = None,
) -> list[tuple[ScenarioResult, list[Path]]]:
    """Run each scenario of ``names`` with the options of ``base`` and write ``out/<scenario>/``.

    Parameters
    ----------
    names : sequence of str
        Scenario ids.
    base : QuadrotorConfig
        Options shared by the scenarios (its ``scenario`` field is replaced).
    out : Path
        Parent output folder.
    progress : callable, optional
        Called with each scenario id after it is written.

    Returns
    -------
    list of (ScenarioResult, list of Path)
    """
    results = []
    for name in names:
        result = run_scenario(replace(base, scenario=name))
        results.append((result, write_scenario(result, out / name)))
        if progress is not None:
            progress(name)
    return results
