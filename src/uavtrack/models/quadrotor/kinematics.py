"""ZYX Euler kinematics: ``R(eta)``, ``W(eta)``, ``W^-1`` and ``W'`` (docs/theory/quadrotor-experiments.md)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..._types import FloatArray
from ..._validation import as_vector
from .params import (
    SINGULAR_COS_THETA,
    SingularAttitudeError,
)


def _rotation(phi: float, theta: float, psi: float) -> FloatArray:
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])


def _w(phi: float, theta: float) -> FloatArray:
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def _w_dot(phi: float, theta: float, phi_dot: float, theta_dot: float) -> FloatArray:
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array([
        [0.0, 0.0, -ct * theta_dot],
        [0.0, -sf * phi_dot, cf * ct * phi_dot - sf * st * theta_dot],
        [0.0, -cf * phi_dot, -sf * ct * phi_dot - cf * st * theta_dot],
    ])


def _check_cos_theta(theta: float) -> float:
    ct = float(np.cos(theta))
    if abs(ct) < SINGULAR_COS_THETA:
        raise SingularAttitudeError(
            f"Euler kinematics are singular: |cos theta| = {abs(ct):.3g} < {SINGULAR_COS_THETA:g} (theta = {theta!r})"
        )
    return ct


def rotation(eta: ArrayLike) -> FloatArray:
    """Body-to-world rotation ``R(eta) = R_z(psi) R_y(theta) R_x(phi)`` (Luukkonen 2011).

    Parameters
    ----------
    eta : array_like, shape (3,)
        ZYX Euler angles ``(phi, theta, psi)`` [rad].

    Returns
    -------
    ndarray, shape (3, 3)
        Orthonormal ``R`` with ``R^-1 = R^T``.
    """
    phi, theta, psi = as_vector("eta", eta, 3, "(the Euler angles phi, theta, psi)")
    return _rotation(phi, theta, psi)


def euler_rate_matrix(eta: ArrayLike) -> FloatArray:
    """``W(eta)`` with body rates ``nu = W(eta) eta'`` (Luukkonen 2011; quadrotor paper Section II.A).

    Parameters
    ----------
    eta : array_like, shape (3,)
        Euler angles ``(phi, theta, psi)`` [rad]; ``W`` does not depend on ``psi``.
    """
    phi, theta, _ = as_vector("eta", eta, 3, "(the Euler angles phi, theta, psi)")
    return _w(phi, theta)


def euler_rate_matrix_inverse(eta: ArrayLike) -> FloatArray:
    """Closed-form ``W(eta)^-1`` mapping body rates to Euler rates (Luukkonen 2011).

    Raises
    ------
    SingularAttitudeError
        When ``|cos theta| < 1e-6``.
    """
    phi, theta, _ = as_vector("eta", eta, 3, "(the Euler angles phi, theta, psi)")
    ct = _check_cos_theta(theta)
    cf, sf, tt = np.cos(phi), np.sin(phi), np.sin(theta) / ct
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def euler_rate_matrix_derivative(eta: ArrayLike, eta_dot: ArrayLike) -> FloatArray:
    """``W' = dW/dphi phi' + dW/dtheta theta'`` along ``(eta, eta')`` (docs/theory/quadrotor-experiments.md).

    ``W'`` is linear in ``eta'``, so ``euler_rate_matrix_derivative(eta, e_j)`` is ``dW/deta_j``.
    """
    phi, theta, _ = as_vector("eta", eta, 3, "(the Euler angles phi, theta, psi)")
    phi_dot, theta_dot, _ = as_vector("eta_dot", eta_dot, 3, "(the Euler-angle rates)")
    return _w_dot(phi, theta, phi_dot, theta_dot)

