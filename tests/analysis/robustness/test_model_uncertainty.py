"""Derivative samples of a campaign on an identified model: the normal draws, the k-sigma ellipsoids, the runs.

Properties, not numbers: the draws' mean and covariance agree with the given ones to their sampling error,
every ellipsoid point lies on its ellipsoid to 1e-9, a semidefinite covariance keeps every point in
``theta_hat + range(Sigma)``, a zero covariance gives the estimate exactly, and the streams do not depend on
how the sample ids are cut into chunks.
"""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.model_uncertainty import (
    DerivativeUncertainty,
    check_campaign_model,
    derivative_samples,
    derivative_uncertainty,
    ellipsoid_points,
    model_layout,
    model_parameter_set,
    model_run_values,
    non_identified,
    normal_samples,
    runs_per_sample,
)
from uavtrack.errors import InvalidValueError
from uavtrack.models.aircraft_file import load_aircraft_model, model_from_text, packaged_model_text
from uavtrack.models.ultrastick import NOMINAL
from uavtrack.sim.robust.corner_plants import DEFAULT_LAYOUT

NAMES = ("Lp", "Nr", "Lda", "Ndr")


def _covariance(seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    sd = np.array([abs(getattr(NOMINAL, name)) * 0.08 for name in NAMES])
    factor = rng.normal(size=(4, 4))
    spread = factor @ factor.T + 4.0 * np.eye(4)
    correlation = spread / np.sqrt(np.outer(np.diag(spread), np.diag(spread)))
    return np.outer(sd, sd) * correlation


def _uncertainty(covariance: np.ndarray | None = None) -> DerivativeUncertainty:
    estimate = np.array([getattr(NOMINAL, name) for name in NAMES])
    return DerivativeUncertainty(NAMES, estimate, _covariance() if covariance is None else covariance)


def _semidefinite() -> np.ndarray:
    full = _covariance()
    values, vectors = np.linalg.eigh(full)
    values[:2] = 0.0  # rank 2
    return vectors @ np.diag(values) @ vectors.T


def test_normal_samples_have_the_given_mean_and_covariance() -> None:
    u = _uncertainty()
    n = 20_000
    draws = normal_samples(u, n, seed=11)
    sd = np.sqrt(np.diag(u.covariance))
    # the mean to 5 standard errors, the covariance entries to 5 of their standard errors (normal theory)
    assert np.all(np.abs(draws.mean(axis=0) - u.estimate) <= 5.0 * sd / np.sqrt(n))
    empirical = np.cov(draws.T)
    se = np.sqrt((u.covariance**2 + np.outer(np.diag(u.covariance), np.diag(u.covariance))) / (n - 1))
    assert np.all(np.abs(empirical - u.covariance) <= 5.0 * se)


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("kind", ["full", "semidefinite"])
def test_ellipsoid_points_satisfy_the_quadratic_form(k: int, kind: str) -> None:
    u = _uncertainty(_covariance() if kind == "full" else _semidefinite())
    points = ellipsoid_points(u, k, 200, seed=5)
    assert np.max(np.abs(u.quadratic_form(points) - k**2)) <= 1e-9
    m = u.rank
    assert m == (4 if kind == "full" else 2)
    axes = points[: 2 * m] - u.estimate  # the principal-axis points come first: +- k sqrt(lambda_i) u_i
    expected = np.repeat(k * np.sqrt(u.eigenvalues)[:, None] * u.axes.T, 2, axis=0) * np.tile([[1.0], [-1.0]], (m, 1))
    np.testing.assert_allclose(axes, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    # the direct quadratic form with the full inverse agrees where Sigma is invertible
    if kind == "full":
        d = points - u.estimate
        direct = np.einsum("ni,ij,nj->n", d, np.linalg.inv(u.covariance), d)
        np.testing.assert_allclose(direct, k**2, rtol=1e-9)


def test_semidefinite_covariance_keeps_samples_in_its_range() -> None:
    u = _uncertainty(_semidefinite())
    _, vectors = np.linalg.eigh(u.covariance)
    null = vectors[:, :2]
    for group in ("mc", "k1", "k3"):
        deviation = derivative_samples(u, group, 500, seed=2) - u.estimate
        assert np.max(np.abs(deviation @ null)) <= 1e-10 * np.abs(deviation).max()
    draws = normal_samples(u, 20_000, seed=4)
    np.testing.assert_allclose(np.cov(draws.T), u.covariance, atol=0.1 * np.abs(u.covariance).max())


def test_zero_covariance_gives_the_estimate_exactly() -> None:
    u = _uncertainty(np.zeros((4, 4)))
    assert u.rank == 0
    for group in ("mc", "k1", "k2", "k3"):
        samples = derivative_samples(u, group, 32, seed=0)
        assert np.array_equal(samples, np.repeat(u.estimate[None, :], 32, axis=0))


def test_samples_do_not_depend_on_the_chunking() -> None:
    u = _uncertainty()
    for group in ("mc", "k2"):
        whole = derivative_samples(u, group, 40, seed=9)
        parts = np.vstack([derivative_samples(u, group, np.arange(a, b), seed=9) for a, b in ((0, 7), (7, 40))])
        assert np.array_equal(whole, parts)
    assert not np.array_equal(normal_samples(u, 8, seed=9), normal_samples(u, 8, seed=10))


def test_runs_combine_each_sample_with_the_thesis_corners_of_the_other_parameters() -> None:
    model = load_aircraft_model("NOMINAL")
    parameters = model_parameter_set(model, with_inertias=False)
    rest = non_identified(parameters)
    assert [p.name for p in rest] == ["T_act", "xi_act", "T_d", "T_e"]
    per_sample = runs_per_sample(parameters)
    assert per_sample == 16
    u = _uncertainty()
    runs = np.arange(3 * per_sample)
    values = model_run_values(parameters, u, "mc", 35.0, runs, seed=1)
    names = [p.name for p in parameters]
    drawn = normal_samples(u, 3, seed=1)
    for j, name in enumerate(NAMES):
        np.testing.assert_array_equal(values[:, names.index(name)], np.repeat(drawn[:, j], per_sample))
    fixed = [name for name in names[:8] if name not in NAMES]
    for name in fixed:  # derivatives without an uncertainty stay at their estimates
        assert np.all(values[:, names.index(name)] == getattr(model.parameters, name))
    columns = [names.index(p.name) for p in rest]
    expected = corner_values(rest, 35.0, np.tile(np.arange(per_sample), 3))
    np.testing.assert_array_equal(values[:, columns], expected)


def test_model_layout_of_the_nominal_model_is_the_default_layout() -> None:
    assert model_layout(load_aircraft_model("NOMINAL")) == DEFAULT_LAYOUT


def test_the_model_table_is_read_and_checked() -> None:
    text = packaged_model_text("NOMINAL") + "\n[uncertainty.standard_errors]\nLp = 0.8\nNdr = 4.0\n"
    model = model_from_text(text, "test")
    u = derivative_uncertainty(model)
    assert u.names == ("Lp", "Ndr") and np.allclose(np.diag(u.covariance), [0.64, 16.0])
    check_campaign_model(model, with_inertias=True, sample_time=0.04)
    with pytest.raises(InvalidValueError, match="no \\[uncertainty\\] table"):
        check_campaign_model(load_aircraft_model("NOMINAL"), with_inertias=False, sample_time=0.04)
    with pytest.raises(InvalidValueError, match="samples at"):
        check_campaign_model(model, with_inertias=False, sample_time=0.02)
