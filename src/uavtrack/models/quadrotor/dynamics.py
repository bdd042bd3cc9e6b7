"""Nonlinear Newton-Euler model ``x' = f(x, u)`` via ``W`` (Luukkonen 2011; docs/theory/quadrotor-experiments.md)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..._types import FloatArray
from ..._validation import as_vector
from .kinematics import _check_cos_theta, _rotation, _w, _w_dot
from .params import (
    LUUKKONEN_2011,
    QuadrotorParams,
)
from .rotors import _check_input, _gyro_speed


def _dynamics(
    x: FloatArray, u: FloatArray, params: QuadrotorParams, gyro: bool, omega_gamma: float | None
) -> FloatArray:
    phi, theta, psi = x[3], x[4], x[5]
    xi_dot, eta_dot = x[6:9], x[9:12]
    _check_cos_theta(theta)
    thrust, tau = u[0], u[1:4]
    R = _rotation(phi, theta, psi)
    drag = np.array([params.A_x, params.A_y, params.A_z])
    xi_ddot = (thrust * R[:, 2] - drag * xi_dot) / params.m
    xi_ddot[2] -= params.g

    W = _w(phi, theta)
    nu = W @ eta_dot
    inertia = np.array([params.Ixx, params.Iyy, params.Izz])
    moment = tau - np.cross(nu, inertia * nu)
    if gyro:
        spin_sum = _gyro_speed(u, params) if omega_gamma is None else float(omega_gamma)
        h = np.array([0.0, 0.0, -params.I_M * spin_sum])  # h = I_M (sum s_i omega_i) e3 = -I_M omega_Gamma e3
        moment -= np.cross(nu, h)
    nu_dot = moment / inertia  # diagonal inertia: I nu' = moment
    eta_ddot = np.linalg.solve(W, nu_dot - _w_dot(phi, theta, eta_dot[0], eta_dot[1]) @ eta_dot)
    return np.concatenate([xi_dot, eta_dot, xi_ddot, eta_ddot])


def _check_state(x: ArrayLike, name: str = "x") -> FloatArray:
    return as_vector(name, x, 12, "(the quadrotor state [xi, eta, xi_dot, eta_dot])")


def dynamics(
    x: ArrayLike,
    u: ArrayLike,
    params: QuadrotorParams = LUUKKONEN_2011,
    gyro: bool = True,
    *,
    omega_gamma: float | None = None,
) -> FloatArray:
    """Nonlinear model ``x' = f(x, u)`` in body-rate Newton-Euler form through ``W`` (Luukkonen 2011).

    ``m xi'' = -m g e3 + R(eta) T e3 - A_D xi'``; ``nu = W eta'``;
    ``I nu' = tau - nu x (I nu) - nu x h`` with ``h = -I_M omega_Gamma e3``; and
    ``eta'' = W^-1 (nu' - W' eta')`` computed with ``solve`` (Luukkonen 2011, with the gyroscopic sign
    fixed by angular-momentum conservation, docs/theory/quadrotor-experiments.md).

    Parameters
    ----------
    x : array_like, shape (12,)
        State ``[xi; eta; xi'; eta']``.
    u : array_like, shape (4,)
        Absolute input ``[T, tau_phi, tau_theta, tau_psi]``.
    params : QuadrotorParams
        Physical parameters (default :data:`LUUKKONEN_2011`).
    gyro : bool
        Include the rotor gyroscopic term (default True).
    omega_gamma : float, optional
        Override of ``omega_Gamma`` [rad/s] (otherwise from the rotor speeds of ``u``); used to test
        the gyroscopic term with zero torque.

    Returns
    -------
    ndarray, shape (12,)
        ``[xi'; eta'; xi''; eta'']``.

    Raises
    ------
    DimensionError, InvalidValueError
        Wrong shapes or non-finite entries of ``x`` or ``u``.
    SingularAttitudeError
        When ``|cos theta| < 1e-6``.

    Examples
    --------
    Hover is an equilibrium, and a positive pitch tilts the thrust towards ``+x``:

    >>> import numpy as np
    >>> from uavtrack.models.quadrotor import dynamics, hover_input, hover_state
    >>> x, u = hover_state((0.0, 0.0, 10.0)), hover_input()
    >>> round(float(u[0]), 5)  # thrust m g [N]
    4.59108
    >>> bool(np.allclose(dynamics(x, u), 0.0))
    True
    >>> x[4] = 0.1  # theta [rad]
    >>> bool(dynamics(x, u)[6] > 0.0)  # x'' > 0
    True
    """
    state = _check_state(x)
    inputs = _check_input(u)
    override = None if omega_gamma is None else float(as_vector("omega_gamma", omega_gamma, 1)[0])
    return _dynamics(state, inputs, params, bool(gyro), override)

