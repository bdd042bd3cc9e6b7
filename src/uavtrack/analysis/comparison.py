"""Result objects of a controller comparison (rows of thesis Tables 2.1 / 3.1)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..sim.linear.result import SimulationResult
from .metrics import RollDoubletMetrics


@dataclass(frozen=True)
class ComparisonRun:
    """One controller on one plant and disturbance setting."""

    controller: str
    plant: str
    disturbed: bool
    state_dim: int
    metrics: RollDoubletMetrics | None
    """``None`` when the run diverged (see ``result.reason``)."""
    result: SimulationResult
    state_description: str = ""
    """What the controller's states are (thesis Table 2.2)."""


@dataclass(frozen=True)
class Comparison:
    """All runs of a comparison plus the controllers that could not be designed and why."""

    runs: tuple[ComparisonRun, ...]
    unavailable: tuple[tuple[str, str], ...]
    config: dict[str, object] = field(default_factory=dict)

    def run(self, controller: str, plant: str, disturbed: bool = False) -> ComparisonRun:
        """The run of ``controller`` on ``plant`` (KeyError when absent)."""
        for candidate in self.runs:
            if (candidate.controller, candidate.plant, candidate.disturbed) == (controller, plant, disturbed):
                return candidate
        raise KeyError(f"no run of {controller} on {plant} (disturbed={disturbed})")
