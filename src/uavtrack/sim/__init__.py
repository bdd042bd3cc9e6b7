"""Closed-loop simulation, in one sub-package per job.

- :mod:`.linear`: scenarios, plant batches, the linear engine :func:`simulate` and its results;
- :mod:`.robust`: the batched robustness engine, its compiled kernel and the corner truth plants;
- :mod:`.logs`: the kinematic sensor-log generator and the packing of 6-DOF flight logs;
- :mod:`.fixed_wing`: the fixed-wing autopilot and the 6-DOF flight loop;
- :mod:`.quadrotor`: the quadrotor closed loops on the linear and the nonlinear plant.
"""

from .linear import DIVERGENCE_BOUND, PlantBatch, Scenario, SimulationResult, roll_doublet, simulate

__all__ = ["DIVERGENCE_BOUND", "PlantBatch", "Scenario", "SimulationResult", "roll_doublet", "simulate"]
