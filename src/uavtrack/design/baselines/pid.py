"""PID roll autopilot with yaw damper (thesis Section 2.5; docs/theory/baseline-controllers.md), the UMN autopilot.

Roll: ``e = phi_ref - phi``, ``e_I[k] = e_I[k-1] + e[k] dt``, frozen (anti-windup) when
``|K_i e_I| > windup_fraction delta_a_max`` or ``|delta_a| > delta_a_max``;
``delta_a = K_p e + K_i e_I - K_d p``. Yaw: ``delta_r = K_r s / (s + a) r`` discretized as
``delta_r[k] = z delta_r[k-1] + K_r (r[k] - r[k-1])`` with ``z = exp(-a dt)`` (the UMN flight code's
form, re-discretized at our sample time). Starting gains from the UMN flight code for this
airframe, converted to the uavtrack sign of ``delta_a``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..._types import ComplexArray, FloatArray
from ..._validation import positive_scalar, real_float
from ...errors import InvalidValueError
from ..json_values import GainsJson
from ..result import fixed_measurement, no_estimator

PID_MEASURED = (0, 1, 2)
"""The design states of the PID's measurement ``[p, r, phi]``."""
UMN_ROLL_GAINS = (0.64, 0.20, 0.07)
"""``(K_p, K_i, K_d)`` of the UMN Thor roll loop (PI + roll-rate damper), uavtrack signs."""
UMN_YAW_DAMPER = (0.065, 2.0)
"""``(K_r, a)`` of the UMN yaw damper ``K_r s / (s + a)``."""


@dataclass(frozen=True)
class PIDDesign(GainsJson):
    """Gains of the PID roll loop and the yaw damper."""

    K_p: float
    K_i: float
    K_d: float
    yaw_gain: float
    yaw_corner: float
    dt: float
    aileron_limit: float
    windup_fraction: float

    @property
    def yaw_pole(self) -> float:
        """Pole ``exp(-a dt)`` of the discrete yaw washout."""
        return float(np.exp(-self.yaw_corner * self.dt))

    def gains(self) -> dict[str, FloatArray]:
        """The gains by name (for JSON)."""
        return {name: np.array([[value]]) for name, value in (
            ("K_p", self.K_p), ("K_i", self.K_i), ("K_d", self.K_d), ("yaw_gain", self.yaw_gain),
            ("yaw_pole", self.yaw_pole))}


    @property
    def closed_loop_eigenvalues(self) -> ComplexArray:
        """None (output feedback: no loop on the design model): an empty array."""
        return np.zeros(0, dtype=complex)

    def controller(self, input_limits: ArrayLike | None = None, name: str = "pid", *,
                   measured: tuple[int, ...] | None = None, estimator: None = None) -> PIDController:
        """This design on the controller protocol (measurement ``[p, r, phi]``: ``measured`` must be ``None`` or
        the design states ``(0, 1, 2)``; no ``estimator``)."""
        fixed_measurement(name, measured, PID_MEASURED)
        no_estimator(name, estimator)
        limits = None if input_limits is None else np.asarray(input_limits, dtype=float)
        return PIDController(self, limits, name)


def _gain(name: str, value: float) -> float:
    number = real_float(name, value, "a finite gain >= 0")
    if not np.isfinite(number) or number < 0.0:
        raise InvalidValueError(f"{name} must be a finite gain >= 0; got {value!r}")
    return number


def design_pid(*, K_p: float = UMN_ROLL_GAINS[0], K_i: float = UMN_ROLL_GAINS[1], K_d: float = UMN_ROLL_GAINS[2],
               yaw_gain: float = UMN_YAW_DAMPER[0], yaw_corner: float = UMN_YAW_DAMPER[1], dt: float = 0.04,
               aileron_limit: float = np.deg2rad(25.0), windup_fraction: float = 0.2) -> PIDDesign:
    """The PID + yaw damper baseline (docs/theory/baseline-controllers.md); all gains ``>= 0`` in uavtrack signs."""
    return PIDDesign(K_p=_gain("K_p", K_p), K_i=_gain("K_i", K_i), K_d=_gain("K_d", K_d),
                     yaw_gain=_gain("yaw_gain", yaw_gain), yaw_corner=positive_scalar("yaw_corner", yaw_corner),
                     dt=positive_scalar("dt", dt), aileron_limit=positive_scalar("aileron_limit", aileron_limit),
                     windup_fraction=positive_scalar("windup_fraction", windup_fraction))


class PIDController:
    """Memory ``[e_I, r_prev, delta_r_prev]`` (the integrator and the yaw-washout state)."""

    state_dim = 2
    state_description = "1 roll-error integrator + 1 yaw washout"

    def __init__(self, design: PIDDesign, input_limits: FloatArray | None, name: str) -> None:
        self.design = design
        self.input_limits = input_limits
        self.name = name

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """Zero integrator and washout."""
        return np.zeros((*batch_shape, 3))

    def step(self, memory: FloatArray, measurement: FloatArray, ref_now: FloatArray,
             ref_next: FloatArray) -> tuple[FloatArray, FloatArray]:
        """One sample of the roll PID (with anti-windup) and the yaw damper."""
        d = self.design
        p, r, phi = measurement[..., 0], measurement[..., 1], measurement[..., 2]
        error = ref_now[..., 0] - phi
        integral_old = memory[..., 0]
        integral_new = integral_old + error * d.dt
        delta_a = d.K_p * error + d.K_i * integral_new - d.K_d * p
        windup = (np.abs(d.K_i * integral_new) > d.windup_fraction * d.aileron_limit) | (
            np.abs(delta_a) > d.aileron_limit)
        integral = np.where(windup, integral_old, integral_new)
        delta_a = d.K_p * error + d.K_i * integral - d.K_d * p
        delta_r = d.yaw_pole * memory[..., 2] + d.yaw_gain * (r - memory[..., 1])
        u = np.stack([delta_a, delta_r], axis=-1)
        if self.input_limits is not None:
            u = np.clip(u, -self.input_limits, self.input_limits)
        return u, np.stack([integral, r, delta_r], axis=-1)
