"""Clopper–Pearson bounds and settling times (thesis eq. 5.1; docs/theory/robustness-campaign.md)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from uavtrack.analysis.robustness import (
    DOUBLET_WINDOWS,
    SettlingTracker,
    SettlingWindow,
    clopper_pearson,
    settling_time,
)
from uavtrack.conventions import DEG
from uavtrack.errors import DimensionError, InvalidValueError

DT = 0.04
K = 1250
T = np.arange(K) * DT


# --- Clopper–Pearson --------------------------------------------------------------------------------------------
def test_zero_failures_in_all_corners():
    lower, upper = clopper_pearson(0, 4096)
    assert lower == 0.0
    assert upper == pytest.approx(9.002e-4, abs=5e-8)
    assert upper == pytest.approx(1 - 0.025 ** (1 / 4096), rel=1e-12)
    lower, upper = clopper_pearson(0, 32768)
    assert lower == 0.0 and upper == pytest.approx(1.13e-4, abs=5e-7)
    assert upper == pytest.approx(1 - 0.025 ** (1 / 32768), rel=1e-12)
    # zero failures in N samples: upper ≈ 3/N (rule of three, 95 % one-sided ~ 3.7/N two-sided)
    assert clopper_pearson(0, 3000)[1] < 1.3e-3


def test_all_events_gives_upper_one():
    for n in (1, 7, 4096):
        lower, upper = clopper_pearson(n, n)
        assert upper == 1.0 and lower == pytest.approx(0.025 ** (1 / n), rel=1e-12)
    assert clopper_pearson(0, 0) == (0.0, 1.0)


def test_matches_scipy_binomtest_exact_on_a_grid():
    ks, ns, lowers, uppers = [], [], [], []
    for n in (1, 2, 5, 10, 64, 100, 4096):
        for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
            ks.append(k)
            ns.append(n)
            ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
            lowers.append(ci.low)
            uppers.append(ci.high)
    lower, upper = clopper_pearson(np.array(ks), np.array(ns))
    assert lower.shape == (len(ks),)
    # binomtest root-finds the tail equations (about 1e-9 relative), beta.ppf inverts them directly
    assert np.allclose(lower, lowers, rtol=1e-8, atol=1e-14)
    assert np.allclose(upper, uppers, rtol=1e-8, atol=1e-14)
    ci = stats.binomtest(3, 50).proportion_ci(confidence_level=0.9, method="exact")
    assert np.allclose(clopper_pearson(3, 50, confidence=0.9), (ci.low, ci.high), rtol=1e-9)


def test_clopper_pearson_broadcasts_and_validates():
    lower, upper = clopper_pearson(np.array([[0, 1], [2, 3]]), 10)
    assert lower.shape == upper.shape == (2, 2) and np.all(lower < upper)
    with pytest.raises(InvalidValueError, match="0 <= k <= n"):
        clopper_pearson(5, 4)
    with pytest.raises(InvalidValueError, match="confidence"):
        clopper_pearson(1, 4, confidence=1.0)
    with pytest.raises(InvalidValueError, match="whole numbers"):
        clopper_pearson(1.5, 4)


# --- settling ---------------------------------------------------------------------------------------------------
def _first_order(t0: float, start: float, target: float, tau: float) -> np.ndarray:
    """Exact first-order response from ``start`` to ``target`` beginning at ``t0`` (held before)."""
    elapsed = np.maximum(T - t0, 0.0)
    return target + (start - target) * np.exp(-elapsed / tau)


def _crossing(t0: float, start: float, target: float, tau: float, band: float = 0.05) -> float:
    """Time after t0 at which the first-order response enters the band, rounded up to a sample."""
    exact = tau * np.log(abs(start - target) / (band * abs(target)))
    first = int(np.ceil((t0 + exact) / DT - 1e-9))
    return first * DT - t0


@pytest.mark.parametrize("tau", [0.1, 0.37, 0.8, 2.0])
def test_first_order_responses_have_the_known_crossing(tau):
    y = _first_order(5.0, 0.0, 20 * DEG, tau)
    ts = settling_time(T, y, 5.0, 32.0, 20 * DEG)
    # first-order: enters ±5 % after tau ln 20 = 3 tau and stays; resolution one sample
    assert ts == pytest.approx(_crossing(5.0, 0.0, 20 * DEG, tau), abs=1e-9)
    assert 3 * tau * (1 - 1e-3) <= ts + 1e-9 <= 3 * tau * (1 + 1e-3) + DT


def test_negative_reference_uses_a_one_degree_band():
    # +20 -> -20 deg: the band is [-21, -19] deg, i.e. ±1 deg around -20
    y = _first_order(32.0, 20 * DEG, -20 * DEG, 0.5)
    ts = settling_time(T, y, 32.0, 50.0, -20 * DEG)
    exact = 0.5 * np.log(40.0 / 1.0)  # |start - target| / 1 deg
    assert ts == pytest.approx(_crossing(32.0, 20 * DEG, -20 * DEG, 0.5), abs=1e-9)
    assert exact <= ts < exact + DT
    # a constant -19.5 deg is inside from the first sample, -21.5 deg never
    assert settling_time(T, np.full(K, -19.5 * DEG), 32.0, 50.0, -20 * DEG) == 0.0
    assert settling_time(T, np.full(K, -21.5 * DEG), 32.0, 50.0, -20 * DEG) == np.inf
    assert settling_time(T, np.full(K, -20.99 * DEG), 32.0, 50.0, -20 * DEG) == 0.0


def test_leaving_the_band_restarts_and_never_settling_is_inf():
    y = _first_order(5.0, 0.0, 20 * DEG, 0.2)
    y_bump = y.copy()
    y_bump[500] = 22 * DEG  # one sample outside at t = 20 s
    assert settling_time(T, y_bump, 5.0, 32.0, 20 * DEG) == pytest.approx(501 * DT - 5.0, abs=1e-12)
    # a sample outside after the window end (t >= 32 s) does not count
    y_late = y.copy()
    y_late[800] = 0.0
    assert settling_time(T, y_late, 5.0, 32.0, 20 * DEG) == settling_time(T, y, 5.0, 32.0, 20 * DEG)
    # outside at the window's last sample (31.96 s) -> inf
    y_last = y.copy()
    y_last[799] = 0.0
    assert settling_time(T, y_last, 5.0, 32.0, 20 * DEG) == np.inf
    # an oscillation that never decays into the band
    assert settling_time(T, 20 * DEG * (1 + 0.1 * np.sin(T)), 5.0, 32.0, 20 * DEG) == np.inf
    # NaN counts as outside
    y_nan = y.copy()
    y_nan[700] = np.nan
    assert settling_time(T, y_nan, 5.0, 32.0, 20 * DEG) == pytest.approx(701 * DT - 5.0, abs=1e-12)


def test_settling_is_vectorized_over_corners():
    taus = np.array([0.1, 0.5, 1.0, 3.0])
    ys = np.stack([_first_order(5.0, 0.0, 20 * DEG, tau) for tau in taus])
    ys = np.vstack([ys, np.zeros((1, K))])
    ts = settling_time(T, ys, 5.0, 32.0, 20 * DEG)
    assert ts.shape == (5,)
    for row, tau in enumerate(taus):
        assert ts[row] == settling_time(T, ys[row], 5.0, 32.0, 20 * DEG)
        assert ts[row] == pytest.approx(_crossing(5.0, 0.0, 20 * DEG, tau), abs=1e-9)
    assert ts[-1] == np.inf


def test_settling_validation():
    with pytest.raises(InvalidValueError, match="nonzero"):
        settling_time(T, np.zeros(K), 5.0, 32.0, 0.0)
    with pytest.raises(InvalidValueError, match="no sample"):
        settling_time(T, np.zeros(K), 60.0, 70.0, 1.0)
    with pytest.raises(DimensionError, match="y must have shape"):
        settling_time(T, np.zeros((2, K - 1)), 5.0, 32.0, 1.0)
    with pytest.raises(InvalidValueError, match="band"):
        settling_time(T, np.zeros(K), 5.0, 32.0, 1.0, band=0.0)
    with pytest.raises(InvalidValueError, match="t_end > t_change"):
        SettlingWindow(5.0, 5.0, 1.0)


def _doublet(tau: float, overshoot: float) -> np.ndarray:
    """A roll doublet response: first-order with a damped oscillation, 0 -> +20 deg at 5 s, -> -20 deg at 32 s."""
    y = np.zeros(K)
    for t0, start, target, stop in ((5.0, 0.0, 20 * DEG, 32.0), (32.0, 20 * DEG, -20 * DEG, 50.0)):
        window = (t0 - 1e-9 <= T) & (stop > T)
        elapsed = T[window] - t0
        step = target - start
        y[window] = target - step * np.exp(-elapsed / tau) * np.cos(overshoot * elapsed)
    return y


def test_streaming_tracker_agrees_with_the_full_trajectory_form():
    rng = np.random.default_rng(3)
    rows = [_doublet(tau, w) for tau, w in ((0.2, 0.0), (0.5, 3.0), (1.5, 1.0), (4.0, 0.0), (0.3, 6.0))]
    ys = np.vstack([*rows, np.zeros((1, K)), 20 * DEG * (1 + 0.04 * rng.standard_normal((1, K)))])
    ys[2, 900] = np.nan
    tracker = SettlingTracker(ys.shape[0], DOUBLET_WINDOWS, dt=DT)
    for k in range(K):
        tracker.update(k, ys[:, k])
    streamed = tracker.result()
    full = np.column_stack([settling_time(T, ys, w.t_change, w.t_end, w.target) for w in DOUBLET_WINDOWS])
    assert streamed.shape == (ys.shape[0], 2)
    assert np.array_equal(streamed, full)  # bitwise, inf included
    assert np.all(np.isfinite(streamed[:5])) and np.all(np.isinf(streamed[5]))
    # tuples are accepted as windows
    again = SettlingTracker(ys.shape[0], [(5.0, 32.0, 20 * DEG), (32.0, 50.0, -20 * DEG)], dt=DT)
    for k in range(K):
        again.update(k, ys[:, k])
    assert np.array_equal(again.result(), streamed)


def test_streaming_tracker_validation():
    tracker = SettlingTracker(2)
    with pytest.raises(InvalidValueError, match="no sample"):
        tracker.result()
    tracker.update(0, np.zeros(2))
    with pytest.raises(InvalidValueError, match="increasing"):
        tracker.update(0, np.zeros(2))
    with pytest.raises(DimensionError, match=r"\(2,\)"):
        tracker.update(1, np.zeros(3))
