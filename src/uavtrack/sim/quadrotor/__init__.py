"""Closed loops of the quadrotor on its linear and nonlinear plant (docs/theory/quadrotor-experiments.md).

- :mod:`.loop`: :func:`~.loop.closed_loop` (one run, with optional sensors, Kalman filter and rotor clipping),
  :func:`~.loop.monte_carlo_linear` (batched linear-plant Monte Carlo) and the :class:`~.loop.Run` they return.

The scenarios that use them are in :mod:`uavtrack.experiments.quadrotor`.
"""

from .loop import OUTPUTS_KF, Law, PlantName, Run, closed_loop, full_reference, monte_carlo_linear

__all__ = ["OUTPUTS_KF", "Law", "PlantName", "Run", "closed_loop", "full_reference", "monte_carlo_linear"]
