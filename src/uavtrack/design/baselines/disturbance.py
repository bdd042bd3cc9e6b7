"""UDEB disturbance cancellation of the baselines (thesis eqs. 3.35-3.36; docs/theory/baseline-controllers.md).

For the disturbance runs FF, integral FF, Simple LQ, LQ servo and PID keep their gains and add the
UDEB estimate of an input disturbance (thesis eqs. 3.35-3.36, :func:`uavtrack.estimation.design_udeb`),
built on the 3-state aircraft model ``[p, r, phi]`` (``lateral_model()`` discretized by ZOH at the
control rate, all three states measured; the estimator knows neither the actuators nor the Padé
model). Each sample::

    x^a[k]      = x^a-[k] + L (y[k] - C_a x^a-[k])                 UDEB correction with y = [p, r, phi]
    x^_d,f[k]   = low-pass 1 / (T_f s + 1) of x^_d (ZOH, T_f = 0.32 s)
    u[k]        = sat(u_base[k] - x^_d,f[k])                       cancellation (u~ = u - x^_d)
    x^a-[k+1]   = A_a x^a[k] + B_a u[k - delay]                    prediction with the input that reached the plant

``u[k - delay]`` comes from a command buffer in the memory: docs/theory/minimax-tracker.md (disturbance
estimation) records that predicting the plant input with the Padé model instead made the estimation-cancellation loop
unstable on the truth plant with a pure delay.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..._types import FloatArray
from ..._validation import as_vector, positive_scalar, whole_number
from ...errors import DimensionError, InvalidValueError
from ...estimation.unknown_input import (
    LOWPASS_TIME_CONSTANT,
    UDEBDesign,
    design_udeb,
    lowpass_coefficient,
    lowpass_step,
    udeb_correct,
    udeb_disturbance,
    udeb_predict,
)
from ...models.ultrastick import INPUT_DELAY_STEPS, INPUT_LIMITS, NOMINAL, SAMPLE_TIME, LateralParameters, lateral_model
from ..controller import Controller, saturate

__all__ = ["DEFAULT_UDEB_POLES", "UDEBCancellation", "baseline_udeb", "with_udeb"]

DEFAULT_UDEB_POLES = (0.5, 0.52, 0.54, 0.56, 0.58)
"""Estimator eigenvalues of the UDEB on ``[p, r, phi, x_d_a, x_d_r]``.

Real and distinct (a well-conditioned placement), time constants 0.058-0.073 s at 25 Hz: more than
four times faster than the 0.32 s low-pass, which therefore sets the speed of the cancellation.
Tuned on the disturbed roll doublet (thesis and design truth plants, every wrapped baseline):
faster poles hardly shorten the recovery (the PID's error 5 s after the last disturbance step is
0.103 deg with these poles, 0.092 deg with poles at 0.2), slower ones lengthen it (0.111 deg at
0.6-0.64, 0.15 deg at 0.8-0.84). With these poles, 1 deg/s gyro and 0.5 deg roll-angle white
noise raise the commands' noise by at most about 4 % (PID) over the base controller's own.
"""


def baseline_udeb(*, poles: Sequence[complex] = DEFAULT_UDEB_POLES, params: LateralParameters = NOMINAL,
                  dt: float = SAMPLE_TIME) -> UDEBDesign:
    """The UDEB of the disturbance runs: 3-state aircraft model, ZOH at ``dt``, measuring ``p, r, phi``."""
    return design_udeb(lateral_model(params).discretize(dt), poles=poles)


class UDEBCancellation:
    """A controller on the protocol that cancels the UDEB input-disturbance estimate (thesis eq. 3.36).

    Parameters
    ----------
    base
        The baseline controller (any object on the :class:`~uavtrack.design.controller.Controller`
        protocol); it sees the same measurement and references and keeps its gains.
    udeb
        The UDEB design (:func:`baseline_udeb`); its model's inputs must be the base controller's commands
        and its measurement the controller's measurement.
    input_delay
        Known integer input delay [samples] of the plant: the estimator is driven by ``u[k - input_delay]``.
    lowpass_time_constant
        ``T_f`` [s] of the low-pass ``1 / (T_f s + 1)`` on the estimate (ZOH at ``dt``).
    dt
        Sample time [s]; must equal the UDEB model's.
    input_limits
        Symmetric saturation of the final command (``None``: none).
    name
        Controller id (default ``"<base name>+udeb"``).

    Notes
    -----
    Memory layout ``[base memory, UDEB prediction x^a- (n + m), low-pass state (m), command buffer
    (input_delay m, oldest first)]``. After the step at ``k`` the buffer holds
    ``u[k - input_delay + 1 .. k]``.

    Raises
    ------
    InvalidValueError
        For a base that is not on the controller protocol, a ``udeb`` that is not a
        :class:`~uavtrack.estimation.UDEBDesign`, a negative or fractional ``input_delay``, a
        non-positive ``lowpass_time_constant`` or ``dt``, a ``dt`` that differs from the UDEB model's,
        or non-positive limits.
    DimensionError
        For ``input_limits`` that do not hold one limit per input.
    """

    def __init__(self, base: Controller, udeb: UDEBDesign, input_delay: int,
                 lowpass_time_constant: float = LOWPASS_TIME_CONSTANT, dt: float = SAMPLE_TIME,
                 input_limits: ArrayLike | None = None, name: str | None = None) -> None:
        if not isinstance(base, Controller):
            raise InvalidValueError(
                f"base must be a controller on the protocol (name, state_dim, initial_memory, step); "
                f"got {type(base).__name__}"
            )
        if not isinstance(udeb, UDEBDesign):
            raise InvalidValueError(f"udeb must be a UDEBDesign (see design_udeb); got {type(udeb).__name__}")
        self.base = base
        self.udeb = udeb
        self.input_delay = whole_number("input_delay", input_delay, minimum=0)
        self.lowpass_time_constant = positive_scalar("lowpass_time_constant", lowpass_time_constant)
        self.dt = positive_scalar("dt", dt)
        model_dt = float(udeb.system.dt or 0.0)
        if abs(model_dt - self.dt) > 1e-12 * self.dt:
            raise InvalidValueError(f"dt = {self.dt} differs from the UDEB model's sample time {model_dt}")
        self.input_limits: FloatArray | None = None
        if input_limits is not None:
            limits = as_vector("input_limits", input_limits, udeb.m, f"(one limit per input, m = {udeb.m})")
            if np.any(limits <= 0.0):
                raise InvalidValueError(f"input_limits must be positive; got {limits}")
            self.input_limits = limits
        self.lowpass_pole = lowpass_coefficient(self.lowpass_time_constant, self.dt)
        self.name = f"{base.name}+udeb" if name is None else str(name)
        self._base_width = int(np.shape(base.initial_memory(()))[-1])

    # sizes ----------------------------------------------------------------------------------
    @property
    def buffer_size(self) -> int:
        """Width of the command buffer (``input_delay * m``)."""
        return self.input_delay * self.udeb.m

    @property
    def state_dim(self) -> int:
        """Base states + UDEB states (``n + m``) + low-pass states (``m``); the command buffer is a pure delay
        line and, as for every controller here, is listed in :attr:`state_description`, not counted."""
        return int(self.base.state_dim) + self.udeb.state_dim + self.udeb.m

    @property
    def state_description(self) -> str:
        """What the states are, e.g. ``"5 model (delay, washout) + 5 UDEB (3 plant + 2 disturbance) + ..."``."""
        base = getattr(self.base, "state_description", None) or f"{self.base.state_dim} base"
        u = self.udeb
        parts = [] if base == "none" else [str(base)]
        parts.append(f"{u.state_dim} UDEB ({u.n} plant + {u.m} disturbance)")
        parts.append(f"{u.m} low-pass")
        if self.buffer_size:
            parts.append(f"(a {self.buffer_size}-entry command buffer)")
        return " + ".join(parts).replace(" + (", " (")

    def _split(self, memory: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        widths = np.cumsum([self._base_width, self.udeb.state_dim, self.udeb.m])
        if memory.shape[-1] != widths[-1] + self.buffer_size:
            raise DimensionError(
                f"memory must be (..., {widths[-1] + self.buffer_size}) (see initial_memory); got {memory.shape}"
            )
        return (memory[..., :widths[0]], memory[..., widths[0]:widths[1]], memory[..., widths[1]:widths[2]],
                memory[..., widths[2]:])

    # protocol ---------------------------------------------------------------------------------
    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """The base's initial memory, then zeros (aircraft at rest, no disturbance, no past commands)."""
        base = self.base.initial_memory(batch_shape)
        own = np.zeros((*batch_shape, self.udeb.state_dim + self.udeb.m + self.buffer_size))
        return np.concatenate([base, own], axis=-1)

    def disturbance_estimate(self, memory: FloatArray) -> FloatArray:
        """The low-passed estimate ``x^_d,f`` that the next step subtracts."""
        return self._split(memory)[2]

    def command_buffer(self, memory: FloatArray) -> FloatArray:
        """The stored commands ``(*b, input_delay, m)``, oldest first."""
        buffer = self._split(memory)[3]
        return buffer.reshape(*buffer.shape[:-1], self.input_delay, self.udeb.m)

    def step(self, memory: FloatArray, measurement: FloatArray, ref_now: FloatArray,
             ref_next: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Correct the UDEB with ``y[k]``, run the base law, subtract the filtered estimate, saturate."""
        base_memory, prediction, lowpass, buffer = self._split(memory)
        if measurement.shape[-1] != self.udeb.p:
            raise DimensionError(
                f"measurement must be (..., {self.udeb.p}) (the UDEB's measured outputs); got {measurement.shape}"
            )
        x_a = udeb_correct(self.udeb, prediction, measurement)
        estimate, lowpass_next = lowpass_step(lowpass, udeb_disturbance(self.udeb, x_a), self.lowpass_pole)
        u_base, base_next = self.base.step(base_memory, measurement, ref_now, ref_next)
        u = saturate(u_base - estimate, self.input_limits)
        m = self.udeb.m
        if self.input_delay:
            reached = buffer[..., :m]
            buffer_next = np.concatenate([buffer[..., m:], u], axis=-1)
        else:
            reached, buffer_next = u, buffer
        prediction_next = udeb_predict(self.udeb, x_a, reached)
        return u, np.concatenate([base_next, prediction_next, lowpass_next, buffer_next], axis=-1)


def with_udeb(base: Controller, *, poles: Sequence[complex] = DEFAULT_UDEB_POLES,
              input_delay: int = INPUT_DELAY_STEPS, lowpass_time_constant: float = LOWPASS_TIME_CONSTANT,
              params: LateralParameters = NOMINAL, dt: float = SAMPLE_TIME,
              input_limits: ArrayLike | None = INPUT_LIMITS, name: str | None = None) -> UDEBCancellation:
    """``base`` with the UDEB disturbance cancellation of the disturbance runs (thesis Section 3.4).

    Example: ``with_udeb(CONFIGS["ff"]().controller())``. The UDEB uses ``lateral_model(params)``
    discretized at ``dt`` and :data:`DEFAULT_UDEB_POLES` unless ``poles`` is given.
    """
    return UDEBCancellation(base, baseline_udeb(poles=poles, params=params, dt=dt), input_delay,
                            lowpass_time_constant=lowpass_time_constant, dt=dt, input_limits=input_limits,
                            name=name)
