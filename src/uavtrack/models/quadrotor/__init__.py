"""Nonlinear quadrotor model of Luukkonen (2011), its hover linearization and a ZOH simulator.

Implements the model part of docs/theory/quadrotor-experiments.md (T. Luukkonen, "Modelling and control
of quadcopter", Aalto University, 2011; reproduced in A. Ganlath, "Application of Linear Quadratic
Regulation and Tracking for Optimal Control of Quadrotor UAV").

Conventions (docs/theory/quadrotor-experiments.md, conventions): SI units and radians; world frame inertial with
**z up** and gravity ``-g e3``; body frame with ``z_B`` along the thrust and ``x_B`` towards rotor 1; "+" configuration.
The state is ``x = [x, y, z, phi, theta, psi, x', y', z', phi', theta', psi'] = [xi; eta; xi'; eta']``
(ZYX Euler angles and their rates) and the input is ``u = [T, tau_phi, tau_theta, tau_psi]``
(thrust along ``z_B`` [N] and body torques [N m]). Note this z-up world frame differs from the
package-wide NED convention of :mod:`uavtrack.conventions`; conversions belong in adapters.
"""

from __future__ import annotations

from .dynamics import dynamics
from .kinematics import euler_rate_matrix, euler_rate_matrix_derivative, euler_rate_matrix_inverse, rotation
from .linearization import discrete_hover_model, hover_input, hover_state, linearize_hover
from .params import (
    DELTA_INPUT_NAMES,
    DIVERGENCE_POSITION,
    INPUT_NAMES,
    LUUKKONEN_2011,
    PITCH_LIMIT,
    ROTOR_SPINS,
    SAMPLE_TIME,
    SINGULAR_COS_THETA,
    STATE_NAMES,
    QuadrotorParams,
    SingularAttitudeError,
)
from .rotors import (
    gyro_speed,
    mixer,
    mixer_inverse,
    rotor_positions,
    rotor_speed_squares,
    rotor_speeds,
    saturate_rotors,
)
from .simulation import NonlinearResult, simulate_nonlinear

__all__ = [
    "DELTA_INPUT_NAMES",
    "DIVERGENCE_POSITION",
    "INPUT_NAMES",
    "LUUKKONEN_2011",
    "PITCH_LIMIT",
    "ROTOR_SPINS",
    "SAMPLE_TIME",
    "SINGULAR_COS_THETA",
    "STATE_NAMES",
    "NonlinearResult",
    "QuadrotorParams",
    "SingularAttitudeError",
    "discrete_hover_model",
    "dynamics",
    "euler_rate_matrix",
    "euler_rate_matrix_derivative",
    "euler_rate_matrix_inverse",
    "gyro_speed",
    "hover_input",
    "hover_state",
    "linearize_hover",
    "mixer",
    "mixer_inverse",
    "rotation",
    "rotor_positions",
    "rotor_speed_squares",
    "rotor_speeds",
    "saturate_rotors",
    "simulate_nonlinear",
]
