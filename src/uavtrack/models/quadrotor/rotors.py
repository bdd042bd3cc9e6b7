"""Rotor mixer of the "+" configuration and rotor speeds (Luukkonen 2011; docs/theory/quadrotor-experiments.md)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..._types import FloatArray
from ..._validation import as_vector, positive_scalar
from .params import (
    LUUKKONEN_2011,
    QuadrotorParams,
)


def mixer(params: QuadrotorParams = LUUKKONEN_2011) -> FloatArray:
    """Rotor mixer ``M`` with ``u = M w``, ``w_i = omega_i^2`` ("+" configuration, Luukkonen 2011)."""
    k, lk, b = params.k, params.l * params.k, params.b
    return np.array([[k, k, k, k], [0.0, -lk, 0.0, lk], [-lk, 0.0, lk, 0.0], [b, -b, b, -b]])


def mixer_inverse(params: QuadrotorParams = LUUKKONEN_2011) -> FloatArray:
    """Closed-form ``M^-1`` with ``w = M^-1 u`` (Luukkonen 2011)."""
    t, r, y = 1.0 / (4.0 * params.k), 1.0 / (2.0 * params.l * params.k), 1.0 / (4.0 * params.b)
    return np.array([[t, 0.0, -r, y], [t, -r, 0.0, -y], [t, 0.0, r, y], [t, r, 0.0, -y]])


def rotor_positions(params: QuadrotorParams = LUUKKONEN_2011) -> FloatArray:
    """Rotor positions ``p_1..p_4`` in the body frame [m], shape (4, 3) (docs/theory/quadrotor-experiments.md)."""
    arm = params.l
    return np.array([[arm, 0.0, 0.0], [0.0, -arm, 0.0], [-arm, 0.0, 0.0], [0.0, arm, 0.0]])


def _check_input(u: ArrayLike, name: str = "u") -> FloatArray:
    return as_vector(name, u, 4, "(the input [T, tau_phi, tau_theta, tau_psi])")


def rotor_speed_squares(u: ArrayLike, params: QuadrotorParams = LUUKKONEN_2011) -> FloatArray:
    """``w = M^-1 u`` [rad^2/s^2]; entries may be negative for an infeasible input."""
    return mixer_inverse(params) @ _check_input(u)


def rotor_speeds(u: ArrayLike, params: QuadrotorParams = LUUKKONEN_2011) -> FloatArray:
    """Rotor speeds ``omega_i = sqrt(max(w_i, 0))`` [rad/s] for the absolute input ``u`` (Luukkonen 2011)."""
    return np.sqrt(np.maximum(rotor_speed_squares(u, params), 0.0))


def _gyro_speed(u: FloatArray, params: QuadrotorParams) -> float:
    omega = np.sqrt(np.maximum(mixer_inverse(params) @ u, 0.0))
    return float(omega[0] - omega[1] + omega[2] - omega[3])


def gyro_speed(u: ArrayLike, params: QuadrotorParams = LUUKKONEN_2011) -> float:
    """Residual rotor speed ``omega_Gamma = omega_1 - omega_2 + omega_3 - omega_4`` [rad/s] (gyroscopic term)."""
    return _gyro_speed(_check_input(u), params)



def saturate_rotors(u: ArrayLike, params: QuadrotorParams = LUUKKONEN_2011,
                    omega_max: float = 1000.0) -> tuple[FloatArray, bool]:
    """Rotor clipping: ``w = M^-1 u`` clipped to ``[0, omega_max^2]``, ``u = M w`` (rotor saturation).

    Returns the applied absolute input and whether any rotor was clipped. Without clipping the input
    is returned unchanged, bit for bit.
    """
    command = _check_input(u)
    limit = positive_scalar("omega_max", omega_max) ** 2
    w = mixer_inverse(params) @ command
    clipped = np.clip(w, 0.0, limit)
    if np.array_equal(clipped, w):
        return command, False
    return mixer(params) @ clipped, True
