"""Quaternion and measurement kernels of the attitude EKF (thesis Section 4.3, eqs. 4.7-4.16).

See docs/theory/attitude-filters.md and docs/conventions.md (quaternion order, frames).

The kernels are written once, in the subset of NumPy that numba compiles. :func:`build_kernels` turns
the same source into a plain NumPy backend (``jit`` = identity) or a compiled one (``jit`` =
``numba.njit``), so both backends run identical arithmetic. Shapes are those of one filter: a quaternion
is ``(4,)`` scalar first, vectors are ``(3,)``.

The module-level names (``heun_step``, ``h_vector``, ...) are the NumPy backend.

Examples
--------
One second at a constant 1 rad/s yaw rate in 50 Heun steps from the identity: each step falls short of the
exact rotation by about ``(|ω| dt)³ / 48`` rad, so the yaw ends about 5e-4° below 1 rad (57.2958°).

>>> import numpy as np
>>> from uavtrack.estimation.attitude.kernels import heun_step
>>> q, w = np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
>>> for _ in range(50):
...     q, Phi, G = heun_step(q, w, w, 0.02)
...     q = q / np.linalg.norm(q)
>>> Phi.shape, G.shape
((4, 4), (4, 3))
>>> round(float(np.degrees(2.0 * np.arctan2(q[3], q[0]))), 3)
57.295
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np

__all__ = [
    "KERNELS",
    "build_kernels",
    "course",
    "euler_of",
    "h_gravity",
    "h_vector",
    "h_yaw",
    "heun_step",
    "omega_matrix",
    "quaternion_of_euler",
    "rotation_ned_to_body",
    "xi_matrix",
]


_EYE4 = np.eye(4)


def _identity(function: Callable[..., Any]) -> Callable[..., Any]:
    return function


def build_kernels(jit: Callable[[Callable[..., Any]], Callable[..., Any]] = _identity) -> SimpleNamespace:
    """Build the kernels with ``jit`` applied to each (identity: NumPy backend; ``numba.njit``: compiled)."""

    @jit
    def omega_matrix(w: np.ndarray) -> np.ndarray:
        """Ω(ω) with ``q̇ = ½ Ω(ω) q`` (thesis eq. 4.7); ``Ω(ω) q = q ⊗ (0, ω)``."""
        wx, wy, wz = w[0], w[1], w[2]
        out = np.empty((4, 4))
        out[0, 0], out[0, 1], out[0, 2], out[0, 3] = 0.0, -wx, -wy, -wz
        out[1, 0], out[1, 1], out[1, 2], out[1, 3] = wx, 0.0, wz, -wy
        out[2, 0], out[2, 1], out[2, 2], out[2, 3] = wy, -wz, 0.0, wx
        out[3, 0], out[3, 1], out[3, 2], out[3, 3] = wz, wy, -wx, 0.0
        return out

    @jit
    def xi_matrix(q: np.ndarray) -> np.ndarray:
        """Ξ(q) (4×3) with ``Ω(ω) q = Ξ(q) ω`` (thesis eq. 4.9)."""
        q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
        out = np.empty((4, 3))
        out[0, 0], out[0, 1], out[0, 2] = -q1, -q2, -q3
        out[1, 0], out[1, 1], out[1, 2] = q0, -q3, q2
        out[2, 0], out[2, 1], out[2, 2] = q3, q0, -q1
        out[3, 0], out[3, 1], out[3, 2] = -q2, q1, q0
        return out

    @jit
    def heun_step(q: np.ndarray, w_k: np.ndarray, w_k1: np.ndarray, dt: float) -> tuple[Any, Any, Any]:
        """Closed-form Heun (trapezoidal) step of the quaternion kinematics (thesis eqs. 4.8-4.9, 4.11).

        Solves ``(I − aΩ(ω_{k+1})) q_{k+1} = (I + aΩ(ω_k)) q_k`` with ``a = dt/4`` in closed form,
        ``q_{k+1} = (I + aΩ(ω_{k+1}))(I + aΩ(ω_k)) q_k / (1 + a²|ω_{k+1}|²)``.

        Returns
        -------
        q_next : (4,) array, not normalized
        Phi : (4, 4) array, ``∂q_{k+1}/∂q_k``
        G : (4, 3) array, ``∂q_{k+1}/∂b = ∂q_{k+1}/∂n`` (the rate error held over the step)
        """
        a = 0.25 * dt
        n1 = w_k1[0] * w_k1[0] + w_k1[1] * w_k1[1] + w_k1[2] * w_k1[2]
        scale = 1.0 / (1.0 + a * a * n1)
        eye = _EYE4
        plus_k1 = eye + a * omega_matrix(w_k1)
        plus_k = eye + a * omega_matrix(w_k)
        inverse_k1 = plus_k1 * scale
        Phi = inverse_k1 @ plus_k
        q_next = Phi @ q
        G = -a * (inverse_k1 @ (xi_matrix(q) + xi_matrix(q_next)))
        return q_next, Phi, G

    @jit
    def quaternion_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Hamilton product ``p ⊗ q`` (scalar first)."""
        out = np.empty(4)
        out[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
        out[1] = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]
        out[2] = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]
        out[3] = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]
        return out

    @jit
    def quaternion_conjugate(q: np.ndarray) -> np.ndarray:
        """``q*``."""
        out = np.empty(4)
        out[0], out[1], out[2], out[3] = q[0], -q[1], -q[2], -q[3]
        return out

    @jit
    def rotation_ned_to_body(q: np.ndarray) -> np.ndarray:
        """``R_bn(q) = R_nb(q)ᵀ``, the thesis' ``T_BE(q)`` (eq. 4.12; docs/conventions.md)."""
        q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
        out = np.empty((3, 3))
        out[0, 0] = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
        out[1, 0] = 2.0 * (q1 * q2 - q0 * q3)
        out[2, 0] = 2.0 * (q1 * q3 + q0 * q2)
        out[0, 1] = 2.0 * (q1 * q2 + q0 * q3)
        out[1, 1] = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
        out[2, 1] = 2.0 * (q2 * q3 - q0 * q1)
        out[0, 2] = 2.0 * (q1 * q3 - q0 * q2)
        out[1, 2] = 2.0 * (q2 * q3 + q0 * q1)
        out[2, 2] = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
        return out

    @jit
    def h_vector(q: np.ndarray, m: np.ndarray) -> tuple[Any, Any]:
        """Body-frame prediction ``h = R_bn(q) m`` of a NED unit vector and ``H_q = ∂h/∂q`` (thesis eq. 4.12).

        ``H_q = 2 [ s m − v×m | (v·m) I + v mᵀ − m vᵀ + s [m]× ]`` with ``s = q0``, ``v = (q1, q2, q3)``.
        """
        s, v0, v1, v2 = q[0], q[1], q[2], q[3]
        m0, m1, m2 = m[0], m[1], m[2]
        h = rotation_ned_to_body(q) @ m
        vm = v0 * m0 + v1 * m1 + v2 * m2
        H = np.empty((3, 4))
        H[0, 0] = 2.0 * (s * m0 - (v1 * m2 - v2 * m1))
        H[1, 0] = 2.0 * (s * m1 - (v2 * m0 - v0 * m2))
        H[2, 0] = 2.0 * (s * m2 - (v0 * m1 - v1 * m0))
        H[0, 1] = 2.0 * (vm + v0 * m0 - m0 * v0)
        H[0, 2] = 2.0 * (v0 * m1 - m0 * v1 - s * m2)
        H[0, 3] = 2.0 * (v0 * m2 - m0 * v2 + s * m1)
        H[1, 1] = 2.0 * (v1 * m0 - m1 * v0 + s * m2)
        H[1, 2] = 2.0 * (vm + v1 * m1 - m1 * v1)
        H[1, 3] = 2.0 * (v1 * m2 - m1 * v2 - s * m0)
        H[2, 1] = 2.0 * (v2 * m0 - m2 * v0 - s * m1)
        H[2, 2] = 2.0 * (v2 * m1 - m2 * v1 + s * m0)
        H[2, 3] = 2.0 * (vm + v2 * m2 - m2 * v2)
        return h, H

    @jit
    def h_gravity(q: np.ndarray) -> tuple[Any, Any]:
        """Gravity direction in body axes ``R_bn(q) e3`` and its Jacobian (thesis eq. 4.13)."""
        e3 = np.zeros(3)
        e3[2] = 1.0
        return h_vector(q, e3)

    @jit
    def h_yaw(q: np.ndarray) -> tuple[float, Any]:
        """Yaw ``ψ(q) = atan2(s_ψ, c_ψ)`` and ``∂ψ/∂q`` (4,) (thesis eq. 4.14)."""
        q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
        s_psi = 2.0 * (q1 * q2 + q0 * q3)
        c_psi = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
        denominator = s_psi * s_psi + c_psi * c_psi
        H = np.empty(4)
        H[0] = (c_psi * 2.0 * q3 - s_psi * 2.0 * q0) / denominator
        H[1] = (c_psi * 2.0 * q2 - s_psi * 2.0 * q1) / denominator
        H[2] = (c_psi * 2.0 * q1 + s_psi * 2.0 * q2) / denominator
        H[3] = (c_psi * 2.0 * q0 + s_psi * 2.0 * q3) / denominator
        return math.atan2(s_psi, c_psi), H

    @jit
    def course(v_north: float, v_east: float, wind_speed: float, wind_to: float) -> tuple[float, float, Any]:
        """Air-relative course ``χ = atan2(v_E − w_E, v_N − w_N)`` (thesis eq. 4.16), ``|d|`` and ``J_w``.

        ``J_w = ∂χ/∂(V_W, ψ_W)`` (thesis eq. 4.16); ``wind_to`` is the direction the air moves toward.
        """
        cw, sw = math.cos(wind_to), math.sin(wind_to)
        d_north = v_north - wind_speed * cw
        d_east = v_east - wind_speed * sw
        d2 = d_north * d_north + d_east * d_east
        J = np.zeros(2)
        if d2 > 0.0:
            J[0] = (d_east * cw - d_north * sw) / d2
            J[1] = -wind_speed * (d_east * sw + d_north * cw) / d2
        return math.atan2(d_east, d_north), math.sqrt(d2), J

    @jit
    def wrap(angle: float) -> float:
        """``(a + π) mod 2π − π`` in ``[-π, π)``: the compiled twin of :func:`uavtrack.conventions.wrap_angle`.

        numba cannot compile the generic ``wrap_angle`` (it dispatches on the input type), so the kernels keep
        this copy of its ``float`` path; the tests hold the two bit-identical (±π, multiples of π, large
        angles, NaN).
        """
        return (angle + math.pi) % (2.0 * math.pi) - math.pi

    @jit
    def euler_of(q: np.ndarray) -> np.ndarray:
        """ZYX Euler angles ``(φ, θ, ψ)`` of a unit quaternion (docs/conventions.md)."""
        q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
        out = np.empty(3)
        sine = 2.0 * (q0 * q2 - q1 * q3)
        if abs(sine) >= 1.0 - 1e-12:
            # gimbal lock: only ψ ∓ φ is defined; report φ = 0 and put the rotation in ψ
            out[0] = 0.0
            out[1] = math.copysign(0.5 * math.pi, sine)
            out[2] = wrap(-2.0 * math.copysign(1.0, sine) * math.atan2(q1, q0))
            return out
        out[0] = math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
        out[1] = math.asin(sine)
        out[2] = math.atan2(2.0 * (q0 * q3 + q1 * q2), q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3)
        return out

    @jit
    def quaternion_of_euler(phi: float, theta: float, psi: float) -> np.ndarray:
        """Unit quaternion of ZYX Euler angles, ``R_nb = Rz(ψ) Ry(θ) Rx(φ)``."""
        cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
        cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
        cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
        out = np.empty(4)
        out[0] = cr * cp * cy + sr * sp * sy
        out[1] = sr * cp * cy - cr * sp * sy
        out[2] = cr * sp * cy + sr * cp * sy
        out[3] = cr * cp * sy - sr * sp * cy
        return out

    @jit
    def level_heading(m: np.ndarray, phi: float, theta: float) -> float:
        """Magnetic heading ``atan2(−m_Ly, m_Lx)`` of a body field levelled with ``φ``, ``θ`` (thesis eq. 4.5)."""
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        m_lx = m[0] * ct + m[1] * sf * st + m[2] * cf * st
        m_ly = m[1] * cf - m[2] * sf
        return math.atan2(-m_ly, m_lx)

    @jit
    def inverse_small(S: np.ndarray) -> np.ndarray:
        """Inverse of a 1×1 or 3×3 innovation covariance by cofactors (no LAPACK call per update)."""
        n = S.shape[0]
        out = np.empty((n, n))
        if n == 1:
            out[0, 0] = 1.0 / S[0, 0]
            return out
        a, b, c = S[0, 0], S[0, 1], S[0, 2]
        d, e, f = S[1, 0], S[1, 1], S[1, 2]
        g, h, i = S[2, 0], S[2, 1], S[2, 2]
        c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * c00 + b * c01 + c * c02
        out[0, 0], out[1, 0], out[2, 0] = c00 / det, c01 / det, c02 / det
        out[0, 1], out[1, 1], out[2, 1] = (c * h - b * i) / det, (a * i - c * g) / det, (b * g - a * h) / det
        out[0, 2], out[1, 2], out[2, 2] = (b * f - c * e) / det, (c * d - a * f) / det, (a * e - b * d) / det
        return out

    return SimpleNamespace(
        omega_matrix=omega_matrix,
        xi_matrix=xi_matrix,
        heun_step=heun_step,
        rotation_ned_to_body=rotation_ned_to_body,
        quaternion_product=quaternion_product,
        quaternion_conjugate=quaternion_conjugate,
        h_vector=h_vector,
        h_gravity=h_gravity,
        h_yaw=h_yaw,
        course=course,
        euler_of=euler_of,
        quaternion_of_euler=quaternion_of_euler,
        level_heading=level_heading,
        wrap=wrap,
        inverse_small=inverse_small,
    )


KERNELS = build_kernels()
"""The NumPy backend of the kernels."""

omega_matrix = KERNELS.omega_matrix
xi_matrix = KERNELS.xi_matrix
heun_step = KERNELS.heun_step
rotation_ned_to_body = KERNELS.rotation_ned_to_body
h_vector = KERNELS.h_vector
h_gravity = KERNELS.h_gravity
h_yaw = KERNELS.h_yaw
course = KERNELS.course
euler_of = KERNELS.euler_of
quaternion_of_euler = KERNELS.quaternion_of_euler
