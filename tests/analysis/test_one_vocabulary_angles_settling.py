"""One angle-wrapping rule and one settling-time rule, and the copies that must stay equal to them.

``uavtrack.conventions.wrap_angle`` is the one wrapping rule (``[-pi, pi)``, optionally ``(-pi, pi]``);
the compiled EKF kernels keep a twin that numba can compile. ``uavtrack.analysis.metrics.settling_time``
(with :func:`~uavtrack.analysis.metrics.settling_index`) is the one settling rule; the streaming settling
times of the robustness engine, its fused kernel and :class:`SettlingTracker` must agree with it.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from uavtrack.analysis import metrics
from uavtrack.analysis import quadrotor_metrics as qm
from uavtrack.analysis.robustness.statistics import SettlingTracker, SettlingWindow
from uavtrack.analysis.robustness.statistics import settling_time as campaign_settling_time
from uavtrack.conventions import DEG, wrap_angle
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.attitude.kernels import KERNELS
from uavtrack.sim.fixed_wing import guidance

# ------------------------------------------------------------------------------------------ angles

_PI = math.pi
GRID = [0.0, -0.0, _PI, -_PI, 2 * _PI, -2 * _PI, 3 * _PI, -3 * _PI, 100 * _PI, -100 * _PI, _PI / 2, -_PI / 2,
        math.nextafter(_PI, 0.0), math.nextafter(-_PI, 0.0), math.nextafter(_PI, 4.0), math.nextafter(-_PI, -4.0),
        1e-300, -1e-300, 1e-17, -1e-17, 7.0, -7.0, 1e3, -1e3, 1e6 + 0.5, -1e6 - 0.5, 1e15, -1e15, 1e300,
        math.nan, math.inf, -math.inf]
GRID += [float(v) for v in np.random.default_rng(14).uniform(-50.0, 50.0, 200)]


def _same(a: float, b: float) -> bool:
    """Bitwise equality of floats (NaN equals NaN; the sign of zero counts)."""
    return np.float64(a).tobytes() == np.float64(b).tobytes()


def _old_quadrotor_wrap(angle):
    a = np.asarray(angle, dtype=float)
    wrapped = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_float_path_is_bit_identical_to_the_array_path():
    array = wrap_angle(np.array(GRID))
    for angle, expected in zip(GRID, array, strict=True):
        scalar = wrap_angle(angle)
        assert type(scalar) is float
        assert _same(scalar, expected), angle
    right = wrap_angle(np.array(GRID), closed="right")
    for angle, expected in zip(GRID, right, strict=True):
        assert _same(wrap_angle(angle, closed="right"), expected), angle


def test_wrap_angle_intervals():
    finite = np.array([v for v in GRID if math.isfinite(v) and abs(v) < 1e15])
    left, right = wrap_angle(finite), wrap_angle(finite, closed="right")
    assert np.all((left >= -np.pi) & (left <= np.pi)) and not np.any(right == -np.pi)
    assert wrap_angle(_PI) == -_PI and wrap_angle(-_PI) == -_PI
    assert wrap_angle(_PI, closed="right") == _PI and wrap_angle(-_PI, closed="right") == _PI
    assert math.isnan(wrap_angle(math.nan)) and math.isnan(wrap_angle(math.inf))
    np.testing.assert_allclose(np.cos(left), np.cos(finite), atol=1e-9)
    np.testing.assert_allclose(np.sin(right), np.sin(finite), atol=1e-9)
    with pytest.raises(InvalidValueError):
        wrap_angle(1.0, closed="both")  # type: ignore[call-overload]


def test_non_float_inputs_keep_the_numpy_path():
    assert isinstance(wrap_angle(np.float64(7.0)), np.floating)
    assert wrap_angle(np.array([[7.0, -7.0]])).shape == (1, 2)
    assert _same(float(wrap_angle(7)), wrap_angle(7.0))  # an int goes through NumPy, same value


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_old_copies_equal_the_one_rule():
    """The removed copies (scalar guidance copy, quadrotor ``(-pi, pi]``) give what the one rule gives (with
    ``closed="right"`` for the quadrotor's; its yaw error now uses the default, which no result depends on)."""
    assert guidance.wrap_angle is wrap_angle
    for angle in GRID:
        old_scalar = (angle + math.pi) % (2.0 * math.pi) - math.pi  # the former guidance copy
        assert _same(guidance.wrap_angle(angle), old_scalar), angle
    np.testing.assert_array_equal(wrap_angle(np.array(GRID), closed="right"), _old_quadrotor_wrap(np.array(GRID)))


@pytest.fixture(scope="module", params=["numpy", "numba"])
def kernels(request):
    if request.param == "numpy":
        return KERNELS
    numba = pytest.importorskip("numba")
    from uavtrack.estimation.attitude.kernels import build_kernels

    return build_kernels(numba.njit)


def test_kernel_wrap_is_the_twin_of_wrap_angle(kernels):
    for angle in GRID:
        assert _same(kernels.wrap(angle), wrap_angle(angle)), angle


def _old_doublet_settling(t, y, target, start, stop, band=0.05):
    inside = np.abs(y[start:stop] - target) <= band * abs(target)
    if not inside[-1]:
        return float("inf")
    outside = np.flatnonzero(~inside)
    first_good = 0 if outside.size == 0 else int(outside[-1]) + 1
    return float(first_good * (t[1] - t[0]))


def _old_quadrotor_settling(x, reference, t, band=qm.SETTLING_BAND):
    e = np.max(np.abs(qm.tracking_error(x, reference, qm.POSITION)), axis=1)
    times = np.asarray(t, dtype=float)
    outside = np.nonzero(e > band)[0]
    if outside.size == 0:
        return 0.0
    return float(times[min(outside[-1] + 1, times.size - 1)])


def _signals(rng, K, target):
    """Random responses around ``target`` plus the edge cases: never settles, settles at the first sample,
    leaves and re-enters the band, NaN samples."""
    width = 0.05 * abs(target)
    cases = [target + width * rng.uniform(-2.0, 2.0, K) for _ in range(20)]
    cases += [target + width * rng.uniform(-2.0, 2.0, K) * np.exp(-np.arange(K) / rng.uniform(2, K)) for _ in range(20)]
    cases.append(np.zeros(K))  # never settles
    cases.append(np.full(K, target))  # settles at the first sample
    cases.append(np.full(K, target + width))  # on the band edge: inside
    spike = np.full(K, target)
    spike[K // 2] = target + 3 * width  # leaves and re-enters the band
    cases.append(spike)
    last = np.full(K, target)
    last[-1] = target - 3 * width  # leaves at the last sample: never settles
    cases.append(last)
    nan = np.full(K, target)
    nan[K // 3] = np.nan  # a NaN counts as outside
    cases.append(nan)
    return cases


def test_doublet_settling_is_unchanged():
    rng = np.random.default_rng(1)
    t = np.arange(60) * 0.04
    for target in (20.0 * DEG, -20.0 * DEG, 1.0):
        for y in _signals(rng, 60, target):
            for start, stop in ((0, 60), (5, 40), (59, 60), (10, 11)):
                old = _old_doublet_settling(t, y, target, start, stop)
                assert _same(metrics.settling_time(t, y, target, start, stop), old)


def test_settling_time_options():
    t = np.arange(5) * 0.5
    y = np.array([3.0, 2.0, 0.5, 0.0, 0.2])
    assert metrics.settling_time(t, y, 0.0, band=0.25, band_kind="absolute") == 1.5
    assert metrics.settling_time(t, y, 0.0, band=0.1, band_kind="absolute") == math.inf
    assert metrics.settling_time(t, y, 0.0, band=0.1, band_kind="absolute", never="final") == 2.0
    assert metrics.settling_time(t, y, 0.0, band=10.0, band_kind="absolute") == 0.0
    assert metrics.settling_time(t, y, 0.0, band=0.25, band_kind="absolute", clock="samples") == 1.5
    assert metrics.settling_index(np.vstack([y, y[::-1]]), 0.0, 0, 5, band=0.6, band_kind="absolute").tolist() == [2, 5]
    for bad in ({"never": "last"}, {"clock": "time"}, {"band_kind": "both"}):
        with pytest.raises(InvalidValueError):
            metrics.settling_time(t, y, 1.0, **bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError):
        metrics.settling_time(t, y, 1.0, 3, 3)


def test_quadrotor_settling_is_unchanged():
    rng = np.random.default_rng(2)
    K = 80
    t = np.arange(K) * 0.01
    reference = np.zeros((K, 12))
    reference[:, :3] = rng.normal(size=3)
    for y in _signals(rng, K, 1.0):
        x = reference.copy()
        x[:, rng.integers(3)] += (y - 1.0) * rng.uniform(0.5, 2.0)  # position error around 0, band 5 cm
        x[:, 5] = rng.normal(size=K)  # yaw does not count
        for band in (qm.SETTLING_BAND, 0.01):
            assert _same(qm.settling_time(x, reference, t, band), _old_quadrotor_settling(x, reference, t, band))


def test_settling_tracker_agrees_with_the_one_rule():
    """The streaming tracker of the campaigns (its own time origin ``t_change``) against settling_time."""
    rng = np.random.default_rng(3)
    dt, K = 0.04, 100
    t = np.arange(K) * dt
    windows = (SettlingWindow(0.8, 2.4, 0.3), SettlingWindow(2.4, 10.0, -0.3))
    bounds = [(20, 60), (60, 100)]
    rows = []
    for w, (start, stop) in enumerate(bounds):
        for y in _signals(rng, stop - start, windows[w].target):
            row = np.full(K, np.nan)
            row[start:stop] = y
            rows.append((w, row))
    Y = np.array([row for _, row in rows])
    tracker = SettlingTracker(len(rows), windows, dt=dt)
    for k in range(K):
        tracker.update(k, Y[:, k])
    streamed = tracker.result()
    for n, (w, row) in enumerate(rows):
        start, stop = bounds[w]
        one = metrics.settling_time(t, row, windows[w].target, start, stop)
        assert streamed[n, w] == pytest.approx(one, abs=1e-12, rel=0)  # inf only equals inf
        batch = campaign_settling_time(t, row, windows[w].t_change, windows[w].t_end, windows[w].target)
        assert _same(streamed[n, w], batch)


def _injected_run(compiled: bool):
    """The robustness engine on plants whose roll is a prescribed signal: ``A = B = 0`` and the disturbance
    columns written into ``phi``, so ``phi_k = G[n, 2] . d_(k-1)`` whatever the controller does."""
    from uavtrack.analysis.robustness.corners import corner_values
    from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS
    from uavtrack.experiments.config import CONFIGS
    from uavtrack.sim.linear.batch import PlantBatch
    from uavtrack.sim.linear.scenario import roll_doublet
    from uavtrack.sim.robust.corner_plants import corner_plants
    from uavtrack.sim.robust.engine import _settling_windows, simulate_corners
    from uavtrack.sim.robust.linear_form import linear_form

    controller = CONFIGS["lq-tracker"]().controller()
    scenario = roll_doublet(disturbances=False)
    K = scenario.steps
    rng = np.random.default_rng(4)
    d = np.zeros((K, 2))
    d[:-1, 0] = scenario.reference[1:, 0]  # phi_k = reference_k for the first channel
    d[:, 1] = rng.uniform(-1.0, 1.0, K) * 0.05 * 20.0 * DEG * np.exp(-(np.arange(K) % 675) / rng.uniform(50, 400))
    d[600, 1] = 0.1  # a late excursion that re-enters the band
    scenario = replace(scenario, disturbance=d)
    weights = [(1.0, 0.0), (0.0, 0.0), (1.0, 1.0), (1.0, 0.2)] + [(1.0, float(b)) for b in rng.uniform(0, 3, 12)]
    values = corner_values(LQ_PARAMETERS, 0.0, np.arange(len(weights)))
    base = corner_plants({p.name: values[:, j] for j, p in enumerate(LQ_PARAMETERS)})
    G = np.zeros_like(base.G)
    G[:, 2, :] = np.array(weights)
    plants = PlantBatch(A=np.zeros_like(base.A), B=np.zeros_like(base.B), G=G, C=base.C, dt=base.dt, input_delay=0,
                        input_limits=base.input_limits, name="injected")
    run = simulate_corners(plants, controller, scenario, form=linear_form(controller, 3), compiled=compiled)
    phi = np.vstack([np.zeros((1, len(weights))), d[:-1] @ np.array(weights).T]).T
    return run, phi, scenario, _settling_windows(scenario)


@pytest.mark.parametrize("compiled", [False, True])
def test_robust_engine_settling_agrees_with_the_one_rule(compiled):
    if compiled:
        from uavtrack.sim.robust import kernel as robust_kernel

        if not robust_kernel.AVAILABLE:
            pytest.skip("the compiled kernel needs numba ([fast] extra)")
    run, phi, scenario, windows = _injected_run(compiled)
    t = np.arange(scenario.steps) * scenario.dt
    assert not run.diverged.any()
    expected = np.array([[metrics.settling_time(t, row, target, start, end) for start, end, target in windows]
                         for row in phi])
    np.testing.assert_array_equal(run.settling, expected)
    assert run.settling[0].tolist() == [0.0, 0.0]  # settles at the first sample
    assert np.isinf(run.settling[1]).all()  # never settles
    assert np.isfinite(run.settling).sum() > 4 and np.isinf(run.settling[2:]).any()  # random: both outcomes
