"""Estimator and sensor effects of the robustness campaigns (docs/theory/robustness-campaign.md)."""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.analysis.robustness import (
    ESTIMATOR_BIAS,
    NOISE_SIGMA,
    common_noise,
    corner_noise,
    lag_coefficient,
    saw,
    saw_center,
)
from uavtrack.conventions import DEG
from uavtrack.errors import InvalidValueError


def test_saw_repeats_every_25_samples_exactly():
    k = np.arange(1250)
    values = saw(k)
    assert np.array_equal(values[25:], values[:-25])
    # 6.25 samples per GPS period: 4 periods in 25 samples, restarting at k = 0, 25, 50, ...
    tau_steps = (4 * np.arange(25)) % 25
    assert sorted(tau_steps.tolist()) == list(range(25))
    # it equals the continuous saw sampled at t = 0.04 k away from the period boundaries
    t = 0.04 * k
    tau = np.mod(t, 0.25)
    safe = np.minimum(tau, 0.25 - tau) > 1e-6
    continuous = 0.00873 * (1 - np.exp(-tau / 0.05)) - 0.00436
    assert np.allclose(values[safe], continuous[safe], rtol=0, atol=1e-15)
    # and is exact at the boundaries, where float mod may give 0.25 instead of 0
    assert np.all(values[::25] == -0.00436)


def test_saw_range_and_mean_with_thesis_centering():
    values = saw(np.arange(25), centering="thesis")
    assert values.min() == pytest.approx(-0.00436, abs=1e-12)
    assert values.max() == pytest.approx(0.00430, abs=5e-6)  # 0.0042982
    assert values.min() >= -0.00436 and values.max() <= 0.00430
    assert values.mean() == pytest.approx(0.00246, abs=5e-6)  # 0.0024566 rad = 0.14 deg
    assert values.mean() / DEG == pytest.approx(0.14, abs=0.005)


def test_saw_mean_centering_removes_the_bias():
    values = saw(np.arange(1250), centering="mean")
    assert abs(values[:25].mean()) < 1e-17
    assert abs(values.mean()) < 1e-17
    assert saw_center("mean") == pytest.approx(0.006817, abs=1e-6)
    assert saw_center("thesis") == 0.00436
    with pytest.raises(InvalidValueError, match="saw_centering"):
        saw(np.arange(3), centering="median")  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match="integer"):
        saw(np.array([0.0, 1.0]))
    with pytest.raises(InvalidValueError, match=">= 0"):
        saw(np.array([-1]))


def test_lag_coefficient_is_zero_at_zero_lag_and_vectorized():
    T_e = np.array([0.0, 0.012, 0.084, 0.18])
    a = lag_coefficient(T_e)
    assert a[0] == 0.0
    assert np.allclose(a[1:], np.exp(-0.04 / T_e[1:]), rtol=1e-15)
    assert a[2] == pytest.approx(0.62114516, abs=1e-8)
    assert lag_coefficient(np.zeros((3, 2))).shape == (3, 2)
    assert lag_coefficient(0.1, dt=0.02) == pytest.approx(np.exp(-0.2))
    # a = 0 makes the lag the identity: l_k = a l_{k-1} + (1 - a) phi_k = phi_k
    phi = np.sin(np.arange(10.0))
    lag, state = float(lag_coefficient(0.0)), 0.3
    for value in phi:
        state = lag * state + (1 - lag) * value
        assert state == value
    with pytest.raises(InvalidValueError, match="T_e"):
        lag_coefficient([-0.01])
    with pytest.raises(InvalidValueError, match="dt"):
        lag_coefficient(0.1, dt=0.0)


def test_common_noise_stream_and_scale():
    noise = common_noise(42, 1250)
    assert noise.shape == (1250, 3)
    expected = np.random.default_rng(np.random.SeedSequence(42, spawn_key=(0,))).standard_normal((1250, 3))
    assert np.array_equal(noise, expected * NOISE_SIGMA)
    assert np.array_equal(common_noise(42, 1250), noise)
    assert not np.array_equal(common_noise(43, 1250), noise)
    assert np.allclose(NOISE_SIGMA, [0.3 * DEG, 0.3 * DEG, 0.2 * DEG])
    big = common_noise(7, 200_000)
    assert np.allclose(big.std(axis=0), NOISE_SIGMA, rtol=0.01)
    assert np.array_equal(common_noise(42, 5, sigma=(0.0, 0.0, 0.0)), np.zeros((5, 3)))
    with pytest.raises(InvalidValueError, match="sigma"):
        common_noise(42, 5, sigma=(1.0, 2.0))


def test_corner_noise_streams_are_addressed_per_corner():
    single = corner_noise(42, 7, 123, 100)
    expected = np.random.default_rng(np.random.SeedSequence(42, spawn_key=(1, 7, 123))).standard_normal((100, 3))
    assert np.array_equal(single, expected * NOISE_SIGMA)
    batch = corner_noise(42, 7, np.array([5, 123, 9]), 100)
    assert batch.shape == (3, 100, 3)
    assert np.array_equal(batch[1], single)
    assert not np.array_equal(batch[0], batch[2])
    assert not np.array_equal(corner_noise(42, 8, 123, 100), single)
    assert not np.array_equal(single, common_noise(42, 100))


def test_estimator_bias_constant():
    assert np.allclose(ESTIMATOR_BIAS, [0.5 * DEG, 0.5 * DEG, 1.0 * DEG])
    assert not ESTIMATOR_BIAS.flags.writeable
