"""The roll channel: a ``design/`` lateral controller in the loop it was designed for.

The lateral controllers of ``fixed-wing-model.md`` measure ``(p, r, phi)``, track
``(phi_ref, r_bar_ref = 0)`` and return ``(delta_a, delta_r)`` commands; they assume (§2) that the
loop saturates their demand to +-25 deg / +-10 deg and that the saturated command reaches the
surfaces 5 samples (0.2 s) later. :class:`LateralChannel` provides exactly that loop around the
nonlinear aircraft, as :func:`uavtrack.sim.simulate` does around the linear truth plants: the
demand is clipped, pushed into a command buffer, and the command of 5 samples ago is the one sent
to the aircraft's actuators.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..._types import FloatArray
from ...design.controller import Controller
from ...errors import InvalidValueError
from ...models.ultrastick import INPUT_DELAY_STEPS, INPUT_LIMITS
from ._scalar import clip

__all__ = ["LateralChannel", "LateralMemory", "LateralOutput"]


@dataclass(frozen=True, eq=False)
class LateralMemory:
    """Controller memory and the command buffer ``(delay, 2)`` of deviations from the trim, oldest first."""

    controller: FloatArray
    buffer: FloatArray


@dataclass(frozen=True, eq=False)
class LateralOutput:
    """One sample of the roll channel.

    Attributes
    ----------
    applied : (2,)
        ``(delta_a, delta_r)`` sent to the actuators now: the trim plus the command of ``delay``
        samples ago [rad].
    command : (2,)
        The controller's saturated command of this sample, a deviation from the trim (what a linear
        run records as ``u``) [rad].
    saturated : (2,) bool
        Where the controller's demand reached the limits.
    """

    applied: FloatArray
    command: FloatArray
    saturated: NDArray[np.bool_]


class LateralChannel:
    """A lateral :class:`~uavtrack.design.controller.Controller` with saturation and command delay.

    Parameters
    ----------
    controller
        Any controller on the protocol with measurement ``(p, r, phi)`` and reference
        ``(phi_ref, r_bar_ref)``.
    limits
        Surface bounds ``(aileron, rudder)`` [rad] (default ``fixed-wing-model.md`` §2).
    delay
        Command delay in samples (default 5).
    trim
        Surface positions ``(delta_a0, delta_r0)`` of the trimmed flight [rad]. The controllers are
        designed on the model linearized about the trim, so their command is a deviation from it:
        the surfaces get ``trim + u`` (the propeller torque, for one, is trimmed out as in the
        linearization). ``u`` itself is saturated to ``limits``, the total by the actuators.
    """

    def __init__(self, controller: Controller, *, limits: FloatArray = INPUT_LIMITS,
                 delay: int = INPUT_DELAY_STEPS, trim: tuple[float, float] = (0.0, 0.0)) -> None:
        if not isinstance(controller, Controller):
            raise InvalidValueError(
                "controller must follow the Controller protocol (initial_memory, step); "
                f"got {type(controller).__name__}")
        if int(delay) != delay or delay < 0:
            raise InvalidValueError(f"delay must be a whole number of samples >= 0; got {delay!r}")
        self.controller = controller
        self.limits = np.asarray(limits, dtype=float)
        self.delay = int(delay)
        self.trim = np.asarray(trim, dtype=float)
        self._low = -self.limits
        self._pair = tuple(self.limits.tolist()) if self.limits.shape == (2,) else None

    def initial_memory(self, applied: tuple[float, float] | None = None) -> LateralMemory:
        """Fresh controller memory and a buffer holding ``applied`` (the surfaces' current commands;
        default the trim, i.e. zero deviation)."""
        held = self.trim if applied is None else np.asarray(applied, dtype=float)
        buffer = np.tile(held - self.trim, (self.delay, 1))
        return LateralMemory(self.controller.initial_memory(()), buffer)

    def step(self, memory: LateralMemory, p: float, r: float, phi: float, phi_ref: float,
             phi_ref_next: float) -> tuple[LateralOutput, LateralMemory]:
        """One control sample: controller, saturation, buffer (module docstring)."""
        measurement = np.array([p, r, phi])
        demand, controller_memory = self.controller.step(
            memory.controller, measurement, np.array([phi_ref, 0.0]), np.array([phi_ref_next, 0.0]))
        demand = np.asarray(demand, dtype=float)
        if self._pair is not None and demand.shape == (2,):
            # one sample of (delta_a, delta_r): clip and test on floats, the values of the array forms below
            (aileron, rudder), (aileron_limit, rudder_limit) = demand.tolist(), self._pair
            command = np.array([clip(aileron, -aileron_limit, aileron_limit),
                                clip(rudder, -rudder_limit, rudder_limit)])
            saturated = np.array([abs(aileron) >= aileron_limit, abs(rudder) >= rudder_limit])
        else:
            command = np.minimum(np.maximum(demand, self._low), self.limits)  # np.clip without its wrapper
            saturated = np.abs(demand) >= self.limits
        if self.delay:
            applied = self.trim + memory.buffer[0]
            buffer = np.concatenate((memory.buffer[1:], command[None, :]))
        else:
            applied, buffer = self.trim + command, memory.buffer
        return LateralOutput(applied, command, saturated), LateralMemory(controller_memory, buffer)
