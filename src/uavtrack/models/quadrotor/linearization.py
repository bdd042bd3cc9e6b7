"""Hover equilibrium, hover linearization and its ZOH discretization (quadrotor paper eqs. 1-2)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..._types import FloatArray
from ..._validation import as_vector
from ..linear import LinearSystem
from .params import (
    DELTA_INPUT_NAMES,
    LUUKKONEN_2011,
    SAMPLE_TIME,
    STATE_NAMES,
    QuadrotorParams,
)


def hover_input(params: QuadrotorParams = LUUKKONEN_2011) -> FloatArray:
    """Hover input ``u* = [m g, 0, 0, 0]`` (Luukkonen 2011); ``4.59108 N`` for :data:`LUUKKONEN_2011`."""
    return np.array([params.hover_thrust, 0.0, 0.0, 0.0])


def hover_state(position: ArrayLike = (0.0, 0.0, 0.0), psi: float = 0.0) -> FloatArray:
    """Hover state at ``position`` [m] and yaw ``psi`` [rad] (level, zero rates)."""
    xi = as_vector("position", position, 3, "(the world position x, y, z)")
    yaw = float(as_vector("psi", psi, 1)[0])
    state = np.zeros(12)
    state[0:3] = xi
    state[5] = yaw
    return state


def linearize_hover(params: QuadrotorParams = LUUKKONEN_2011, psi: float = 0.0) -> LinearSystem:
    """Continuous hover linearization ``x' = A_c x + B_c δu`` at yaw ``psi`` (quadrotor paper eq. 1).

    With ``a_i = A_i / m``: ``x'' = g (s_psi phi + c_psi theta) - a_x x'``,
    ``y'' = g (-c_psi phi + s_psi theta) - a_y y'``, ``z'' = δT / m - a_z z'`` and
    ``eta'' = (tau_phi / Ixx, tau_theta / Iyy, tau_psi / Izz)``; the gyroscopic and ``W'`` terms are
    quadratic in the rates and drop out. ``C = I`` (outputs named like the states).

    Parameters
    ----------
    params : QuadrotorParams
        Physical parameters.
    psi : float
        Hover yaw ``psi*`` [rad] (positions do not enter).

    Returns
    -------
    LinearSystem
        Continuous model with states :data:`STATE_NAMES` and inputs ``dT, tau_phi, tau_theta, tau_psi``.
    """
    yaw = float(as_vector("psi", psi, 1)[0])
    g, cp, sp = params.g, np.cos(yaw), np.sin(yaw)
    A = np.zeros((12, 12))
    A[0:6, 6:12] = np.eye(6)
    A[6, 3], A[6, 4] = g * sp, g * cp
    A[7, 3], A[7, 4] = -g * cp, g * sp
    A[6:9, 6:9] = -params.drag / params.m
    B = np.zeros((12, 4))
    B[8, 0] = 1.0 / params.m
    B[9, 1], B[10, 2], B[11, 3] = 1.0 / params.Ixx, 1.0 / params.Iyy, 1.0 / params.Izz
    return LinearSystem(A=A, B=B, C=np.eye(12), state_names=STATE_NAMES, input_names=DELTA_INPUT_NAMES,
                        output_names=STATE_NAMES)


def discrete_hover_model(
    params: QuadrotorParams = LUUKKONEN_2011, dt: float = SAMPLE_TIME, psi: float = 0.0
) -> LinearSystem:
    """ZOH discretization of :func:`linearize_hover` at sample time ``dt`` (quadrotor paper eq. 2).

    Parameters
    ----------
    params : QuadrotorParams
        Physical parameters (default :data:`LUUKKONEN_2011`).
    dt : float
        Sample time [s] (default 0.1 s, the paper's).
    psi : float
        Yaw [rad] of the hover point (default 0).

    Returns
    -------
    LinearSystem
        ``A`` of shape (12, 12) and ``B`` of shape (12, 4) for ``δu = u - u*``, sample time ``dt``.

    Examples
    --------
    The pair ``(A, B)`` is reachable (the paper's check before the LQ designs):

    >>> import numpy as np
    >>> from uavtrack.models.quadrotor import discrete_hover_model
    >>> model = discrete_hover_model()
    >>> model.A.shape, model.B.shape, model.dt
    ((12, 12), (12, 4), 0.1)
    >>> blocks = [np.linalg.matrix_power(model.A, k) @ model.B for k in range(12)]
    >>> int(np.linalg.matrix_rank(np.hstack(blocks)))
    12
    """
    return linearize_hover(params, psi).discretize(dt)

