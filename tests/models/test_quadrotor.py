"""Quadrotor model (Luukkonen 2011; quadrotor paper eqs. 1-2; docs/theory/quadrotor-experiments.md)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from uavtrack.errors import DimensionError, InvalidValueError, UavtrackError
from uavtrack.linalg import matrix_rank, pbh_unobservable_modes, reachability_matrix, spectral_radius
from uavtrack.models.quadrotor import (
    LUUKKONEN_2011,
    PITCH_LIMIT,
    ROTOR_SPINS,
    STATE_NAMES,
    QuadrotorParams,
    SingularAttitudeError,
    discrete_hover_model,
    dynamics,
    euler_rate_matrix,
    euler_rate_matrix_derivative,
    euler_rate_matrix_inverse,
    gyro_speed,
    hover_input,
    hover_state,
    linearize_hover,
    mixer,
    mixer_inverse,
    rotation,
    rotor_positions,
    rotor_speed_squares,
    rotor_speeds,
    simulate_nonlinear,
)

P = LUUKKONEN_2011
FAST = settings(max_examples=30, deadline=None)
angle = st.floats(-np.pi, np.pi)
tilt = st.floats(-1.4, 1.4)
rate = st.floats(-2.0, 2.0)
X0_PAPER = np.array([10.0, 10.0, 10.0, 0.5, 0.5, 0.05, 0, 0, 0, 0, 0, 0])


def _rx(a: float) -> np.ndarray:
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def _ry(a: float) -> np.ndarray:
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def _rz(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def _vee(S: np.ndarray) -> np.ndarray:
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def _central_jacobian(function, z: np.ndarray) -> np.ndarray:
    columns = []
    for i in range(z.size):
        h = 1e-6 * max(1.0, abs(z[i]))
        step = np.zeros_like(z)
        step[i] = h
        columns.append((function(z + step) - function(z - step)) / (2.0 * h))
    return np.column_stack(columns)


# --- 1. hover equilibrium -------------------------------------------------------------------
def test_hover_values():
    np.testing.assert_allclose(hover_input(), [4.59108, 0, 0, 0], rtol=0, atol=1e-12)
    assert P.hover_thrust == pytest.approx(0.468 * 9.81)


@FAST
@given(st.tuples(*[st.floats(-100, 100)] * 3), st.floats(-10, 10), st.booleans())
def test_hover_is_an_equilibrium(position, psi, gyro):
    x = hover_state(position, psi)
    assert np.max(np.abs(dynamics(x, hover_input(), P, gyro=gyro))) <= 1e-12


# --- 2. Jacobians ------------------------------------------------------------------------------
def _check_jacobians(psi: float) -> None:
    x_h, u_h = hover_state((1.0, -2.0, 3.0), psi), hover_input()
    J_x = _central_jacobian(lambda z: dynamics(z, u_h, P, gyro=True), x_h)
    J_u = _central_jacobian(lambda v: dynamics(x_h, v, P, gyro=True), u_h)
    model = linearize_hover(P, psi)
    assert np.max(np.abs(model.A - J_x)) <= 1e-7
    assert np.max(np.abs(model.B - J_u)) <= 1e-6


def test_jacobians_at_zero_yaw():
    _check_jacobians(0.0)
    model = linearize_hover()
    a = P.A_x / P.m
    assert a == pytest.approx(0.534188, abs=1e-6)
    assert model.A[6, 4] == P.g and model.A[7, 3] == -P.g and model.A[6, 6] == -a
    assert model.B[8, 0] == 1 / P.m and model.B[9, 1] == 1 / P.Ixx and model.B[11, 3] == 1 / P.Izz
    assert model.state_names == STATE_NAMES and model.input_names[0] == "dT" and not model.is_discrete


@FAST
@given(st.floats(-2 * np.pi, 2 * np.pi))
def test_jacobians_at_random_yaw(psi):
    _check_jacobians(psi)
    model = linearize_hover(P, psi)
    np.testing.assert_array_equal(model.B, linearize_hover().B)
    assert model.A[6, 3] == pytest.approx(P.g * np.sin(psi)) and model.A[7, 4] == pytest.approx(P.g * np.sin(psi))


def test_linear_eigenvalues():
    eigenvalues = np.sort_complex(linearize_hover().eigenvalues())
    a = P.A_x / P.m
    np.testing.assert_allclose(eigenvalues.real, [-a] * 3 + [0] * 9, atol=1e-4)


# --- 3. rotation and kinematics -----------------------------------------------------------------
@FAST
@given(angle, tilt, angle, rate, rate, rate)
def test_rotation_and_euler_rates(phi, theta, psi, dphi, dtheta, dpsi):
    eta, eta_dot = np.array([phi, theta, psi]), np.array([dphi, dtheta, dpsi])
    R = rotation(eta)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(R, _rz(psi) @ _ry(theta) @ _rx(phi), atol=1e-12)
    h = 1e-6
    R_dot = (rotation(eta + h * eta_dot) - rotation(eta - h * eta_dot)) / (2 * h)
    W = euler_rate_matrix(eta)
    np.testing.assert_allclose(_vee(R.T @ R_dot), W @ eta_dot, atol=1e-8)
    np.testing.assert_allclose(W @ euler_rate_matrix_inverse(eta), np.eye(3), atol=1e-10)
    W_dot = (euler_rate_matrix(eta + h * eta_dot) - euler_rate_matrix(eta - h * eta_dot)) / (2 * h)
    np.testing.assert_allclose(euler_rate_matrix_derivative(eta, eta_dot), W_dot, atol=1e-8)


def test_singular_attitude_in_the_model():
    x = hover_state()
    x[4] = np.pi / 2
    with pytest.raises(SingularAttitudeError, match="cos theta"):
        dynamics(x, hover_input())
    with pytest.raises(SingularAttitudeError):
        euler_rate_matrix_inverse([0.0, -np.pi / 2, 0.0])
    assert issubclass(SingularAttitudeError, UavtrackError) and issubclass(SingularAttitudeError, ArithmeticError)
    x[4] = np.pi / 2 - 1e-5  # |cos theta| = 1e-5 is still evaluated
    assert np.all(np.isfinite(dynamics(x, hover_input())))


def test_simulator_stops_past_85_degrees():
    x0 = hover_state()
    x0[4], x0[10] = 1.3, 2.0
    result = simulate_nonlinear(x0, lambda k, x: hover_input(), 20)
    assert result.status == "SingularAttitude" and "85 deg" in result.reason
    assert abs(result.x[-1, 4]) == pytest.approx(PITCH_LIMIT, abs=1e-8)
    assert result.t[-1] < 0.1 and len(result.t) == 2 and result.u.shape == (1, 4)


def test_simulator_divergence_guard_on_roll():
    x0 = hover_state()
    x0[9] = 40.0  # fast roll: |phi| passes pi within the first sample
    result = simulate_nonlinear(x0, np.tile(hover_input(), (5, 1)))
    assert result.status == "diverged" and "phi" in result.reason
    assert abs(result.x[-1, 3]) == pytest.approx(np.pi, abs=1e-8)


def test_simulator_initial_state_beyond_a_guard():
    x0 = hover_state((2e3, 0.0, 0.0))
    result = simulate_nonlinear(x0, lambda k, x: hover_input(), 3)
    assert result.status == "diverged" and result.u.shape == (0, 4) and result.t.tolist() == [0.0]


def test_simulator_open_loop_regression_and_interfaces():
    inputs = np.tile(hover_input(), (200, 1))
    result = simulate_nonlinear(X0_PAPER, inputs)
    assert result.ok and result.reason == "" and result.x.shape == (201, 12)
    np.testing.assert_allclose(result.t, 0.1 * np.arange(201), atol=1e-12)
    # open-loop scenario (quadrotor paper Fig. 1), measured reference: NL position and velocity at 20 s
    np.testing.assert_allclose(result.x[-1, 0:3], [157.87, -142.41, -66.52], atol=6e-3)
    np.testing.assert_allclose(result.x[-1, 6:9], [8.157, -8.407, -4.221], atol=6e-4)
    np.testing.assert_allclose(result.x[:, 3:6], np.tile(X0_PAPER[3:6], (201, 1)), atol=1e-9)
    assert not result.x.flags.writeable and not result.u.flags.writeable
    seen = []

    def policy(k, x):
        seen.append(k)
        return inputs[k]

    short = simulate_nonlinear(X0_PAPER, policy, 10)
    np.testing.assert_array_equal(short.x, result.x[:11])
    assert seen == list(range(10))


# --- 4. mixer -----------------------------------------------------------------------------------
def test_mixer_identities():
    M, M_inv = mixer(P), mixer_inverse(P)
    np.testing.assert_allclose(M @ M_inv, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(M_inv @ M, np.eye(4), atol=1e-12)
    w = np.random.default_rng(1).uniform(1e5, 6e5, size=4)
    forces = np.column_stack([np.zeros(4), np.zeros(4), P.k * w])
    torque = np.sum(np.cross(rotor_positions(P), forces), axis=0)
    u = M @ w
    assert torque[0] == pytest.approx(u[1], rel=1e-12) and torque[1] == pytest.approx(u[2], rel=1e-12)
    assert torque[2] == 0.0
    assert u[3] == pytest.approx(-P.b * np.dot(ROTOR_SPINS, w), rel=1e-12)  # drag torque opposes the spin


def test_hover_rotor_speeds():
    np.testing.assert_allclose(rotor_speeds(hover_input()), 620.611, atol=5e-4)
    np.testing.assert_allclose(rotor_speed_squares(hover_input()), 385157.7, atol=0.05)
    assert gyro_speed(hover_input()) == 0.0
    clipped = rotor_speeds([0.1, 0.0, 0.05, 0.0])  # w_1 < 0 -> omega_1 = 0
    assert clipped[0] == 0.0 and np.all(clipped[1:] > 0)


# --- 5. energy and angular momentum -------------------------------------------------------------
def _integrate(rhs, x0: np.ndarray, duration: float) -> np.ndarray:
    solution = solve_ivp(lambda t, z: rhs(z), (0.0, duration), x0, method="RK45", rtol=1e-10, atol=1e-12,
                         t_eval=np.linspace(0.0, duration, 21))
    assert solution.status == 0
    return solution.y.T


def _rotating_state(phi, theta, psi, nu) -> np.ndarray:
    x = hover_state((0.0, 0.0, 0.0), psi)
    x[3], x[4] = phi, theta
    x[9:12] = euler_rate_matrix_inverse(x[3:6]) @ np.asarray(nu)
    return x


def _body_rates(x: np.ndarray) -> np.ndarray:
    return euler_rate_matrix(x[3:6]) @ x[9:12]


small_tilt = st.floats(-0.2, 0.2)
body_rate = st.floats(-0.15, 0.15)


@settings(max_examples=25, deadline=None)
@given(angle, small_tilt, angle, st.tuples(body_rate, body_rate, body_rate))
def test_torque_free_energy_and_momentum(phi, theta, psi, nu0):
    x0 = _rotating_state(phi, theta, psi, nu0)
    trajectory = _integrate(lambda z: dynamics(z, hover_input(), P, gyro=False), x0, 2.0)
    inertia = P.inertia
    energy = [0.5 * _body_rates(x) @ inertia @ _body_rates(x) for x in trajectory]
    momentum = np.array([rotation(x[3:6]) @ inertia @ _body_rates(x) for x in trajectory])
    scale = max(np.linalg.norm(momentum[0]), 1e-12)
    assert np.max(np.abs(np.array(energy) - energy[0])) <= 1e-9 * max(energy[0], 1e-12) + 1e-15
    assert np.max(np.abs(momentum - momentum[0])) <= 1e-9 * scale


def _gyro_momentum_drift(omega_model: float, omega_check: float, x0: np.ndarray, duration: float) -> float:
    trajectory = _integrate(lambda z: dynamics(z, hover_input(), P, gyro=True, omega_gamma=omega_model), x0, duration)
    h = np.array([0.0, 0.0, -P.I_M * omega_check])
    total = np.array([rotation(x[3:6]) @ (P.inertia @ _body_rates(x) + h) for x in trajectory])
    return float(np.max(np.linalg.norm(total - total[0], axis=1)) / np.linalg.norm(total[0]))


@settings(max_examples=20, deadline=None)
@given(angle, small_tilt, angle, st.tuples(body_rate, body_rate, body_rate))
def test_gyroscopic_momentum_is_conserved(phi, theta, psi, nu0):
    x0 = _rotating_state(phi, theta, psi, nu0)
    assert _gyro_momentum_drift(300.0, 300.0, x0, 2.0) <= 1e-9


def test_gyroscopic_sign_is_pinned_by_conservation():
    x0 = _rotating_state(0.1, -0.1, 0.3, (0.3, -0.2, 0.1))
    assert _gyro_momentum_drift(300.0, 300.0, x0, 3.0) <= 1e-10
    assert _gyro_momentum_drift(-300.0, 300.0, x0, 3.0) > 0.1  # Luukkonen's printed sign


@settings(max_examples=25, deadline=None)
@given(st.tuples(*[st.floats(-10, 10)] * 3), st.floats(-50, 50), small_tilt, small_tilt)
def test_free_fall_energy_loss_equals_drag_work(velocity, z0, phi, theta):
    x0 = hover_state((0.0, 0.0, z0))
    x0[3], x0[4], x0[6:9] = phi, theta, velocity
    drag = P.drag

    def rhs(z):
        xdot = dynamics(z[:12], np.zeros(4), P)
        return np.append(xdot, z[6:9] @ drag @ z[6:9])

    trajectory = _integrate(rhs, np.append(x0, 0.0), 2.0)
    energy = 0.5 * P.m * np.sum(trajectory[:, 6:9] ** 2, axis=1) + P.m * P.g * trajectory[:, 2]
    assert np.all(np.diff(energy) <= 1e-9)
    np.testing.assert_allclose(energy[0] - energy, trajectory[:, 12], atol=1e-4)


# --- 6. Newton-Euler vs Euler-Lagrange ----------------------------------------------------------
def _lagrange_eta_ddot(x: np.ndarray, tau: np.ndarray, with_wt: bool = True) -> np.ndarray:
    eta, eta_dot = x[3:6], x[9:12]
    W, W_dot, inertia = euler_rate_matrix(eta), euler_rate_matrix_derivative(eta, eta_dot), P.inertia
    J = W.T @ inertia @ W
    J_dot = W_dot.T @ inertia @ W + W.T @ inertia @ W_dot
    gradient = np.array([2.0 * (euler_rate_matrix_derivative(eta, e) @ eta_dot) @ inertia @ (W @ eta_dot)
                         for e in np.eye(3)])
    coriolis = J_dot @ eta_dot - 0.5 * gradient
    generalized = W.T @ tau if with_wt else tau
    return np.linalg.solve(J, generalized - coriolis)


def test_newton_euler_matches_lagrange_at_random_states():
    rng = np.random.default_rng(6)
    worst, worst_paper = 0.0, np.inf
    for _ in range(50):
        x = np.zeros(12)
        x[3:6] = rng.uniform([-np.pi, -1.2, -np.pi], [np.pi, 1.2, np.pi])
        x[9:12] = rng.uniform(-3, 3, 3)
        u = np.concatenate([[P.hover_thrust], rng.uniform(-0.05, 0.05, 3)])
        newton = dynamics(x, u, P, gyro=False)[9:12]
        scale = np.linalg.norm(newton)
        worst = max(worst, np.linalg.norm(newton - _lagrange_eta_ddot(x, u[1:])) / scale)
        if abs(x[3]) > 0.3 and abs(x[4]) > 0.3:
            worst_paper = min(worst_paper, np.linalg.norm(newton - _lagrange_eta_ddot(x, u[1:], False)) / scale)
    assert worst <= 1e-8
    assert worst_paper > 1e-3  # the paper's form without W^T disagrees off level attitude


# --- 7. discretization ----------------------------------------------------------------------------
def test_discretization_regression_entries():
    model = discrete_hover_model()
    A, B, dt = model.A, model.B, 0.1
    a = P.A_x / P.m
    assert model.dt == dt
    closed = [
        (A[6, 6], np.exp(-a * dt)), (A[0, 6], (1 - np.exp(-a * dt)) / a), (A[6, 4], P.g * (1 - np.exp(-a * dt)) / a),
        (A[0, 4], P.g * (dt - (1 - np.exp(-a * dt)) / a) / a), (B[8, 0], (1 - np.exp(-a * dt)) / a / P.m),
        (B[9, 1], dt / P.Ixx), (B[3, 1], dt**2 / (2 * P.Ixx)), (B[11, 3], dt / P.Izz),
    ]
    for value, expected in closed:
        assert value == pytest.approx(expected, rel=1e-12)
    printed = [(A[6, 6], 0.947983, 1e-6), (A[0, 6], 0.0973760, 1e-7), (A[6, 4], 0.955258, 1e-6),
               (A[0, 4], 0.0481881, 1e-7), (B[8, 0], 0.208068, 1e-6), (B[9, 1], 20.5931, 1e-4),
               (B[3, 1], 1.029654, 1e-6), (B[6, 2], 0.332248, 1e-6), (B[11, 3], 11.36235, 1e-5)]
    for value, expected, tolerance in printed:
        assert value == pytest.approx(expected, abs=tolerance)


@pytest.mark.parametrize("psi", [0.0, 0.7, -2.5])
def test_discretization_matches_cont2discrete(psi):
    continuous = linearize_hover(P, psi)
    discrete = discrete_hover_model(P, 0.1, psi)
    Ad, Bd, *_ = scipy.signal.cont2discrete((continuous.A, continuous.B, np.eye(12), np.zeros((12, 4))), 0.1,
                                            method="zoh")
    np.testing.assert_allclose(discrete.A, Ad, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(discrete.B, Bd, rtol=1e-12, atol=1e-13)


def test_discrete_eigenvalues():
    eigenvalues = np.sort(np.abs(discrete_hover_model().eigenvalues()))
    a = P.A_x / P.m
    np.testing.assert_allclose(eigenvalues, [np.exp(-a * 0.1)] * 3 + [1.0] * 9, atol=1e-4)
    assert np.exp(-a * 0.1) == pytest.approx(0.947983, abs=1e-6)


# --- 8. structure ---------------------------------------------------------------------------------
def test_reachability_and_controllability_index():
    model = discrete_hover_model()
    reach = reachability_matrix(model.A, model.B)
    assert np.linalg.matrix_rank(reach) == 12 and matrix_rank(reach) == 12
    assert [np.linalg.matrix_rank(reach[:, : 4 * j]) for j in range(1, 5)] == [4, 8, 10, 12]
    singular_values = np.linalg.svd(reach, compute_uv=False)
    assert singular_values[0] == pytest.approx(213.8, rel=1e-3)
    assert singular_values[-1] == pytest.approx(0.212, rel=3e-3)


def _observability_rank(A: np.ndarray, C: np.ndarray) -> int:
    return int(np.linalg.matrix_rank(np.vstack([C @ np.linalg.matrix_power(A, i) for i in range(12)])))


def _sqrt_psd(Q: np.ndarray) -> np.ndarray:
    values, vectors = np.linalg.eigh(Q)
    return vectors @ np.diag(np.sqrt(np.maximum(values, 0.0))) @ vectors.T


def test_observability_of_the_weights():
    A, B = discrete_hover_model().A, discrete_hover_model().B
    Q_reg = np.diag([0.04] * 3 + [4.0] * 3 + [0.04] * 3 + [1.0] * 3)
    assert _observability_rank(A, _sqrt_psd(Q_reg)) == 12
    C = np.eye(12)[[0, 1, 2, 6, 7, 8]]
    Q_x = C.T @ (0.25 * np.eye(6)) @ C
    root = _sqrt_psd(Q_x)
    assert _observability_rank(A, root) == 10
    assert np.linalg.matrix_rank(np.vstack([A - np.eye(12), root])) == 11
    modes = pbh_unobservable_modes(A, root)
    assert modes.size and np.min(np.abs(modes - 1.0)) < 1e-6
    R_trk = np.diag([0.25, 100.0, 100.0, 2500.0])
    # No stabilizing DARE solution exists: older scipy raises LinAlgError; scipy 1.17 returns a
    # solution whose closed loop keeps the yaw pair on the unit circle.
    try:
        X = scipy.linalg.solve_discrete_are(A, B, Q_x, R_trk)
    except np.linalg.LinAlgError:
        pass
    else:
        K = np.linalg.solve(R_trk + B.T @ X @ B, B.T @ X @ A)
        assert spectral_radius(A - B @ K) >= 1.0 - 1e-9
    C7 = np.eye(12)[[0, 1, 2, 5, 6, 7, 8]]
    Q_7 = C7.T @ np.diag([0.25] * 3 + [25.0] + [0.25] * 3) @ C7
    assert _observability_rank(A, _sqrt_psd(Q_7)) == 12
    assert pbh_unobservable_modes(A, _sqrt_psd(Q_7)).size == 0


# --- bad inputs -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: dynamics(np.zeros(11), hover_input()), DimensionError, "^x must be"),
        (lambda: dynamics(np.zeros((12, 1)), hover_input()), DimensionError, "^x must be"),
        (lambda: dynamics(hover_state(), np.zeros(3)), DimensionError, "^u must be"),
        (lambda: dynamics(np.full(12, np.nan), hover_input()), InvalidValueError, "^x must have only finite"),
        (lambda: dynamics(hover_state(), [np.inf, 0, 0, 0]), InvalidValueError, "^u must have only finite"),
        (lambda: dynamics(hover_state(), hover_input(), omega_gamma=np.nan), InvalidValueError, "^omega_gamma"),
        (lambda: rotation([0.0, 0.0]), DimensionError, "^eta must be"),
        (lambda: euler_rate_matrix_derivative(np.zeros(3), np.zeros(2)), DimensionError, "^eta_dot must be"),
        (lambda: rotor_speeds(np.zeros(5)), DimensionError, "^u must be"),
        (lambda: QuadrotorParams(m=0.0), InvalidValueError, "^m must be"),
        (lambda: QuadrotorParams(k=-1.0), InvalidValueError, "^k must be"),
        (lambda: QuadrotorParams(Ixx=float("nan")), InvalidValueError, "^Ixx must be"),
        (lambda: QuadrotorParams(I_M=-1e-5), InvalidValueError, "^I_M must be"),
        (lambda: QuadrotorParams(g="heavy"), InvalidValueError, "^g must be"),  # type: ignore[arg-type]
        (lambda: linearize_hover(P, psi=float("nan")), InvalidValueError, "^psi must"),
        (lambda: discrete_hover_model(P, dt=0.0), InvalidValueError, "^dt must"),
        (lambda: hover_state((0.0, 0.0)), DimensionError, "^position must be"),
        (lambda: simulate_nonlinear(np.zeros(13), np.zeros((2, 4))), DimensionError, "^x0 must be"),
        (lambda: simulate_nonlinear(hover_state(), np.zeros((2, 3))), DimensionError, "^inputs must be"),
        (lambda: simulate_nonlinear(hover_state(), np.zeros((2, 4)), 3), DimensionError, "^steps must equal"),
        (lambda: simulate_nonlinear(hover_state(), lambda k, x: hover_input()), InvalidValueError, "^steps must"),
        (lambda: simulate_nonlinear(hover_state(), lambda k, x: np.zeros(3), 2), DimensionError, "^u must be"),
        (lambda: simulate_nonlinear(hover_state(), lambda k, x: [np.nan] * 4, 2), InvalidValueError, "^u must"),
        (lambda: simulate_nonlinear(hover_state(), np.zeros((2, 4)), dt=-0.1), InvalidValueError, "^dt must"),
        (lambda: simulate_nonlinear(hover_state(), np.zeros((2, 4)), pitch_limit=2.0), InvalidValueError,
         "^pitch_limit must"),
    ],
)
def test_bad_inputs_raise_uavtrack_errors(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()


def test_parameters_are_frozen_and_zero_rotor_inertia_or_drag_is_allowed():
    assert QuadrotorParams(I_M=0.0, A_x=0.0).I_M == 0.0
    with pytest.raises(AttributeError):
        P.m = 1.0
    assert P.name == "luukkonen2011" and P.omega_max == 1000.0
