"""The output-form finite-horizon tracker (quadrotor paper eqs. 8-9; docs/theory/quadrotor-experiments.md)."""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.design import finite_horizon_lq_tracker
from uavtrack.design.output_tracker import finite_horizon_output_tracker
from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.models import LinearSystem


def _qp_inputs(system, Q_y, R, Q_f, reference, x0):
    """Stacked least squares of the same cost (an independent solve)."""
    A, B, C = system.A, system.B, system.C
    n, m = B.shape
    steps = reference.shape[0] - 1
    free = [x0]
    forced = [np.zeros((n, steps * m))]
    for k in range(steps):
        free.append(A @ free[-1])
        nxt = A @ forced[-1]
        nxt[:, k * m:(k + 1) * m] += B
        forced.append(nxt)
    rows, rhs = [], []
    for k in range(steps + 1):
        W = np.linalg.cholesky(Q_f if k == steps else Q_y).T
        rows.append(W @ C @ forced[k])
        rhs.append(W @ (reference[k] - C @ free[k]))
    R_root = np.linalg.cholesky(R).T
    for k in range(steps):
        block = np.zeros((m, steps * m))
        block[:, k * m:(k + 1) * m] = R_root
        rows.append(block)
        rhs.append(np.zeros(m))
    solution, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    return solution.reshape(steps, m)


@pytest.fixture
def system(rng):
    A = np.eye(4) + 0.1 * rng.normal(size=(4, 4))
    return LinearSystem(A=A, B=rng.normal(size=(4, 2)), C=rng.normal(size=(2, 4)), dt=0.1)


def test_equals_the_batch_qp_and_its_cost(system, rng):
    steps = 20
    reference = rng.normal(size=(steps + 1, 2))
    Q_y, R, Q_f = np.diag([2.0, 1.0]), np.diag([0.5, 1.5]), np.diag([20.0, 10.0])
    tracker = finite_horizon_output_tracker(system, Q_y=Q_y, R=R, Q_f=Q_f, reference=reference)
    x0 = rng.normal(size=4)
    x, inputs, cost = x0.copy(), [], 0.0
    for k in range(steps):
        du = tracker.control(k, x)
        e = system.C @ x - reference[k]
        cost += 0.5 * (e @ Q_y @ e + du @ R @ du)
        inputs.append(du)
        x = system.A @ x + system.B @ du
    e = system.C @ x - reference[steps]
    cost += 0.5 * e @ Q_f @ e
    np.testing.assert_allclose(np.array(inputs), _qp_inputs(system, Q_y, R, Q_f, reference, x0), rtol=1e-8,
                               atol=1e-10)
    assert tracker.optimal_cost(x0) == pytest.approx(cost, rel=1e-9)


def test_matches_the_state_form_when_the_terminal_weights_agree(system, rng):
    # the finite-horizon tracker of thesis eqs. 2.2-2.5 with Q1 = 0 is the output form with Q_f = Q_y (and Q_aux = 0)
    reference = rng.normal(size=(11, 2))
    state_form = finite_horizon_lq_tracker(system, Q1=np.zeros((4, 4)), Q2=np.eye(2), R=np.eye(2), reference=reference)
    output_form = finite_horizon_output_tracker(system, Q_y=np.eye(2), R=np.eye(2), Q_f=np.eye(2), reference=reference)
    np.testing.assert_allclose(output_form.K, state_form.K, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(output_form.feedforward, state_form.feedforward, rtol=1e-10, atol=1e-12)


def test_bad_input(system):
    reference = np.zeros((5, 2))
    with pytest.raises(DimensionError, match=r"Q_y must be \(p, p\) = \(2, 2\)"):
        finite_horizon_output_tracker(system, Q_y=np.eye(3), R=np.eye(2), Q_f=np.eye(2), reference=reference)
    with pytest.raises(InvalidValueError, match="R must be positive definite"):
        finite_horizon_output_tracker(system, Q_y=np.eye(2), R=np.zeros((2, 2)), Q_f=np.eye(2), reference=reference)
    with pytest.raises(DimensionError, match="reference must hold at least 2 samples"):
        finite_horizon_output_tracker(system, Q_y=np.eye(2), R=np.eye(2), Q_f=np.eye(2), reference=reference[:1])
    tracker = finite_horizon_output_tracker(system, Q_y=np.eye(2), R=np.eye(2), Q_f=np.eye(2), reference=reference)
    with pytest.raises(InvalidValueError, match=r"k must be in 0\.\.3"):
        tracker.control(4, np.zeros(4))
