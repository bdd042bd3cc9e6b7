"""Closed-loop simulation: scenarios, plant batches, the engine and its results."""

from .batch import PlantBatch
from .engine import DIVERGENCE_BOUND, simulate
from .result import SimulationResult
from .scenario import Scenario, roll_doublet

__all__ = ["DIVERGENCE_BOUND", "PlantBatch", "Scenario", "SimulationResult", "roll_doublet", "simulate"]
