"""The lag and saw of the roll estimate (docs/theory/attitude-filters.md; docs/theory/robustness-campaign.md)."""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.analysis.estimator_effects import fit_roll_lag, saw_profile
from uavtrack.analysis.robustness.effects import saw
from uavtrack.errors import DimensionError, InvalidValueError

T = np.arange(0.0, 60.0, 0.02)
ROLL = np.radians(20.0) * np.sign(np.sin(2 * np.pi * T / 10.0))  # doublet-like steps


def _lag(signal: np.ndarray, time_constant: float) -> np.ndarray:
    a = np.exp(-0.02 / time_constant)
    out = np.empty_like(signal)
    state = signal[0]
    for k, value in enumerate(signal):
        state = a * state + (1 - a) * value
        out[k] = state
    return out


@pytest.mark.parametrize("time_constant", [0.012, 0.036, 0.08])
def test_a_lagged_estimate_gives_back_its_time_constant(time_constant: float) -> None:
    estimate = _lag(ROLL, time_constant) + np.random.default_rng(1).normal(scale=np.radians(0.05), size=T.size)
    fit = fit_roll_lag(T, estimate, ROLL, np.ones(T.size, dtype=bool))
    assert fit.time_constant_s == pytest.approx(time_constant, abs=0.002)
    assert fit.rms_rad < fit.rms_without_lag_rad


def test_an_exact_estimate_has_no_lag() -> None:
    fit = fit_roll_lag(T, ROLL, ROLL, np.ones(T.size, dtype=bool))
    assert fit.time_constant_s == 0.0 and fit.rms_rad == 0.0


def test_the_campaign_saw_folds_to_its_own_peak_to_peak() -> None:
    """The robustness campaign's 25 Hz saw, sampled on GPS epochs every 0.25 s, folds back to its sampled span."""
    k = np.arange(1250)
    t = k * 0.04
    error = saw(k)
    # epochs 5 ms before each 0.25 s mark: every 10 ms bin then holds one value of the sampled pattern
    profile = saw_profile(t, error, np.arange(0.0, 50.0, 0.25) - 0.005, np.ones(k.size, dtype=bool), bins=25)
    assert profile.peak_to_peak_rad == pytest.approx(error.max() - error.min(), rel=1e-9)
    flat = saw_profile(t, np.full(k.size, 0.01), np.arange(0.0, 50.0, 0.25), np.ones(k.size, dtype=bool))
    assert flat.peak_to_peak_rad == pytest.approx(0.0, abs=1e-15)


def test_bad_inputs_are_refused() -> None:
    ones = np.ones(T.size, dtype=bool)
    with pytest.raises(DimensionError, match="one length"):
        fit_roll_lag(T, ROLL[:-1], ROLL, ones)
    with pytest.raises(InvalidValueError, match="mask selects 0 usable samples"):
        fit_roll_lag(T, ROLL, ROLL, ~ones)
    with pytest.raises(InvalidValueError, match="strictly increasing"):
        fit_roll_lag(T[::-1], ROLL, ROLL, ones)
    with pytest.raises(InvalidValueError, match="gps_t holds no epochs"):
        saw_profile(T, ROLL, np.array([]), ones)
    with pytest.raises(DimensionError, match="shape of t"):
        saw_profile(T, ROLL[:5], np.array([0.0]), ones)
