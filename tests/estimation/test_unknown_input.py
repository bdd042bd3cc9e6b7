"""Gillijns-De Moor filter, UDEB and the estimate's low-pass (thesis eqs. 3.3, 3.35-3.36).

See docs/theory/minimax-tracker.md.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.signal import lfilter, place_poles

from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.estimation import (
    GDMBelief,
    GillijnsDeMoorFilter,
    design_udeb,
    gdm_initial,
    gdm_predict,
    gdm_step,
    gdm_update,
    lowpass_coefficient,
    lowpass_step,
    run_gdm,
    udeb_correct,
    udeb_disturbance,
    udeb_predict,
    udeb_step,
)
from uavtrack.models import LinearSystem
from uavtrack.models.ultrastick import SAMPLE_TIME, lateral_model

RUNS = 200
STEPS = 40
N, M, P, Q = 4, 1, 3, 2
POLES = (0.5, 0.52, 0.54, 0.56, 0.58)


def _random_filter(seed: int = 7, **overrides) -> GillijnsDeMoorFilter:
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(N, N))
    A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    matrices = {
        "Phi": A, "B": rng.normal(size=(N, M)), "G": rng.normal(size=(N, Q)), "C": rng.normal(size=(P, N)),
        "W": np.diag(rng.uniform(0.01, 0.05, N)), "R_v": np.diag(rng.uniform(0.01, 0.05, P)),
    }
    matrices.update(overrides)
    return GillijnsDeMoorFilter(**matrices)


def _monte_carlo(truth: GillijnsDeMoorFilter, seed: int = 11):
    """RUNS noisy runs of ``truth`` with a large deterministic unknown input; true states, inputs, data."""
    rng = np.random.default_rng(seed)
    k = np.arange(STEPS)
    d = np.column_stack([3.0 * np.sin(0.3 * k), 2.0 * np.cos(0.7 * k) + 5.0 * (k > 15)])
    u = np.sin(0.2 * k)[:, None]
    x0_mean, P0 = rng.normal(size=N), 0.2 * np.eye(N)
    x = x0_mean + rng.multivariate_normal(np.zeros(N), P0, size=RUNS)
    xs, ys = np.empty((RUNS, STEPS, N)), np.empty((RUNS, STEPS, P))
    for i in range(STEPS):
        xs[:, i] = x
        ys[:, i] = x @ truth.C.T + rng.multivariate_normal(np.zeros(P), truth.R_v, size=RUNS)
        x = (x @ truth.Phi.T + u[i] @ truth.B.T + d[i] @ truth.G.T
             + rng.multivariate_normal(np.zeros(N), truth.W, size=RUNS))
    return xs, ys, np.broadcast_to(u, (RUNS, STEPS, M)), d, x0_mean, P0


def _bias_in_standard_errors(errors: np.ndarray) -> np.ndarray:
    """|mean| / (std / sqrt(runs)) per time and component of ``errors (runs, T, k)``."""
    return np.abs(errors.mean(axis=0)) / (errors.std(axis=0, ddof=1) / np.sqrt(errors.shape[0]))


def _variance_ratios(errors: np.ndarray, covariances: np.ndarray) -> np.ndarray:
    """Empirical over reported variance per component, pooled over time (standardized errors)."""
    standardized = errors / np.sqrt(np.diagonal(covariances, axis1=1, axis2=2))
    return standardized.reshape(-1, errors.shape[-1]).var(axis=0)


# --- Gillijns-De Moor filter ---------------------------------------------------------------------
def test_gdm_input_estimate_is_unbiased_for_an_arbitrary_input():
    filt = _random_filter()
    xs, ys, u, d, x0_mean, P0 = _monte_carlo(filt)
    run = run_gdm(filt, x0_mean, P0, u, ys)
    assert run.d_hat.shape == (RUNS, STEPS - 1, Q) and run.x_hat.shape == (RUNS, STEPS, N)
    # d_hat[k-1] estimates d[k-1] (computed at time k)
    bias = _bias_in_standard_errors(run.d_hat - d[:-1])
    assert np.all(bias[[0, 10, 20, STEPS - 2]] < 3.0), bias
    # the state estimate is unbiased too
    assert np.all(_bias_in_standard_errors(run.x_hat - xs)[[0, 10, 20, STEPS - 1]] < 3.0)


def test_gdm_bias_check_detects_a_wrong_disturbance_matrix():
    """The 3-standard-error check has the power to see a 10 % error in G."""
    truth = _random_filter()
    _, ys, u, d, x0_mean, P0 = _monte_carlo(truth)
    wrong = _random_filter(G=1.1 * truth.G)
    bias = _bias_in_standard_errors(run_gdm(wrong, x0_mean, P0, u, ys).d_hat - d[:-1])
    assert np.max(bias[[10, 20, STEPS - 2]]) > 3.0


def test_gdm_reported_covariances_match_the_empirical_ones():
    filt = _random_filter()
    xs, ys, u, d, x0_mean, P0 = _monte_carlo(filt)
    run = run_gdm(filt, x0_mean, P0, u, ys)
    ratios_d = _variance_ratios(run.d_hat - d[:-1], run.P_d)
    ratios_x = _variance_ratios(run.x_hat - xs, run.P_x)
    assert np.all((ratios_d > 0.8) & (ratios_d < 1.25)), ratios_d
    assert np.all((ratios_x > 0.8) & (ratios_x < 1.25)), ratios_x
    # at one time, every diagonal entry of the full empirical covariance
    k = STEPS - 2
    empirical_d = np.cov((run.d_hat[:, k] - d[k]).T)
    assert np.all(np.abs(np.diag(empirical_d) / np.diag(run.P_d[k]) - 1.0) < 0.25)
    # mean normalized estimation error squared of the input estimate is q on average
    errors = run.d_hat - d[:-1]
    nees = np.einsum("rti,tij,rtj->rt", errors, np.linalg.inv(run.P_d), errors)
    assert abs(nees.mean() / Q - 1.0) < 0.1


def test_gdm_covariance_check_detects_a_mis_modelled_noise():
    truth = _random_filter()
    _, ys, u, d, x0_mean, P0 = _monte_carlo(truth)
    wrong = _random_filter(R_v=4.0 * truth.R_v)
    run = run_gdm(wrong, x0_mean, P0, u, ys)
    assert np.any(_variance_ratios(run.d_hat - d[:-1], run.P_d) < 0.8)


def test_gdm_state_covariance_equals_the_closed_form_with_the_simple_gain():
    """P[k] = P- - P- C^T R~^-1 C P- + (G - K F) P_d (G - K F)^T with K = P- C^T R~^-1 (an independent form)."""
    filt = _random_filter()
    rng = np.random.default_rng(3)
    root = rng.normal(size=(N, N))
    prior = GDMBelief(x=rng.normal(size=N), P=root @ root.T + np.eye(N))
    posterior, _, P_d = gdm_update(filt, prior, rng.normal(size=P))
    C, G, Pm = filt.C, filt.G, prior.P
    R_tilde = C @ Pm @ C.T + filt.R_v
    F = C @ G
    K = Pm @ C.T @ np.linalg.inv(R_tilde)
    np.testing.assert_allclose(P_d, np.linalg.inv(F.T @ np.linalg.solve(R_tilde, F)), rtol=1e-10)
    expected = Pm - K @ C @ Pm + (G - K @ F) @ P_d @ (G - K @ F).T
    np.testing.assert_allclose(posterior.P, expected, rtol=1e-9, atol=1e-12)


def test_gdm_with_as_many_measurements_as_inputs_is_the_thesis_inversion():
    """C = I, p = q = n: d^[k-1] = G^-1 (y[k] - Phi y[k-1] - B u[k-1]) (thesis eq. 3.3) and x^[k] = y[k]."""
    rng = np.random.default_rng(5)
    model = lateral_model().discretize(SAMPLE_TIME)
    Phi, B, G = model.A[:2, :2], model.B[:2], model.G[:2]
    filt = GillijnsDeMoorFilter(Phi=Phi, B=B, G=G, C=np.eye(2), W=1e-4 * np.eye(2), R_v=1e-4 * np.eye(2))
    y_prev, y, u_prev = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    belief, d_hat, _ = gdm_step(filt, GDMBelief(x=y_prev, P=np.eye(2)), u_prev, y)
    np.testing.assert_allclose(d_hat, np.linalg.solve(G, y - Phi @ y_prev - B @ u_prev), rtol=1e-10)
    np.testing.assert_allclose(belief.x, y, rtol=1e-12)


def test_gdm_step_is_predict_then_update_and_batches_like_single_runs():
    filt = _random_filter()
    rng = np.random.default_rng(9)
    belief = GDMBelief(x=rng.normal(size=(3, N)), P=np.eye(N))
    u, y = rng.normal(size=(3, M)), rng.normal(size=(3, P))
    stepped, d_hat, P_d = gdm_step(filt, belief, u, y)
    for i in range(3):
        single, d_single, _ = gdm_update(filt, gdm_predict(filt, GDMBelief(x=belief.x[i], P=belief.P), u[i]), y[i])
        np.testing.assert_allclose(stepped.x[i], single.x, rtol=1e-12)
        np.testing.assert_allclose(d_hat[i], d_single, rtol=1e-12)
    assert P_d.shape == (Q, Q) and not P_d.flags.writeable


def test_gdm_rank_deficient_cg_raises():
    rng = np.random.default_rng(1)
    C = rng.normal(size=(P, N))
    g = rng.normal(size=N)
    with pytest.raises(InvalidValueError, match=r"rank\(C G\) = q = 2.*got rank\(C G\) = 1"):
        _random_filter(C=C, G=np.column_stack([g, 2.0 * g]))
    with pytest.raises(InvalidValueError, match=r"rank\(C G\)"):
        _random_filter(G=np.zeros((N, Q)))


def test_gdm_bad_shapes_name_the_argument():
    filt = _random_filter()
    with pytest.raises(DimensionError, match=r"^W must be"):
        _random_filter(W=np.eye(N + 1))
    with pytest.raises(DimensionError, match=r"^C must be"):
        _random_filter(C=np.ones((P, N + 1)))
    with pytest.raises(DimensionError, match=r"^R_v must be"):
        _random_filter(R_v=np.eye(P - 1))
    with pytest.raises(InvalidValueError, match=r"^R_v must be positive definite"):
        _random_filter(R_v=np.zeros((P, P)))
    belief = GDMBelief(x=np.zeros(N), P=np.eye(N))
    with pytest.raises(DimensionError, match=r"^u must be \(\.\.\., 1\)"):
        gdm_predict(filt, belief, np.zeros(2))
    with pytest.raises(DimensionError, match=r"^y must be \(\.\.\., 3\)"):
        gdm_update(filt, belief, np.zeros(2))
    with pytest.raises(DimensionError, match=r"^belief.x must be"):
        gdm_predict(filt, GDMBelief(x=np.zeros(N + 1), P=np.eye(N + 1)), np.zeros(M))
    with pytest.raises(DimensionError, match=r"^P must be"):
        GDMBelief(x=np.zeros(N), P=np.eye(N - 1))
    with pytest.raises(DimensionError, match=r"^x0 must be"):
        gdm_initial(filt, np.zeros(N - 1), np.eye(N), np.zeros(P))
    with pytest.raises(DimensionError, match=r"^P0 must be"):
        run_gdm(filt, np.zeros(N), np.eye(2), np.zeros((5, M)), np.zeros((5, P)))
    with pytest.raises(DimensionError, match=r"^u must be \(\.\.\., T, m\) with the T = 5"):
        run_gdm(filt, np.zeros(N), np.eye(N), np.zeros((4, M)), np.zeros((5, P)))
    with pytest.raises(DimensionError, match=r"^y must be"):
        run_gdm(filt, np.zeros(N), np.eye(N), np.zeros((5, M)), np.zeros((5, P + 1)))
    with pytest.raises(DimensionError, match=r"T >= 2"):
        run_gdm(filt, np.zeros(N), np.eye(N), np.zeros((1, M)), np.zeros((1, P)))


def test_gdm_from_system_needs_a_discrete_model():
    with pytest.raises(InvalidValueError, match=r"discrete"):
        GillijnsDeMoorFilter.from_system(lateral_model(), W=np.eye(3), R_v=np.eye(3))
    filt = GillijnsDeMoorFilter.from_system(lateral_model().discretize(SAMPLE_TIME), W=np.eye(3), R_v=np.eye(3))
    assert (filt.n, filt.m, filt.p, filt.q) == (3, 2, 3, 2)


# --- low-pass -------------------------------------------------------------------------------------
@pytest.mark.parametrize(("time_constant", "dt"), [(0.32, 0.04), (1.5, 0.02)])
def test_lowpass_equals_python_control_zoh(time_constant, dt):
    discrete = control.c2d(control.tf([1.0], [time_constant, 1.0]), dt, method="zoh")
    num, den = (np.ravel(np.squeeze(v)) for v in control.tfdata(discrete))
    a = lowpass_coefficient(time_constant, dt)
    np.testing.assert_allclose(den / den[0], [1.0, -a], rtol=1e-12)
    np.testing.assert_allclose(np.trim_zeros(num / den[0], "f"), [1.0 - a], rtol=1e-12)
    signal = np.random.default_rng(2).normal(size=(60, 2))
    state, outputs = np.zeros(2), []
    for value in signal:
        out, state = lowpass_step(state, value, a)
        outputs.append(out)
    b = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]  # (1 - a) z^-1 / (1 - a z^-1)
    expected = lfilter(b, den / den[0], signal, axis=0)
    np.testing.assert_allclose(np.array(outputs), expected, rtol=1e-10, atol=1e-14)


def test_lowpass_rejects_bad_time_constants():
    with pytest.raises(InvalidValueError, match=r"time_constant"):
        lowpass_coefficient(0.0)
    with pytest.raises(InvalidValueError, match=r"dt"):
        lowpass_coefficient(0.32, -0.04)


# --- UDEB -----------------------------------------------------------------------------------------
def _aircraft() -> LinearSystem:
    return lateral_model().discretize(SAMPLE_TIME)


@pytest.mark.parametrize("poles", [POLES, (0.3, 0.4, 0.6 + 0.1j, 0.6 - 0.1j, 0.7)])
def test_udeb_places_the_requested_estimator_poles(poles):
    udeb = design_udeb(_aircraft(), poles=poles)
    assert udeb.L.shape == (5, 3) and udeb.state_dim == 5
    placed = np.sort_complex(np.linalg.eigvals(udeb.A_a - udeb.L @ udeb.C_a @ udeb.A_a))
    np.testing.assert_allclose(placed, np.sort_complex(np.asarray(poles)), atol=1e-8)
    np.testing.assert_allclose(np.sort_complex(udeb.estimator_eigenvalues), placed, atol=1e-12)
    # by duality it is scipy's placement on (A_a^T, A_a^T C_a^T)
    oracle = place_poles(udeb.A_a.T, udeb.A_a.T @ udeb.C_a.T, np.asarray(poles)).gain_matrix
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(udeb.A_a - oracle.T @ udeb.C_a @ udeb.A_a)),
                               placed, atol=1e-8)


def test_udeb_step_is_the_thesis_equation():
    udeb = design_udeb(_aircraft(), poles=POLES)
    rng = np.random.default_rng(4)
    x_a, u, y = rng.normal(size=5), rng.normal(size=2), rng.normal(size=3)
    A, B, C, L = udeb.A_a, udeb.B_a, udeb.C_a, udeb.L
    expected = (A - L @ C @ A) @ x_a + L @ y + (B - L @ C @ B) @ u
    np.testing.assert_allclose(udeb_step(udeb, x_a, u, y), expected, rtol=1e-12)
    np.testing.assert_allclose(udeb_correct(udeb, udeb_predict(udeb, x_a, u), y), expected, rtol=1e-12)


def test_udeb_recovers_a_constant_input_disturbance_exactly():
    """Noise-free aircraft with a constant torque d: x^_d converges to the equivalent input B^+ G d."""
    model = _aircraft()
    udeb = design_udeb(model, poles=POLES)
    rng = np.random.default_rng(6)
    d = np.array([0.05, -0.03])
    x, x_a = rng.normal(size=3) * 0.1, np.zeros(5)
    for _ in range(150):
        u = rng.normal(size=2) * 0.05
        x = model.A @ x + model.B @ u + model.G @ d
        x_a = udeb_step(udeb, x_a, u, model.C @ x)
    equivalent = np.linalg.lstsq(model.B, model.G @ d, rcond=None)[0]
    np.testing.assert_allclose(model.B @ equivalent, model.G @ d, rtol=1e-9)  # G d lies in range(B)
    np.testing.assert_allclose(udeb_disturbance(udeb, x_a), equivalent, rtol=1e-9)
    np.testing.assert_allclose(x_a[:3], x, atol=1e-12)


def test_separation_principle_for_state_feedback_with_udeb_cancellation():
    """Loop of x[k+1] = Phi x + B u, u = -K x^ - x^_d with the UDEB: eig = eig(Phi - B K) U estimator poles."""
    model = _aircraft()
    udeb = design_udeb(model, poles=POLES)
    Phi, B = model.A, model.B
    K = place_poles(Phi, B, [0.8, 0.75, 0.7]).gain_matrix
    K_a = np.hstack([K, np.eye(2)])
    A_a, B_a, C_a, L = udeb.A_a, udeb.B_a, udeb.C_a, udeb.L
    # state [x; x^a]: y[k+1] = C x[k+1] = C (Phi x + B u) feeds the current estimator
    explicit = np.block([
        [Phi, -B @ K_a],
        [L @ C_a[:, :3] @ Phi, (A_a - L @ C_a @ A_a) - (B_a - L @ C_a @ B_a) @ K_a - L @ C_a[:, :3] @ B @ K_a],
    ])
    # the same matrix column by column from the estimator's own step function
    columns = []
    for e in np.eye(8):
        x, x_a = e[:3], e[3:]
        u = -K_a @ x_a
        x_next = Phi @ x + B @ u
        columns.append(np.concatenate([x_next, udeb_step(udeb, x_a, u, model.C @ x_next)]))
    np.testing.assert_allclose(np.column_stack(columns), explicit, atol=1e-12)
    closed = np.sort_complex(np.linalg.eigvals(explicit))
    union = np.sort_complex(np.concatenate([np.linalg.eigvals(Phi - B @ K), np.asarray(POLES)]))
    np.testing.assert_allclose(closed, union, atol=1e-7)


def test_udeb_rejects_bad_designs():
    model = _aircraft()
    with pytest.raises(InvalidValueError, match=r"poles must hold n \+ m = 3 \+ 2 = 5"):
        design_udeb(model, poles=POLES[:4])
    with pytest.raises(InvalidValueError, match=r"inside the unit circle"):
        design_udeb(model, poles=(0.5, 0.6, 0.7, 0.8, 1.0))
    with pytest.raises(InvalidValueError, match=r"conjugate pairs"):
        design_udeb(model, poles=(0.5, 0.6, 0.7, 0.8, 0.5 + 0.1j))
    with pytest.raises(InvalidValueError, match=r"repeat at most"):
        design_udeb(model, poles=(0.5,) * 5)
    with pytest.raises(InvalidValueError, match=r"discrete"):
        design_udeb(lateral_model(), poles=POLES)
    with pytest.raises(InvalidValueError, match=r"not observable"):
        design_udeb(model, poles=POLES, C=np.array([[0.0, 1.0, 0.0]]))  # phi unseen
    with pytest.raises(DimensionError, match=r"^C must be"):
        design_udeb(model, poles=POLES, C=np.eye(4))
    udeb = design_udeb(model, poles=POLES)
    with pytest.raises(DimensionError, match=r"x_a must be"):
        udeb_predict(udeb, np.zeros(4), np.zeros(2))
    with pytest.raises(DimensionError, match=r"prediction must be"):
        udeb_correct(udeb, np.zeros(5), np.zeros(2))
