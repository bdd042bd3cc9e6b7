"""Quadrotor experiments (docs/theory/quadrotor-experiments.md, scenarios and outputs): registry, configuration,
runner, outputs."""

from ...sim.quadrotor.loop import Run
from .config import SCENARIOS, QuadrotorConfig
from .scenarios import REGISTRY, ScenarioResult, Table, run_scenario

__all__ = ["REGISTRY", "SCENARIOS", "QuadrotorConfig", "Run", "ScenarioResult", "Table", "run_scenario"]
