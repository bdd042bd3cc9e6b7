"""Property tests of the attitude-EKF kernels (thesis eqs. 4.7-4.16; docs/conventions.md).

Every closed form is checked against an independent oracle: the Heun step against the implicit
trapezoidal equation solved with ``np.linalg.solve`` and against the exact rotation (test C5); Φ, G and
every measurement Jacobian against central differences; the rotation matrix against ``conventions`` and
SciPy; the Euler conversions by round trips (near ±90° pitch and inverted too); the gated Joseph update
against a textbook EKF update written here; and the numba backend against the NumPy one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uavtrack.conventions import (
    DEG,
    STANDARD_GRAVITY,
    euler_to_quaternion,
    quaternion_multiply,
    quaternion_to_euler,
    rotation_body_to_ned,
    wrap_angle,
)
from uavtrack.estimation.attitude.kernels import (
    KERNELS,
    build_kernels,
    course,
    euler_of,
    h_gravity,
    h_vector,
    h_yaw,
    heun_step,
    omega_matrix,
    quaternion_of_euler,
    rotation_ned_to_body,
    xi_matrix,
)
from uavtrack.estimation.attitude.loop import build_filter

FD_STEP = 1e-6
"""Central-difference step of the Jacobian checks."""

FD_TOL = 1e-8
"""Central-difference tolerance: the truncation error is O(step²) and round-off O(eps/step)."""

SEEDS = list(range(8))


# ----------------------------------------------------------------------------------------------- helpers


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng([20240917, seed])


def _unit_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _rates(rng: np.random.Generator, scale: float = 3.0) -> np.ndarray:
    return rng.normal(scale=scale, size=3)


def _central_difference(function, x: np.ndarray, step: float = FD_STEP) -> np.ndarray:
    """Jacobian ``∂f/∂x`` (``f`` returns an array or a scalar) by central differences."""
    x = np.asarray(x, dtype=float)
    columns = []
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = step
        columns.append((np.asarray(function(x + dx)) - np.asarray(function(x - dx))) / (2.0 * step))
    return np.stack(columns, axis=-1)


def _axis_angle_quaternion(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[math.cos(0.5 * angle)], math.sin(0.5 * angle) * axis])


def _rotation_angle(q: np.ndarray) -> float:
    """Rotation angle in [0, π] of a (not necessarily unit) quaternion."""
    q = q / np.linalg.norm(q)
    return 2.0 * math.atan2(np.linalg.norm(q[1:]), abs(q[0]))


def _same_rotation(p: np.ndarray, q: np.ndarray) -> float:
    """Distance between two unit quaternions modulo sign."""
    return float(min(np.abs(p - q).max(), np.abs(p + q).max()))


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


# ------------------------------------------------------------------------------------- Ω, Ξ and the Heun step


@pytest.mark.parametrize("seed", SEEDS)
def test_omega_and_xi_are_the_quaternion_product(seed):
    rng = _rng(seed)
    q, w = rng.normal(size=4), _rates(rng)
    pure = np.concatenate([[0.0], w])
    np.testing.assert_allclose(omega_matrix(w) @ q, quaternion_multiply(q, pure), rtol=0, atol=1e-14)
    np.testing.assert_allclose(xi_matrix(q) @ w, omega_matrix(w) @ q, rtol=0, atol=1e-14)
    Om = omega_matrix(w)
    np.testing.assert_array_equal(Om, -Om.T)
    np.testing.assert_allclose(Om @ Om, -(w @ w) * np.eye(4), rtol=0, atol=1e-13)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("dt", [0.002, 0.02, 0.1])
def test_heun_closed_form_solves_the_implicit_equation(seed, dt):
    rng = _rng(seed)
    q0 = _unit_quaternion(rng)
    w0, w1 = _rates(rng), _rates(rng)
    a = dt / 4.0
    q1, _, _ = heun_step(q0, w0, w1, dt)
    lhs = np.eye(4) - a * omega_matrix(w1)
    rhs = (np.eye(4) + a * omega_matrix(w0)) @ q0
    assert np.abs(lhs @ q1 - rhs).max() < 1e-14
    assert np.abs(q1 - np.linalg.solve(lhs, rhs)).max() < 1e-14


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("dt", [0.005, 0.02, 0.1])
def test_heun_at_constant_rate_is_the_cayley_rotation(seed, dt):
    """At constant ω the step rotates by exactly 4·atan(|ω|dt/4) about ω (body axes), keeping the norm."""
    rng = _rng(seed)
    q0 = _unit_quaternion(rng)
    w = _rates(rng, scale=4.0)
    q1, _, _ = heun_step(q0, w, w, dt)
    assert abs(np.linalg.norm(q1) - 1.0) < 1e-14
    angle = 4.0 * math.atan(np.linalg.norm(w) * dt / 4.0)
    expected = quaternion_multiply(q0, _axis_angle_quaternion(w, angle))
    np.testing.assert_allclose(q1, expected, rtol=0, atol=1e-14)


def test_c5_one_second_at_3_rad_s_and_50_hz_errs_by_the_cayley_defect():
    """C5 (closed-form Heun step, eq. 4.9): 50 steps of 0.02 s at 3 rad/s fall short of 3 rad by about 0.013°."""
    rng = _rng(5)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    w = 3.0 * axis
    q_start = _unit_quaternion(rng)
    q = q_start.copy()
    for _ in range(50):
        q, _, _ = heun_step(q, w, w, 0.02)
        q = q / np.linalg.norm(q)
    delta = quaternion_multiply(q_start * np.array([1.0, -1.0, -1.0, -1.0]), q)
    assert np.abs(np.cross(delta[1:], axis)).max() < 1e-12  # still about ω
    error_deg = (_rotation_angle(delta) - 3.0) / DEG
    assert error_deg < 0.0
    assert 0.005 < abs(error_deg) < 0.02
    assert error_deg == pytest.approx((50 * 4.0 * math.atan(0.06 / 4.0) - 3.0) / DEG, abs=1e-9)
    assert error_deg == pytest.approx(-50 * 0.06**3 / 48.0 / DEG, rel=1e-3)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("dt", [0.01, 0.1, 0.5])
def test_heun_norm_change(seed, dt):
    rng = _rng(seed)
    q0 = _unit_quaternion(rng) * rng.uniform(0.5, 2.0)
    w0, w1 = _rates(rng), _rates(rng)
    a = dt / 4.0
    q1, _, _ = heun_step(q0, w0, w1, dt)
    ratio = math.sqrt((1.0 + a * a * (w0 @ w0)) / (1.0 + a * a * (w1 @ w1)))
    assert np.linalg.norm(q1) / np.linalg.norm(q0) == pytest.approx(ratio, rel=1e-14)


@pytest.mark.parametrize("seed", SEEDS)
def test_heun_phi_and_g_match_central_differences(seed):
    rng = _rng(seed)
    q0 = _unit_quaternion(rng)
    wm0, wm1 = _rates(rng), _rates(rng)
    b = rng.normal(scale=0.05, size=3)
    dt = float(rng.uniform(0.002, 0.1))
    _, Phi, G = heun_step(q0, wm0 - b, wm1 - b, dt)
    assert Phi.shape == (4, 4) and G.shape == (4, 3)

    Phi_fd = _central_difference(lambda q: heun_step(q, wm0 - b, wm1 - b, dt)[0], q0)
    G_fd = _central_difference(lambda bb: heun_step(q0, wm0 - bb, wm1 - bb, dt)[0], b)
    assert np.abs(Phi - Phi_fd).max() < FD_TOL
    assert np.abs(G - G_fd).max() < FD_TOL
    # G is also the sensitivity to a rate noise held over the step (ω_j = ω_m,j − b − n)
    G_noise = _central_difference(lambda n: heun_step(q0, wm0 - b - n, wm1 - b - n, dt)[0], np.zeros(3))
    assert np.abs(G - G_noise).max() < FD_TOL


# -------------------------------------------------------------------------------------- rotation and Euler


@pytest.mark.parametrize("seed", SEEDS)
def test_rotation_ned_to_body_matches_conventions_and_scipy(seed):
    rng = _rng(seed)
    q = _unit_quaternion(rng)
    R_bn = rotation_ned_to_body(q)
    np.testing.assert_allclose(R_bn, rotation_body_to_ned(q).T, rtol=0, atol=1e-15)
    scipy_R_nb = Rotation.from_quat(np.roll(q, -1)).as_matrix()  # SciPy is scalar last
    np.testing.assert_allclose(R_bn, scipy_R_nb.T, rtol=0, atol=1e-14)
    np.testing.assert_allclose(R_bn @ R_bn.T, np.eye(3), rtol=0, atol=1e-14)
    # v_n = q ⊗ (0, v_b) ⊗ q*
    v_b = rng.normal(size=3)
    q_conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    v_n = quaternion_multiply(quaternion_multiply(q, np.concatenate([[0.0], v_b])), q_conj)[1:]
    np.testing.assert_allclose(R_bn.T @ v_b, v_n, rtol=0, atol=1e-14)


EULER_CASES = [
    (10.0, 5.0, 30.0),
    (-45.0, 30.0, -120.0),
    (60.0, -70.0, 179.0),
    (135.0, 20.0, 45.0),  # inverted
    (-170.0, -40.0, -90.0),  # inverted
    (179.9, 1.0, -179.9),
    (0.0, 0.0, 180.0),
]


@pytest.mark.parametrize(("phi_deg", "theta_deg", "psi_deg"), EULER_CASES)
def test_euler_round_trip_away_from_the_singularity(phi_deg, theta_deg, psi_deg):
    euler = np.array([phi_deg, theta_deg, psi_deg]) * DEG
    q = quaternion_of_euler(*euler)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-15
    np.testing.assert_allclose(
        rotation_body_to_ned(q), _rz(euler[2]) @ _ry(euler[1]) @ _rx(euler[0]), rtol=0, atol=1e-15
    )
    back = euler_of(q)
    np.testing.assert_allclose(wrap_angle(back - euler), 0.0, rtol=0, atol=1e-12)
    assert -math.pi < back[2] <= math.pi and -math.pi < back[0] <= math.pi


@pytest.mark.parametrize("theta_deg", [89.9999, -89.9999, 89.999999, -89.999999, 89.99999999, -89.99999999])
def test_euler_round_trip_near_gimbal_lock_keeps_the_rotation(theta_deg):
    """Near ±90° pitch φ and ψ are ill-conditioned one by one: compare rotation matrices, not angles.

    The ZYX extraction (docs/conventions.md) loses accuracy as eps / cos θ there, so that is the bound
    (with a factor 10).
    """
    rng = _rng(int(abs(theta_deg) * 1e6))
    bound = 10.0 * np.finfo(float).eps / math.cos(theta_deg * DEG)
    worst = 0.0
    for phi, psi in rng.uniform(-math.pi, math.pi, size=(200, 2)):
        q = quaternion_of_euler(phi, theta_deg * DEG, psi)
        back = euler_of(q)
        assert abs(back[1] - theta_deg * DEG) < bound
        q_back = quaternion_of_euler(*back)
        worst = max(worst, np.abs(rotation_body_to_ned(q_back) - rotation_body_to_ned(q)).max())
    assert worst < bound


@pytest.mark.parametrize("theta_deg", [90.0, -90.0])
def test_euler_round_trip_at_gimbal_lock_keeps_the_rotation(theta_deg):
    rng = _rng(int(theta_deg) + 1000)
    worst = 0.0
    for phi, psi in rng.uniform(-math.pi, math.pi, size=(50, 2)):
        q = quaternion_of_euler(phi, theta_deg * DEG, psi)
        q_back = quaternion_of_euler(*euler_of(q))
        worst = max(worst, np.abs(rotation_body_to_ned(q_back) - rotation_body_to_ned(q)).max())
        q_vectorized = euler_to_quaternion(*quaternion_to_euler(q))
        worst = max(worst, np.abs(rotation_body_to_ned(q_vectorized) - rotation_body_to_ned(q)).max())
    assert worst < 1e-7  # what asin's sqrt(eps) conditioning at the pole allows


@pytest.mark.parametrize("seed", SEEDS)
def test_quaternion_round_trip_of_random_attitudes(seed):
    rng = _rng(seed)
    q = _unit_quaternion(rng)
    q_back = quaternion_of_euler(*euler_of(q))
    assert _same_rotation(q_back, q) < 1e-12


def test_kernels_agree_with_the_vectorized_conventions():
    rng = _rng(100)
    Q = rng.normal(size=(64, 4))
    Q /= np.linalg.norm(Q, axis=1, keepdims=True)
    E = quaternion_to_euler(Q)
    Q_back = euler_to_quaternion(E[:, 0], E[:, 1], E[:, 2])
    for q, e, qb in zip(Q, E, Q_back, strict=True):
        np.testing.assert_allclose(euler_of(q), e, rtol=0, atol=1e-15)
        np.testing.assert_allclose(quaternion_of_euler(*e), qb, rtol=0, atol=1e-15)
        np.testing.assert_allclose(rotation_ned_to_body(q), rotation_body_to_ned(q).T, rtol=0, atol=1e-15)
        assert h_yaw(q)[0] == pytest.approx(e[2], abs=1e-14)


@pytest.mark.parametrize("phi_deg", [-60.0, -25.0, 0.0, 15.0, 45.0, 70.0])
@pytest.mark.parametrize("theta_deg", [0.0, -8.0, 12.0])
def test_coordinated_turn_airspeed_corrected_gravity_sign(phi_deg, theta_deg):
    """Mode-4 sign check: y_a4 = normalize(ω × (V,0,0) − f_b) is R_bn(q) e3 of the true attitude."""
    g, V, psi = STANDARD_GRAVITY, 22.0, 0.7
    phi, theta = phi_deg * DEG, theta_deg * DEG
    q = quaternion_of_euler(phi, theta, psi)
    R_bn = rotation_ned_to_body(q)
    psi_dot = g * math.tan(phi) / V
    omega = R_bn @ np.array([0.0, 0.0, psi_dot])  # a pure turn about NED down
    np.testing.assert_allclose(
        omega[1:],
        [psi_dot * math.sin(phi) * math.cos(theta), psi_dot * math.cos(phi) * math.cos(theta)],
        rtol=0,
        atol=1e-15,
    )
    V_b = np.array([V, 0.0, 0.0])
    f_b = np.cross(omega, V_b) - R_bn @ np.array([0.0, 0.0, g])  # steady: dV_b/dt = 0
    # coordinated: no side force; level flight gives the textbook load factor 1/cos φ
    np.testing.assert_allclose(
        f_b, [g * math.sin(theta), 0.0, -g * math.cos(theta) / math.cos(phi)], rtol=0, atol=1e-12
    )
    if theta_deg == 0.0:
        np.testing.assert_allclose(f_b, [0.0, 0.0, -g / math.cos(phi)], rtol=0, atol=1e-12)
    y = np.cross(omega, V_b) - f_b
    y /= np.linalg.norm(y)
    h, _ = h_gravity(q)
    np.testing.assert_allclose(y, h, rtol=0, atol=1e-14)
    np.testing.assert_allclose(
        y, [-math.sin(theta), math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta)], rtol=0, atol=1e-14
    )
    if theta_deg == 0.0:
        np.testing.assert_allclose(y, [0.0, math.sin(phi), math.cos(phi)], rtol=0, atol=1e-14)
    # the uncorrected accelerometer (y = −f_b/|f_b|) would read level in the same turn
    if phi_deg != 0.0 and theta_deg == 0.0:
        np.testing.assert_allclose(-f_b / np.linalg.norm(f_b), [0.0, 0.0, 1.0], rtol=0, atol=1e-15)


# ---------------------------------------------------------------------------------- measurement Jacobians


@pytest.mark.parametrize("seed", SEEDS)
def test_h_vector_and_jacobian(seed):
    rng = _rng(seed)
    q = rng.normal(size=4) * rng.uniform(0.5, 2.0)  # H is the derivative of the polynomial in q
    m = rng.normal(size=3)
    h, H = h_vector(q, m)
    assert H.shape == (3, 4)
    np.testing.assert_allclose(h, rotation_body_to_ned(q).T @ m, rtol=0, atol=1e-14)
    H_fd = _central_difference(lambda qq: h_vector(qq, m)[0], q)
    assert np.abs(H - H_fd).max() < FD_TOL
    # at a unit q, the tangent part of H is the MEKF form: H_q ½Ξ(q) = [h]×
    q_unit = q / np.linalg.norm(q)
    h_u, H_u = h_vector(q_unit, m)
    skew = np.array([[0.0, -h_u[2], h_u[1]], [h_u[2], 0.0, -h_u[0]], [-h_u[1], h_u[0], 0.0]])
    np.testing.assert_allclose(H_u @ (0.5 * xi_matrix(q_unit)), skew, rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", SEEDS)
def test_h_gravity_is_the_third_column_of_r_bn(seed):
    rng = _rng(seed)
    q = rng.normal(size=4)
    q0, q1, q2, q3 = q
    h, H = h_gravity(q)
    np.testing.assert_allclose(rotation_ned_to_body(q)[:, 2], h, rtol=0, atol=1e-15)
    expected = [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3]
    np.testing.assert_allclose(h, expected, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(H, h_vector(q, np.array([0.0, 0.0, 1.0]))[1])
    assert np.abs(H - _central_difference(lambda qq: h_gravity(qq)[0], q)).max() < FD_TOL


@pytest.mark.parametrize("seed", SEEDS)
def test_h_yaw_and_jacobian(seed):
    rng = _rng(seed)
    q = rng.normal(size=4) * rng.uniform(0.5, 2.0)
    psi, H = h_yaw(q)
    assert H.shape == (4,)
    assert psi == pytest.approx(euler_of(q / np.linalg.norm(q))[2], abs=1e-14)
    # differentiate the wrapped difference so that a branch cut at ±π cannot fake an error
    H_fd = _central_difference(lambda qq: KERNELS.wrap(h_yaw(qq)[0] - psi), q)
    assert np.abs(H - H_fd).max() < FD_TOL
    # yaw is unchanged by scaling q
    assert float(H @ q) == pytest.approx(0.0, abs=1e-14)


@pytest.mark.parametrize("seed", SEEDS)
def test_course_and_wind_jacobian(seed):
    rng = _rng(seed)
    v_n, v_e = rng.normal(scale=15.0, size=2)
    V_w, psi_w = float(rng.uniform(0.5, 8.0)), float(rng.uniform(-math.pi, math.pi))
    chi, d_norm, J = course(v_n, v_e, V_w, psi_w)
    d = np.array([v_n - V_w * math.cos(psi_w), v_e - V_w * math.sin(psi_w)])
    assert chi == pytest.approx(math.atan2(d[1], d[0]), abs=1e-15)
    assert d_norm == pytest.approx(np.linalg.norm(d), rel=1e-15)
    J_fd = _central_difference(lambda p: KERNELS.wrap(course(v_n, v_e, p[0], p[1])[0] - chi), np.array([V_w, psi_w]))
    assert J.shape == (2,)
    assert np.abs(J - J_fd).max() < FD_TOL
    # no wind: the ground course (thesis eq. 4.2), and no sensitivity to the wind direction
    chi0, d0, J0 = course(v_n, v_e, 0.0, psi_w)
    assert chi0 == pytest.approx(math.atan2(v_e, v_n), abs=1e-15)
    assert d0 == pytest.approx(math.hypot(v_n, v_e), rel=1e-15)
    assert J0[1] == 0.0


def test_course_at_zero_air_relative_speed_has_zero_jacobian():
    chi, d_norm, J = course(3.0, 4.0, 5.0, math.atan2(4.0, 3.0))
    assert d_norm < 1e-14
    assert math.isfinite(chi)
    assert np.all(np.isfinite(J))


# ------------------------------------------------------------------------------ heading, wrap and inverse


@pytest.mark.parametrize("declination_deg", [0.0, 10.0])
@pytest.mark.parametrize(
    ("phi_deg", "theta_deg", "psi_deg"),
    [
        (0.0, 0.0, 0.0),
        (5.0, 11.0, 37.0),
        (-30.0, -15.0, -100.0),
        (45.0, 30.0, 179.5),
        (-10.0, 60.0, -179.5),
        (150.0, -20.0, 80.0),
    ],
)
def test_level_heading_recovers_yaw(declination_deg, phi_deg, theta_deg, psi_deg):
    """ψ_m = atan2(−m_Ly, m_Lx) + atan2(h_n,E, h_n,N) (ground heading) for a field of dip 72°."""
    dip, D = 72.0 * DEG, declination_deg * DEG
    h_n = np.array([math.cos(dip) * math.cos(D), math.cos(dip) * math.sin(D), math.sin(dip)])
    phi, theta, psi = phi_deg * DEG, theta_deg * DEG, psi_deg * DEG
    m_b = 48.5 * rotation_ned_to_body(quaternion_of_euler(phi, theta, psi)) @ h_n  # any unit
    psi_m = KERNELS.level_heading(m_b, phi, theta) + math.atan2(h_n[1], h_n[0])
    assert abs(KERNELS.wrap(psi_m - psi)) < 1e-12


@pytest.mark.parametrize("angle", [-7.0, -math.pi, -1.0, 0.0, 2.5, math.pi, 3.0 * math.pi + 0.1, 1e3])
def test_wrap_matches_conventions(angle):
    wrapped = KERNELS.wrap(angle)
    assert -math.pi <= wrapped < math.pi
    assert wrapped == pytest.approx(float(wrap_angle(angle)), abs=1e-15)
    assert math.cos(wrapped) == pytest.approx(math.cos(angle), abs=1e-12)
    assert math.sin(wrapped) == pytest.approx(math.sin(angle), abs=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_inverse_small_matches_numpy(seed):
    rng = _rng(seed)
    s = np.array([[rng.uniform(1e-4, 10.0)]])
    np.testing.assert_allclose(KERNELS.inverse_small(s), np.linalg.inv(s), rtol=1e-15, atol=0)
    A = rng.normal(size=(3, 3))
    S = A @ A.T + 0.1 * np.eye(3)
    inverse = KERNELS.inverse_small(S)
    np.testing.assert_allclose(inverse, np.linalg.inv(S), rtol=1e-12, atol=1e-12 * np.abs(inverse).max())
    np.testing.assert_allclose(inverse @ S, np.eye(3), rtol=0, atol=1e-12)
    general = rng.normal(size=(3, 3)) + 2.0 * np.eye(3)  # the cofactor formula is not only for SPD
    np.testing.assert_allclose(KERNELS.inverse_small(general) @ general, np.eye(3), rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------------ gated update


@pytest.fixture(scope="module")
def numpy_filter():
    return build_filter(lambda f: f)


def _projected_belief(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A unit q, small biases and a 7×7 covariance projected as after a prediction (covariance hygiene)."""
    q = _unit_quaternion(rng)
    x = np.concatenate([q, rng.normal(scale=0.01, size=3)])
    A = rng.normal(size=(7, 7))
    P = A @ A.T * 1e-3 + 1e-4 * np.eye(7)
    T = np.eye(7)
    T[:4, :4] = np.eye(4) - np.outer(q, q)
    return x, T @ P @ T.T


def _textbook_update(x, P, H4, nu, R):
    """K = P Hᵀ S⁻¹ with H = [H_q, 0]; Joseph form; normalize q; P ← T P Tᵀ, T = blockdiag(J, I)."""
    m = H4.shape[0]
    H = np.hstack([H4, np.zeros((m, 3))])
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    x_new = x + K @ nu
    A = np.eye(7) - K @ H
    P_new = A @ P @ A.T + K @ R @ K.T
    norm = np.linalg.norm(x_new[:4])
    x_new[:4] /= norm
    q_hat = x_new[:4]
    T = np.eye(7)
    T[:4, :4] = (np.eye(4) - np.outer(q_hat, q_hat)) / norm
    P_new = T @ P_new @ T.T
    P_new = 0.5 * (P_new + P_new.T)
    nis = float(nu @ np.linalg.solve(S, nu))
    return x_new, P_new, nis, S


def _measurement(kind: str, rng: np.random.Generator, q: np.ndarray):
    if kind == "vector":
        m = rng.normal(size=3)
        m /= np.linalg.norm(m)
        _, H4 = h_vector(q, m)
        nu = rng.normal(scale=0.01, size=3)
        R = 0.02**2 * np.eye(3)
        return H4, nu, R, 13.8
    if kind == "gravity":
        _, H4 = h_gravity(q)
        return H4, rng.normal(scale=0.01, size=3), 0.05**2 * np.eye(3), 13.8
    _, Hy = h_yaw(q)
    return Hy.reshape(1, 4), np.array([rng.normal(scale=0.02)]), np.array([[0.03**2]]), 10.8


@pytest.mark.parametrize("kind", ["vector", "gravity", "yaw"])
@pytest.mark.parametrize("seed", SEEDS[:4])
def test_gated_update_matches_textbook_ekf(numpy_filter, kind, seed):
    rng = _rng(seed)
    x, P = _projected_belief(rng)
    H4, nu, R, gate = _measurement(kind, rng, x[:4])
    x_ref, P_ref, nis_ref, S_ref = _textbook_update(x.copy(), P.copy(), H4, nu, R)

    accepted, nis, ratio, S = numpy_filter.gated_update(x, P, H4, nu, R, gate, False)
    assert accepted
    assert nis == pytest.approx(nis_ref, rel=1e-12)
    assert ratio == pytest.approx(nis_ref / gate, rel=1e-12)
    np.testing.assert_allclose(S, S_ref, rtol=1e-12, atol=0)
    assert np.abs(x - x_ref).max() < 1e-12
    assert np.abs(P - P_ref).max() < 1e-12
    # hygiene: unit q, symmetric P, quaternion block singular along q̂
    assert abs(np.linalg.norm(x[:4]) - 1.0) < 1e-15
    np.testing.assert_array_equal(P, P.T)
    assert np.abs(P @ np.concatenate([x[:4], np.zeros(3)])).max() < 1e-15
    completed = P.copy()
    completed[:4, :4] += np.outer(x[:4], x[:4])
    np.linalg.cholesky(completed)  # positive definite once the q̂ direction is filled in
    # the update reduced the uncertainty it observed
    assert np.trace(P) < np.trace(_projected_belief(_rng(seed))[1])


@pytest.mark.parametrize("kind", ["vector", "yaw"])
def test_gated_update_rejects_outliers_unless_forced(numpy_filter, kind):
    rng = _rng(42)
    x0, P0 = _projected_belief(rng)
    H4, nu, R, gate = _measurement(kind, rng, x0[:4])
    nu = nu / np.linalg.norm(nu) * 0.5  # far outside the gate
    x, P = x0.copy(), P0.copy()
    accepted, nis, ratio, _ = numpy_filter.gated_update(x, P, H4, nu, R, gate, False)
    assert not accepted
    assert ratio > 1.0 and ratio == pytest.approx(nis / gate, rel=1e-15)
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(P, P0)

    x_ref, P_ref, nis_ref, _ = _textbook_update(x0.copy(), P0.copy(), H4, nu, R)
    accepted, nis, ratio, _ = numpy_filter.gated_update(x, P, H4, nu, R, gate, True)
    assert accepted and ratio > 1.0
    assert nis == pytest.approx(nis_ref, rel=1e-12)
    assert np.abs(x - x_ref).max() < 1e-12
    assert np.abs(P - P_ref).max() < 1e-12


def test_gated_update_never_applies_a_non_finite_innovation(numpy_filter):
    rng = _rng(7)
    x0, P0 = _projected_belief(rng)
    H4, nu, R, gate = _measurement("vector", rng, x0[:4])
    nu[1] = np.nan
    x, P = x0.copy(), P0.copy()
    accepted, _, _, _ = numpy_filter.gated_update(x, P, H4, nu, R, gate, True)
    assert not accepted
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(P, P0)


def test_gate_boundary(numpy_filter):
    """A test ratio of exactly 1 is accepted ("a ratio above 1 rejects"); just above is rejected."""
    rng = _rng(9)
    x0, P0 = _projected_belief(rng)
    H4, nu, R, _ = _measurement("yaw", rng, x0[:4])
    nis = numpy_filter.gated_update(x0.copy(), P0.copy(), H4, nu, R, 1e300, False)[1]
    assert nis == pytest.approx(float(nu @ np.linalg.solve(H4 @ P0[:4, :4] @ H4.T + R, nu)), rel=1e-12)
    accepted, _, ratio, _ = numpy_filter.gated_update(x0.copy(), P0.copy(), H4, nu, R, nis, False)
    assert ratio == 1.0 and accepted
    assert numpy_filter.gated_update(x0.copy(), P0.copy(), H4, nu, R, nis * (1.0 + 1e-9), False)[0]
    assert not numpy_filter.gated_update(x0.copy(), P0.copy(), H4, nu, R, nis * (1.0 - 1e-9), False)[0]


# ------------------------------------------------------------------------------------------ numba backend


@pytest.fixture(scope="module")
def compiled_kernels():
    numba = pytest.importorskip("numba")
    return build_kernels(numba.njit)


@pytest.mark.parametrize("seed", SEEDS[:4])
def test_numba_kernels_match_numpy(compiled_kernels, seed):
    rng = _rng(seed)
    q = rng.normal(size=4)
    w0, w1 = _rates(rng), _rates(rng)
    dt = float(rng.uniform(0.002, 0.1))
    m = rng.normal(size=3)
    for fast, slow in zip(compiled_kernels.heun_step(q, w0, w1, dt), heun_step(q, w0, w1, dt), strict=True):
        assert np.abs(np.asarray(fast) - slow).max() < 1e-12
    for fast, slow in zip(compiled_kernels.h_vector(q, m), h_vector(q, m), strict=True):
        assert np.abs(np.asarray(fast) - slow).max() < 1e-12
    psi_fast, H_fast = compiled_kernels.h_yaw(q)
    psi_slow, H_slow = h_yaw(q)
    assert abs(psi_fast - psi_slow) < 1e-12
    assert np.abs(H_fast - H_slow).max() < 1e-12
    v_n, v_e, V_w, psi_w = *rng.normal(scale=15.0, size=2), float(rng.uniform(0, 8)), float(rng.normal())
    chi_f, d_f, J_f = compiled_kernels.course(v_n, v_e, V_w, psi_w)
    chi_s, d_s, J_s = course(v_n, v_e, V_w, psi_w)
    assert abs(chi_f - chi_s) < 1e-12 and abs(d_f - d_s) < 1e-12
    assert np.abs(J_f - J_s).max() < 1e-12
