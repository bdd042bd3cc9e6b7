"""Conventions used everywhere in uavtrack (written once, here).

Units
    SI units and radians inside the package. Degrees appear only in reports, tables and in
    command-line options whose name ends in ``_deg``.
Frames
    NED world frame, FRD body frame; ``R_nb`` maps body vectors to NED.
Quaternions
    Hamilton convention, scalar first, unit norm, stored as ``(..., 4)`` arrays named ``q_wxyz``.
Feedback sign
    ``u = u_ff - K x``: a gain ``K`` is stabilizing when ``A - B K`` is stable. Every design
    returns its gains in this sign.
Shapes
    Vectors are 1-D ``(n,)``, trajectories ``(T, n)``, batches lead: ``(N, T, n)``. Matrices act
    as ``x @ K.T`` so that batches need no reshape. ``n`` states, ``m`` inputs, ``r`` tracked
    outputs, ``q`` disturbances.
Randomness
    Only through an explicit :class:`numpy.random.Generator`. Monte Carlo streams come from
    ``numpy.random.SeedSequence(seed).spawn(...)`` so that results do not depend on chunking.
Ultrastick lateral channel
    ``delta_a > 0`` gives ``p > 0`` (the UMN data's aileron sign is flipped); ``delta_r > 0`` is
    trailing edge left and gives a negative yaw moment.
"""

from __future__ import annotations

import math
from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidValueError

DEG = np.pi / 180.0
"""One degree in radians: ``angle_rad = angle_deg * DEG``."""

RAD_TO_DEG = 180.0 / np.pi
"""Factor from radians to degrees for reports."""

SCHUR_MARGIN = 1e-9
"""A discrete eigenvalue counts as stable when its modulus is below ``1 - SCHUR_MARGIN``.

Also the margin of the closed-loop checks of the DARE and game-DARE solutions (``A - B K`` and
``Phi - B K_x2`` must have spectral radius below ``1 - SCHUR_MARGIN``)."""

RICCATI_SYMMETRY_RTOL = 1e-8
"""A Riccati solver's ``P`` counts as symmetric when ``||P - P^T||_F <= RICCATI_SYMMETRY_RTOL * max(1, ||P||_F)``.

Bounds the asymmetry the DARE and the game-DARE checks accept before they symmetrize ``P``."""

RICCATI_PSD_RTOL = 1e-8
"""A Riccati solution ``P`` counts as positive semidefinite when its smallest eigenvalue is at least
``-RICCATI_PSD_RTOL * max(1, ||P||_F)``.

Bounds the negative rounding the DARE and the game-DARE checks accept, on the solver's ``P`` and on the
Newton-refined one."""

RICCATI_RESIDUAL_RTOL = 1e-8
"""Largest relative residual (:func:`uavtrack.linalg.dare_residual`) of an accepted DARE or game-DARE solution."""

RICCATI_REFINE_RESIDUAL = 1e-12
"""Above this relative residual the solver's ``P`` (DARE or game DARE) gets Newton refinement steps."""

UNIT_CIRCLE_TOL = 1e-6
"""An eigenvalue counts as being on the unit circle when ``| |lambda| - 1 | <= UNIT_CIRCLE_TOL``."""

RANK_RTOL = 1e-9
"""Relative tolerance (to the largest singular value) of the rank tests."""

SYMMETRY_RTOL = 1e-10
"""Relative tolerance (to the matrix norm) of the symmetry check of weights."""

DEFINITENESS_RTOL = 1e-12
"""Relative tolerance (to the matrix norm) of the (semi)definiteness checks of weights."""

_TWO_PI = 2.0 * math.pi  # == 2.0 * np.pi, the period of wrap_angle

STANDARD_GRAVITY = 9.80665
"""Standard gravity g in m/s^2; the accelerometer reads the specific force ``(0, 0, -g)`` at rest, level."""


@overload
def wrap_angle(angle: float, closed: Literal["left", "right"] = "left") -> float: ...
@overload
def wrap_angle(angle: ArrayLike, closed: Literal["left", "right"] = "left") -> np.ndarray: ...
def wrap_angle(angle: ArrayLike, closed: Literal["left", "right"] = "left") -> np.ndarray | float:
    """Wrap angles to ``[-pi, pi)`` (default) or ``(-pi, pi]``; the package's one wrapping rule (docs/conventions.md).

    ``wrap(a) = (a + pi) mod 2 pi - pi`` with the floored ``mod`` of Python's ``%`` (the result has the
    sign of ``2 pi``; an angle a rounding step below ``-pi`` can still give ``+pi``). With ``closed="right"``
    a result of exactly ``-pi`` is reported as ``+pi``. NaN stays NaN, ``±inf`` gives NaN.

    Parameters
    ----------
    angle : float or array_like
        Angles [rad], any shape. A Python ``float`` takes a ``math``-only path (for the control loops) and
        gives a ``float`` bit-identical to the array path; anything else goes through NumPy.
    closed : {"left", "right"}
        Which end of the interval is closed: ``"left"`` gives ``[-pi, pi)``, ``"right"`` gives ``(-pi, pi]``.

    Returns
    -------
    float or ndarray
        ``float`` for a ``float`` input, else an array (a NumPy scalar for a 0-d input) of ``angle``'s shape.

    Examples
    --------
    >>> wrap_angle(3.0 * math.pi / 2.0) == -math.pi / 2.0
    True
    >>> wrap_angle(math.pi), wrap_angle(math.pi, closed="right")
    (-3.141592653589793, 3.141592653589793)
    >>> wrap_angle(np.array([0.5, 7.0])).round(4)
    array([0.5   , 0.7168])
    """
    if closed not in ("left", "right"):
        raise InvalidValueError(f"closed must be 'left' or 'right'; got {closed!r}")
    if type(angle) is float:
        wrapped = (angle + math.pi) % _TWO_PI - math.pi
        return math.pi if closed == "right" and wrapped == -math.pi else wrapped
    wrapped_array = np.mod(np.asarray(angle, dtype=float) + np.pi, _TWO_PI) - np.pi
    if closed == "right":
        return np.where(wrapped_array == -np.pi, np.pi, wrapped_array)
    return wrapped_array


def rotation_body_to_ned(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R_nb(q)`` (body FRD to NED) of unit quaternions ``(..., 4)`` -> ``(..., 3, 3)``.

    Hamilton convention, scalar first: ``v_n = q ⊗ (0, v_b) ⊗ q*`` (docs/conventions.md). ``R_bn = R_nbᵀ`` is
    the thesis' ``T_BE(q)``, "earth to body".
    """
    q = np.asarray(q_wxyz, dtype=float)
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def euler_to_quaternion(phi: np.ndarray | float, theta: np.ndarray | float, psi: np.ndarray | float) -> np.ndarray:
    """Unit quaternion ``(..., 4)`` of ZYX Euler angles: ``R_nb = Rz(psi) Ry(theta) Rx(phi)``."""
    cr, sr = np.cos(np.asarray(phi, dtype=float) / 2), np.sin(np.asarray(phi, dtype=float) / 2)
    cp, sp = np.cos(np.asarray(theta, dtype=float) / 2), np.sin(np.asarray(theta, dtype=float) / 2)
    cy, sy = np.cos(np.asarray(psi, dtype=float) / 2), np.sin(np.asarray(psi, dtype=float) / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def quaternion_to_euler(q_wxyz: np.ndarray) -> np.ndarray:
    """ZYX Euler angles ``(..., 3)`` = ``(phi, theta, psi)`` of quaternions ``(..., 4)`` (docs/conventions.md).

    ``psi`` lies in ``(-pi, pi]``; ``theta = asin(clip(2 (q0 q2 - q1 q3)))``. At ``theta = ±90°`` (gimbal
    lock) ``phi`` is reported as 0 and the rotation about the vertical goes into ``psi``.
    """
    q = np.asarray(q_wxyz, dtype=float)
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    sine = 2 * (q0 * q2 - q1 * q3)
    phi = np.arctan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
    theta = np.arcsin(np.clip(sine, -1.0, 1.0))
    psi = np.arctan2(2 * (q0 * q3 + q1 * q2), q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3)
    # gimbal lock: only psi -/+ phi is defined; report phi = 0 and put the rotation in psi
    locked = np.abs(sine) >= 1.0 - 1e-12
    if np.any(locked):
        phi = np.where(locked, 0.0, phi)
        psi = np.where(locked, wrap_angle(-2.0 * np.sign(sine) * np.arctan2(q1, q0)), psi)
    return np.stack([phi, theta, psi], axis=-1)


def quaternion_multiply(p_wxyz: np.ndarray, q_wxyz: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q`` of quaternions ``(..., 4)``, scalar first."""
    p = np.asarray(p_wxyz, dtype=float)
    q = np.asarray(q_wxyz, dtype=float)
    p0, p1, p2, p3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
            p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
            p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
        ],
        axis=-1,
    )
