"""Quadrotor experiments (docs/theory/quadrotor-experiments.md, scenarios and outputs): registry, configuration,
runner, outputs."""

from .config import SCENARIOS, QuadrotorConfig
from .scenarios import REGISTRY, ScenarioResult, Table, run_scenario
from .simulate import Run

__all__ = ["REGISTRY", "SCENARIOS", "QuadrotorConfig", "Run", "ScenarioResult", "Table", "run_scenario"]
