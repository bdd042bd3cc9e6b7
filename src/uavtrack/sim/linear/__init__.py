"""The linear closed-loop engine: scenarios, plant batches, :func:`simulate` and its results.

- :mod:`.scenario`: :class:`Scenario` (reference and disturbance sequences) and :func:`roll_doublet`;
- :mod:`.batch`: :class:`PlantBatch`, several sampled truth plants stacked on a leading axis;
- :mod:`.engine`: :func:`simulate`, the discrete closed loop of a controller and a plant (or a batch);
- :mod:`.result`: :class:`SimulationResult`, every signal of a run as an array.

The robustness engine (:mod:`uavtrack.sim.robust`) and the fixed-wing doublet
(:mod:`uavtrack.sim.fixed_wing`) reuse the scenario, batch and result types.

Examples
--------
>>> from uavtrack.sim.linear import roll_doublet
>>> roll_doublet().reference_names
('phi', 'r_bar')
"""

from .batch import PlantBatch
from .engine import DIVERGENCE_BOUND, simulate
from .result import SimulationResult
from .scenario import Scenario, roll_doublet

__all__ = ["DIVERGENCE_BOUND", "PlantBatch", "Scenario", "SimulationResult", "roll_doublet", "simulate"]
