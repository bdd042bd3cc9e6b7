"""Finite-horizon LQ regulator and preview tracker (thesis eqs. 2.2-2.5)."""

from __future__ import annotations

import itertools

import numpy as np

from uavtrack.design import finite_horizon_lq_tracker, finite_horizon_lqr
from uavtrack.linalg import solve_dare
from uavtrack.models import LinearSystem


def test_regulator_gains_converge_to_the_dare_gain(model, tracker):
    Q, R = tracker.weights.Q, tracker.weights.R
    steady = solve_dare(model.A, model.B, Q, R)
    errors = []
    for horizon in (5, 50, 300, 1500):
        K0 = finite_horizon_lqr(model, Q=Q, R=R, horizon=horizon).K[0]
        errors.append(np.linalg.norm(K0 - steady.K) / np.linalg.norm(steady.K))
    assert errors[-1] < 1e-8
    assert all(later <= earlier for earlier, later in itertools.pairwise(errors))


def _batch_qp_inputs(system: LinearSystem, Q: np.ndarray, R: np.ndarray, H: np.ndarray,
                     reference: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Minimize sum_{k<N} |x_k - H r_k|_Q^2 + |u_k|_R^2 + |x_N - H r_N|_Q^2 by one least-squares solve."""
    A, B = system.A, system.B
    n, m = B.shape
    steps = reference.shape[0] - 1
    free = np.zeros((steps + 1, n))  # x_k from x0 alone
    forced = np.zeros((steps + 1, n, steps * m))  # x_k from the stacked inputs
    free[0] = x0
    for k in range(steps):
        free[k + 1] = A @ free[k]
        forced[k + 1] = A @ forced[k]
        forced[k + 1][:, k * m:(k + 1) * m] = B
    Q_root = np.linalg.cholesky(Q + 1e-300 * np.eye(n)).T if np.all(np.linalg.eigvalsh(Q) > 0) else None
    assert Q_root is not None
    R_root = np.linalg.cholesky(R).T
    rows, rhs = [], []
    for k in range(steps + 1):
        rows.append(Q_root @ forced[k])
        rhs.append(Q_root @ (H @ reference[k] - free[k]))
    for k in range(steps):
        block = np.zeros((m, steps * m))
        block[:, k * m:(k + 1) * m] = R_root
        rows.append(block)
        rhs.append(np.zeros(m))
    solution, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    return solution.reshape(steps, m)


def test_preview_tracker_equals_the_batch_qp(rng, random_system):
    system = random_system(rng, n=4, m=2, r=2)
    steps = 12
    reference = rng.normal(size=(steps + 1, 2))
    Q1, Q2, R = np.eye(4), np.diag([3.0, 2.0]), np.diag([0.5, 1.5])
    design = finite_horizon_lq_tracker(system, Q1=Q1, Q2=Q2, R=R, reference=reference)
    x0 = rng.normal(size=4)
    x = x0.copy()
    inputs = []
    for k in range(steps):
        u = design.control(k, x)
        inputs.append(u)
        x = system.A @ x + system.B @ u
    expected = _batch_qp_inputs(system, design.weights.Q, design.weights.R, design.weights.H, reference, x0)
    np.testing.assert_allclose(np.array(inputs), expected, rtol=1e-8, atol=1e-10)


def _stationary_state(system: LinearSystem, weights, reference: np.ndarray) -> np.ndarray:
    """Steady state of the infinite-horizon uncentred tracker u = -K x + (B'PB + R)^-1 B' s_inf."""
    A, B = system.A, system.B
    steady = solve_dare(A, B, weights.Q, weights.R)
    closed = A - B @ steady.K
    s_inf = np.linalg.solve(np.eye(system.n) - closed.T, weights.Q @ weights.H @ reference)
    feedforward = np.linalg.solve(B.T @ steady.P @ B + weights.R, B.T @ s_inf)
    return np.linalg.solve(np.eye(system.n) - closed, B @ feedforward)


def _run_half_horizon(system: LinearSystem, design) -> np.ndarray:
    x = np.zeros(system.n)
    for k in range(design.horizon // 2):
        x = system.A @ x + system.B @ design.control(k, x)
    return x


def test_preview_tracker_offset_is_the_stationary_uncentred_offset(rng):
    # The uncentred tracker penalizes the steady input, so on a plant without an integrator a
    # constant reference leaves an offset; mid-horizon it equals the stationary analytic one.
    A = np.diag([0.9, 0.5, -0.3]) + 0.05 * rng.normal(size=(3, 3))
    system = LinearSystem(A=A, B=rng.normal(size=(3, 1)), C=[[1.0, 0.0, 0.0]], dt=0.1)
    reference = np.ones((401, 1))
    design = finite_horizon_lq_tracker(system, Q1=np.eye(3), Q2=[[10.0]], R=[[1.0]], reference=reference)
    x = _run_half_horizon(system, design)
    np.testing.assert_allclose(x, _stationary_state(system, design.weights, reference[0]), atol=1e-10)
    offset = (system.C @ x)[0] - 1.0
    assert 1e-3 < abs(offset) < 0.5


def test_preview_tracker_has_no_stationary_roll_offset_on_the_integrating_model(model, tracker):
    # With the roll integrator a steady roll angle needs no steady input: the stationary offset is 0.
    phi_ref = 10.0 * np.pi / 180
    reference = np.tile([phi_ref, 0.0], (3001, 1))
    w = tracker.weights
    design = finite_horizon_lq_tracker(model, Q1=w.Q1, Q2=w.Q2, R=w.R, reference=reference)
    x = _run_half_horizon(model, design)
    stationary = _stationary_state(model, design.weights, reference[0])
    np.testing.assert_allclose(x, stationary, atol=1e-9)
    assert abs((model.C @ stationary)[0] - phi_ref) < 1e-12


def test_preview_controller_protocol_matches_control(rng, random_system):
    system = random_system(rng)
    reference = rng.normal(size=(9, 2))
    design = finite_horizon_lq_tracker(system, Q1=np.eye(4), Q2=np.eye(2), R=np.eye(2), reference=reference)
    controller = design.controller()
    memory = controller.initial_memory()
    x = rng.normal(size=4)
    for k in range(8):
        u, memory = controller.step(memory, x, reference[k], reference[k + 1])
        np.testing.assert_allclose(u, design.control(k, x), rtol=1e-14)
        x = system.A @ x + system.B @ u
    assert controller.state_dim == 0
