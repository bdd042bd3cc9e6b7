"""Second-order surface actuators with position limits (fixed-wing-model.md §2).

Each surface follows ``x'' = wn^2 (u - x) - 2 zeta wn x'`` (default 4 Hz, ``zeta = 0.7``), discretized
exactly (zero-order hold of the command) at the simulation step. The command is clipped to the
surface limit before the actuator (saturation, as in every uavtrack simulation) and the output is
clipped again (the mechanical stop; the 2nd-order overshoot of about 5 % stays inside the limits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ..._types import FloatArray

__all__ = ["ACTUATOR_DAMPING", "ACTUATOR_NATURAL_FREQUENCY", "SurfaceActuators"]

ACTUATOR_NATURAL_FREQUENCY = 2.0 * np.pi * 4.0
"""Natural frequency of every surface actuator, ``2 pi 4 Hz`` rad/s (fixed-wing-model.md §2)."""
ACTUATOR_DAMPING = 0.7
"""Damping ratio of every surface actuator (fixed-wing-model.md §2)."""


@dataclass
class SurfaceActuators:
    """Exactly discretized 2nd-order actuators of ``len(limits)`` surfaces (mutable state).

    Parameters
    ----------
    dt : float
        Step [s].
    limits : tuple of float
        Position limits [rad], one per surface.
    natural_frequency, damping : float
        Actuator dynamics (fixed-wing-model.md §2).
    """

    dt: float
    limits: tuple[float, ...]
    natural_frequency: float = ACTUATOR_NATURAL_FREQUENCY
    damping: float = ACTUATOR_DAMPING

    def __post_init__(self) -> None:
        wn, zeta = self.natural_frequency, self.damping
        augmented = np.zeros((3, 3))
        augmented[:2, :2] = [[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]]
        augmented[1, 2] = wn * wn
        discrete = expm(augmented * self.dt)
        self._Ad_T: FloatArray = discrete[:2, :2].T.copy()
        self._Bd: FloatArray = discrete[:2, 2].copy()
        self._limits = np.asarray(self.limits, dtype=float)
        self._state = np.zeros((len(self.limits), 2))
        self._command = np.zeros(len(self.limits))

    def reset(self, positions: FloatArray) -> None:
        """Hold every surface at rest at ``positions`` [rad] (clipped), commanded there."""
        held = np.clip(np.asarray(positions, dtype=float), -self._limits, self._limits)
        self._state[:, 0] = held
        self._state[:, 1] = 0.0
        self._command[:] = held

    def set_command(self, command: FloatArray) -> None:
        """Set the (held) commands [rad]; they are clipped to the limits."""
        self._command[:] = np.clip(command, -self._limits, self._limits)

    def advance(self) -> None:
        """Advance the actuator states by one step ``dt`` under the held command."""
        self._state = self._state @ self._Ad_T + self._command[:, None] * self._Bd

    @property
    def positions(self) -> FloatArray:
        """Actual surface positions [rad], inside the limits."""
        return np.clip(self._state[:, 0], -self._limits, self._limits)

    @property
    def command(self) -> FloatArray:
        """The held (clipped) commands [rad]."""
        return self._command.copy()
