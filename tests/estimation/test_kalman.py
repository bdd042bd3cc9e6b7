"""Steady-state Kalman filter on the quadrotor hover model: consistency and separation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
from scipy.stats import chi2

from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.estimation.kalman import design_steady_kalman, kalman_predict, kalman_update
from uavtrack.linalg import solve_dare
from uavtrack.models.quadrotor import discrete_hover_model

SIGMA_W = np.array([0.01] * 3 + [0.002] * 3 + [0.02] * 3 + [0.002] * 3)
SIGMA_V = np.array([0.05] * 3 + [0.01] * 3)
C_M = np.hstack([np.eye(6), np.zeros((6, 6))])


@pytest.fixture(scope="module")
def model():
    return discrete_hover_model()


@pytest.fixture(scope="module")
def kf(model):
    return design_steady_kalman(model.A, C_M, np.diag(SIGMA_W**2), np.diag(SIGMA_V**2))


def test_filter_is_stable_and_nees_is_chi_square(model, kf):
    assert kf.radius < 1.0
    rng = np.random.default_rng(7)
    runs, steps = 60, 200
    nees = []
    inverse = np.linalg.inv(kf.posterior)
    for _ in range(runs):
        x = np.zeros(12)
        x_prior = np.zeros(12)
        for k in range(steps):
            y = C_M @ x + SIGMA_V * rng.standard_normal(6)
            x_post = kalman_update(kf, x_prior, y)
            if k == steps - 1:
                error = x - x_post
                nees.append(error @ inverse @ error)
            du = np.zeros(4)
            x = model.A @ x + model.B @ du + SIGMA_W * rng.standard_normal(12)
            x_prior = kalman_predict(model.A, model.B, x_post, du)
    mean = np.mean(nees)
    # the mean NEES of `runs` samples lies in the two-sided 99 % chi-square interval
    low, high = chi2.ppf([0.005, 0.995], df=12 * runs) / runs
    assert low <= mean <= high


def test_separation_of_the_lqg_spectrum(model, kf):
    Q = np.diag([0.04] * 3 + [4.0] * 3 + [0.04] * 3 + [1.0] * 3)
    K = solve_dare(model.A, model.B, Q, np.diag([1.0, 100.0, 100.0, 2500.0])).K
    A, B, L = model.A, model.B, kf.L
    # states [x, x_prior]: du = -K x_post, x_post = x_prior + L C (x - x_prior) (noise-free)
    top = np.hstack([A - B @ K @ L @ C_M, -B @ K @ (np.eye(12) - L @ C_M)])
    bottom = np.hstack([A @ L @ C_M - B @ K @ L @ C_M, (A - B @ K) @ (np.eye(12) - L @ C_M)])
    found = np.linalg.eigvals(np.vstack([top, bottom]))
    expected = np.concatenate([np.linalg.eigvals(A - B @ K), np.linalg.eigvals(A - A @ L @ C_M)])
    rows, cols = linear_sum_assignment(np.abs(found[:, None] - expected[None, :]))  # match, do not sort
    np.testing.assert_allclose(found[rows], expected[cols], atol=1e-7)


def test_bad_input(model):
    with pytest.raises(DimensionError, match=r"C must be \(p, n\) with n = 12"):
        design_steady_kalman(model.A, np.eye(3), np.eye(12), np.eye(3))
    with pytest.raises(InvalidValueError, match="V must be positive definite"):
        design_steady_kalman(model.A, C_M, np.eye(12), np.zeros((6, 6)))
