"""Second-order surface actuators with position limits (docs/theory/ultrastick-model.md, actuator).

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
"""Natural frequency of every surface actuator, ``2 pi 4 Hz`` rad/s (docs/theory/ultrastick-model.md)."""
ACTUATOR_DAMPING = 0.7
"""Damping ratio of every surface actuator (docs/theory/ultrastick-model.md)."""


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
        Actuator dynamics (docs/theory/ultrastick-model.md, actuator).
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
        self._low = -self._limits
        self._state = np.zeros((len(self.limits), 2))
        self._next = np.zeros((len(self.limits), 2))
        self._command = np.zeros(len(self.limits))
        # the held command's part of the next state, command[:, None] * Bd (changes only with the command)
        self._drive = np.zeros((len(self.limits), 2))

    def reset(self, positions: FloatArray) -> None:
        """Hold every surface at rest at ``positions`` [rad] (clipped), commanded there."""
        held = np.clip(np.asarray(positions, dtype=float), -self._limits, self._limits)
        self._state[:, 0] = held
        self._state[:, 1] = 0.0
        self._command[:] = held
        self._drive = self._command[:, None] * self._Bd

    def set_command(self, command: FloatArray) -> None:
        """Set the (held) commands [rad]; they are clipped to the limits."""
        np.minimum(np.maximum(command, self._low), self._limits, out=self._command)
        self._drive = np.multiply.outer(self._command, self._Bd)  # command[:, None] * Bd

    def advance(self) -> None:
        """Advance the actuator states by one step ``dt`` under the held command.

        ``state A_d^T + command B_d``, into a second buffer that then becomes the state (no arrays are
        allocated at the integration rate; the arithmetic is that of the plain expression).
        """
        np.matmul(self._state, self._Ad_T, out=self._next)
        np.add(self._next, self._drive, out=self._next)
        self._state, self._next = self._next, self._state

    @property
    def positions(self) -> FloatArray:
        """Actual surface positions [rad], inside the limits."""
        return np.minimum(np.maximum(self._state[:, 0], self._low), self._limits)

    @property
    def command(self) -> FloatArray:
        """The held (clipped) commands [rad]."""
        return self._command.copy()
