"""The MEKF variant (docs/theory/attitude-filters.md): its transition against finite differences, its update, and its
agreement with the additive (thesis) variant on a generated flight."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from uavtrack.conventions import RAD_TO_DEG, wrap_angle
from uavtrack.estimation.attitude import AttitudeEKFConfig, run_attitude_ekf
from uavtrack.estimation.attitude.kernels import heun_step, quaternion_of_euler
from uavtrack.estimation.attitude.loop import build_filter
from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log, thesis_flight

FILTER = build_filter(lambda function: function)
STEP = 1e-6


def _perturb(q: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``q ⊗ (1, ½δθ)``, normalized (the MEKF error convention)."""
    half = np.array([1.0, *(0.5 * theta)])
    p = FILTER.kernels.quaternion_product(q, half)
    return p / np.linalg.norm(p)


def _error_angle(q_ref: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``δθ`` with ``q = q_ref ⊗ (1, ½δθ)`` (exact inverse of :func:`_perturb`)."""
    d = FILTER.kernels.quaternion_product(FILTER.kernels.quaternion_conjugate(q_ref), q)
    return 2.0 * d[1:] / d[0]


def _case(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=4)
    return q / np.linalg.norm(q), rng.normal(scale=2.0, size=3), rng.normal(scale=2.0, size=3), 0.02


@pytest.mark.parametrize("seed", range(5))
def test_transition_matches_central_differences(seed: int) -> None:
    q, w0, w1, dt = _case(seed)
    q_next, F, G_theta = FILTER.mekf_transition(q, w0, w1, dt)
    assert np.linalg.norm(q_next) == pytest.approx(1.0, abs=1e-15)
    numeric_theta = np.empty((3, 3))
    numeric_bias = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = STEP

        def propagate(theta: np.ndarray, db: np.ndarray) -> np.ndarray:
            q1, _, _ = heun_step(_perturb(q, theta), w0 - db, w1 - db, dt)
            return _error_angle(q_next, q1 / np.linalg.norm(q1))

        numeric_theta[:, j] = (propagate(e, np.zeros(3)) - propagate(-e, np.zeros(3))) / (2 * STEP)
        numeric_bias[:, j] = (propagate(np.zeros(3), e) - propagate(np.zeros(3), -e)) / (2 * STEP)
    np.testing.assert_allclose(F[:3, :3], numeric_theta, atol=1e-8)
    np.testing.assert_allclose(G_theta, numeric_bias, atol=1e-8)
    np.testing.assert_array_equal(F[3:, 3:], np.eye(3))
    np.testing.assert_array_equal(F[3:, :3], np.zeros((3, 3)))


def test_first_order_bias_jacobian_is_close_to_the_exact_one() -> None:
    """``G_θ ≈ −½dt (I + R(Δq)ᵀ)``: a relative O(|ω|dt) approximation."""
    q, w0, w1, dt = _case(11)
    _, F, G_theta = FILTER.mekf_transition(q, w0, w1, dt)
    approximate = -0.5 * dt * (np.eye(3) + F[:3, :3])
    relative = np.abs(G_theta - approximate).max() / np.abs(G_theta).max()
    assert relative < 3 * max(np.linalg.norm(w0), np.linalg.norm(w1)) * dt


def test_update_matches_a_textbook_error_state_update() -> None:
    rng = np.random.default_rng(3)
    q = quaternion_of_euler(0.2, -0.1, 1.0)
    x = np.concatenate([q, [0.01, -0.02, 0.003]])
    A = rng.normal(size=(6, 6))
    P = A @ A.T * 1e-3
    m = np.array([0.3, 0.0, 0.95])
    m /= np.linalg.norm(m)
    h, Hq = FILTER.kernels.h_vector(q, m)
    y = h + np.array([0.01, -0.02, 0.005])
    R = 0.015**2 * np.eye(3)
    H = np.zeros((3, 6))
    H[:, :3] = Hq @ (0.5 * FILTER.kernels.xi_matrix(q))
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    dx = K @ (y - h)
    expected_P = (np.eye(6) - K @ H) @ P @ (np.eye(6) - K @ H).T + K @ R @ K.T
    x1, P1 = x.copy(), P.copy()
    accepted, nis, _, _ = FILTER.gated_update_mekf(x1, P1, Hq, y - h, R, 100.0, False)
    assert accepted
    assert nis == pytest.approx((y - h) @ np.linalg.solve(S, y - h), rel=1e-12)
    np.testing.assert_allclose(P1, expected_P, atol=1e-15)
    np.testing.assert_allclose(x1[:4], _perturb(q, dx[:3]), atol=1e-15)
    np.testing.assert_allclose(x1[4:], x[4:] + dx[3:], atol=1e-15)
    # [h]x is the attitude Jacobian of a vector measurement in body axes
    hx = np.array([[0, -h[2], h[1]], [h[2], 0, -h[0]], [-h[1], h[0], 0]])
    np.testing.assert_allclose(H[:, :3], hx, atol=1e-12)


@cache
def _runs() -> tuple:
    log = generate_log(thesis_flight(), noise=SensorNoise(), rng=np.random.default_rng(77))
    additive = run_attitude_ekf(log, AttitudeEKFConfig(), backend="numpy")
    mekf = run_attitude_ekf(log, AttitudeEKFConfig(variant="mekf"), backend="numpy")
    return log, additive, mekf


def test_mekf_matches_the_additive_variant_on_a_generated_flight() -> None:
    """Acceptance of the MEKF: within 0.2° RMS of the additive variant on N/NB/NW, same mode timeline."""
    _, additive, mekf = _runs()
    assert [(e.from_mode, e.to_mode) for e in mekf.events] == [(e.from_mode, e.to_mode) for e in additive.events]
    for a, b in zip(additive.events, mekf.events, strict=True):
        assert a.t == pytest.approx(b.t, abs=0.05)
    live = np.isfinite(additive.euler).all(axis=1)
    difference = wrap_angle(mekf.euler[live] - additive.euler[live])
    rms = np.sqrt(np.mean(difference**2, axis=0)) * RAD_TO_DEG
    assert np.all(rms < 0.2), rms


def test_mekf_tracks_the_truth_and_keeps_a_definite_covariance() -> None:
    log, _, mekf = _runs()
    truth = np.interp(mekf.t, log.truth.t, np.arange(log.truth.t.size)).round().astype(int)
    error = wrap_angle(mekf.euler - np.array([_euler(q) for q in log.truth.q_wxyz[truth]]))
    live = np.isfinite(error).all(axis=1)
    assert np.sqrt(np.mean(error[live] ** 2, axis=0)).max() * RAD_TO_DEG < 2.0
    sigma = mekf.sigma[mekf.mode > 1]
    assert np.all(np.isfinite(sigma)) and np.all(sigma[:, :5] > 0)
    assert np.all(sigma[:, 5] == 0.0)  # b_r fixed


def _euler(q: np.ndarray) -> np.ndarray:
    return FILTER.kernels.euler_of(q)


def test_mekf_numba_agrees_with_numpy() -> None:
    pytest.importorskip("numba")
    log, _, mekf = _runs()
    compiled = run_attitude_ekf(log, AttitudeEKFConfig(variant="mekf"), backend="numba")
    live = np.isfinite(mekf.euler).all(axis=1)
    assert np.abs(compiled.euler[live] - mekf.euler[live]).max() < 1e-9
    np.testing.assert_array_equal(compiled.mode, mekf.mode)
    np.testing.assert_array_equal(compiled.flags, mekf.flags)
    assert math.isfinite(float(np.abs(compiled.sigma[live]).max()))
