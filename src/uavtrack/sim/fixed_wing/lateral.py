"""The roll channel: a ``design/`` lateral controller in the loop it was designed for.

The lateral controllers of docs/theory/ultrastick-model.md measure ``(p, r, phi)``, track
``(phi_ref, r_bar_ref = 0)`` and return ``(delta_a, delta_r)`` commands; they assume (that page, limits and delay)
that the loop saturates their demand to +-25 deg / +-10 deg and that the saturated command reaches the
surfaces 5 samples (0.2 s) later. :class:`LateralChannel` provides exactly that loop around the
nonlinear aircraft, as :func:`uavtrack.sim.simulate` does around the linear truth plants: the
demand is clipped, pushed into a command buffer, and the command of 5 samples ago is the one sent
to the aircraft's actuators.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ...design.affine_step import AffineStep
from ...design.controller import Controller
from ...errors import InvalidValueError
from ...models.ultrastick import INPUT_DELAY_STEPS, INPUT_LIMITS
from ._scalar import clip

__all__ = ["LateralChannel", "LateralMemory", "LateralOutput"]


@dataclass(frozen=True, eq=False)
class LateralMemory:
    """Controller memory and the command buffer of deviations from the trim, oldest first.

    Attributes
    ----------
    controller : tuple of float
        The controller's memory (its ``initial_memory(())`` and what its steps return), as floats.
    buffer : tuple of (float, float)
        ``delay`` saturated commands ``(delta_a, delta_r)`` not yet sent, oldest first [rad].
    """

    controller: tuple[float, ...]
    buffer: tuple[tuple[float, float], ...]


@dataclass(frozen=True, eq=False)
class LateralOutput:
    """One sample of the roll channel.

    Attributes
    ----------
    applied : (float, float)
        ``(delta_a, delta_r)`` sent to the actuators now: the trim plus the command of ``delay``
        samples ago [rad].
    command : (float, float)
        The controller's saturated command of this sample, a deviation from the trim (what a linear
        run records as ``u``) [rad].
    saturated : (bool, bool)
        Where the controller's demand reached the limits.
    """

    applied: tuple[float, float]
    command: tuple[float, float]
    saturated: tuple[bool, bool]


class LateralChannel:
    """A lateral :class:`~uavtrack.design.controller.Controller` with saturation and command delay.

    Parameters
    ----------
    controller
        Any controller on the protocol with measurement ``(p, r, phi)`` and reference
        ``(phi_ref, r_bar_ref)``. One that offers ``affine_step()`` (the LQ tracker,
        :meth:`~uavtrack.design.controller.ModelBasedController.affine_step`) is stepped on floats,
        the others through their array ``step``.
    limits
        Surface bounds ``(aileron, rudder)`` [rad] (default: thesis Sec. 2.5.1, +-25 deg / +-10 deg).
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
        bounds = np.asarray(limits, dtype=float)
        if bounds.shape != (2,) or not np.all(bounds > 0.0):
            raise InvalidValueError(f"limits must be two positive bounds (aileron, rudder) in rad; got {limits!r}")
        self.controller = controller
        self.limits = bounds
        self.delay = int(delay)
        self.trim = np.asarray(trim, dtype=float)
        self._bounds: tuple[float, float] = (float(bounds[0]), float(bounds[1]))
        self._trim: tuple[float, float] = (float(self.trim[0]), float(self.trim[1]))
        make_affine = getattr(controller, "affine_step", None)
        self._affine: AffineStep | None = make_affine() if callable(make_affine) else None

    def initial_memory(self, applied: tuple[float, float] | None = None) -> LateralMemory:
        """Fresh controller memory and a buffer holding ``applied`` (the surfaces' current commands;
        default the trim, i.e. zero deviation)."""
        aileron, rudder = self._trim if applied is None else (float(applied[0]), float(applied[1]))
        held = (aileron - self._trim[0], rudder - self._trim[1])
        memory = np.asarray(self.controller.initial_memory(()), dtype=float)
        return LateralMemory(tuple(memory.ravel().tolist()), (held,) * self.delay)

    def _demand(self, memory: tuple[float, ...], p: float, r: float, phi: float, phi_ref: float,
                phi_ref_next: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The controller's demand ``(delta_a, delta_r)`` and its next memory, as floats."""
        if self._affine is not None:
            return self._affine.step(memory, (p, r, phi), (phi_ref, 0.0), (phi_ref_next, 0.0))
        demand, memory_next = self.controller.step(np.array(memory), np.array([p, r, phi]),
                                                   np.array([phi_ref, 0.0]), np.array([phi_ref_next, 0.0]))
        return tuple(np.asarray(demand, dtype=float).ravel().tolist()), tuple(np.asarray(memory_next).ravel().tolist())

    def step(self, memory: LateralMemory, p: float, r: float, phi: float, phi_ref: float,
             phi_ref_next: float) -> tuple[LateralOutput, LateralMemory]:
        """One control sample: controller, saturation, buffer (module docstring)."""
        demand, controller_memory = self._demand(memory.controller, p, r, phi, phi_ref, phi_ref_next)
        if len(demand) != 2:
            raise InvalidValueError(
                f"the lateral controller must return 2 commands (delta_a, delta_r); got {len(demand)}")
        (aileron, rudder), (aileron_limit, rudder_limit) = demand, self._bounds
        command = (clip(aileron, -aileron_limit, aileron_limit), clip(rudder, -rudder_limit, rudder_limit))
        saturated = (abs(aileron) >= aileron_limit, abs(rudder) >= rudder_limit)
        sent = memory.buffer[0] if self.delay else command
        applied = (self._trim[0] + sent[0], self._trim[1] + sent[1])
        buffer = (*memory.buffer[1:], command) if self.delay else memory.buffer
        return LateralOutput(applied, command, saturated), LateralMemory(controller_memory, buffer)
