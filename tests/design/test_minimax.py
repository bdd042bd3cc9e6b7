"""The LQ minimax tracker (thesis Chapter 3; docs/theory/minimax-tracker.md)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavtrack.design import PolePlacement, PrestabilizeLQR, design_lq_tracker
from uavtrack.design.minimax import critical_gamma, design_minimax_tracker
from uavtrack.errors import DimensionError, InfeasibleAttenuationError, InvalidValueError
from uavtrack.estimation.inversion_ude import design_inversion_ude
from uavtrack.experiments.config import LQTrackerConfig, MinimaxConfig
from uavtrack.linalg.game_riccati import solve_game_dare
from uavtrack.models import LinearSystem
from uavtrack.models.ultrastick import INPUT_LIMITS, truth_plant
from uavtrack.sim import Scenario, roll_doublet, simulate

DEG = np.pi / 180


@pytest.fixture(scope="module")
def lq_config():
    return LQTrackerConfig()


def _weights(config):
    return {"Q1": np.diag(config.Q1_diag), "Q2": np.diag(config.Q2_diag), "R": np.diag(config.R_diag),
            "prestabilize": config.prestabilize.to_spec()}


def test_gains_tend_to_the_lq_tracker_as_gamma_grows(model, lq_config):
    lq = design_lq_tracker(model, **_weights(lq_config))
    errors = []
    for gamma in (1e1, 1e2, 1e3, 1e4):
        minimax = design_minimax_tracker(model, **_weights(lq_config), R_d=np.eye(4), gamma=gamma)
        errors.append(max(np.abs(getattr(minimax, k) - getattr(lq, k)).max() / np.abs(getattr(lq, k)).max()
                          for k in ("K_x", "K_S2", "K_r")))
    assert errors[-1] < 1e-5
    assert all(b < a for a, b in itertools.pairwise(errors))


def test_k_d_is_minus_identity_when_the_disturbance_enters_through_b(rng):
    A = np.array([[1.0, 0.1], [0.0, 0.7]])
    B = np.array([[0.0, 0.2], [1.0, 0.3]])
    system = LinearSystem(A=A, B=B, C=[[1.0, 0.0]], G=B, dt=0.1)
    design = design_minimax_tracker(system, Q1=np.eye(2), Q2=[[1.0]], R=np.eye(2), R_d=np.eye(4),
                                    prestabilize=PolePlacement(poles=(0.5, 0.4)))
    np.testing.assert_allclose(design.K_d, -np.eye(2), atol=1e-12)


def test_zero_steady_state_error_with_a_perfect_estimate(model, lq_config):
    design = MinimaxConfig().design()
    for reference, disturbance in (([10 * DEG, 0.0], [0.05, 0.01]), ([-5 * DEG, 0.0], [-0.1, 0.08])):
        x_ss, _ = design.steady_state(reference, disturbance)
        phi = (model.C @ x_ss)[0]
        assert abs(phi - reference[0]) <= 1e-9 * abs(reference[0])


def test_zero_steady_state_error_with_the_converged_ude():
    controller = MinimaxConfig().controller()
    steps = 2500
    reference = np.tile([10 * DEG, 0.0], (steps, 1))
    disturbance = np.tile([0.05, -0.03], (steps, 1))
    scenario = Scenario(0.04, reference, disturbance, ("phi", "r_bar"), "constant")
    for plant in ("design", "thesis"):
        result = simulate(truth_plant(plant), controller, scenario)
        assert abs(result.output("phi")[-1] - 10 * DEG) < 1e-9 * 10 * DEG, plant


def test_lq_tracker_alone_keeps_a_steady_error_under_the_same_disturbance(tracker):
    steps = 2500
    scenario = Scenario(0.04, np.tile([10 * DEG, 0.0], (steps, 1)), np.tile([0.05, -0.03], (steps, 1)),
                        ("phi", "r_bar"), "constant")
    result = simulate(truth_plant("thesis"), tracker.controller((0, 1, 2), INPUT_LIMITS), scenario)
    assert abs(result.output("phi")[-1] - 10 * DEG) > 0.1 * DEG


def test_thesis_plant_acceptance_with_disturbances():
    result = simulate(truth_plant("thesis"), MinimaxConfig().controller(), roll_doublet(disturbances=True))
    from uavtrack.analysis import roll_doublet_metrics

    metrics = roll_doublet_metrics(result)
    assert result.status == "ok" and not metrics.saturated
    assert abs(metrics.e_phi_31s_deg) < 0.1 and abs(metrics.e_phi_end_deg) < 0.1


def test_separation_of_controller_and_estimator_eigenvalues():
    # A plant the estimator models exactly (all states measured, no delay): the closed loop's
    # eigenvalues are those of A - B K_x, the low-pass poles and the estimator's deadbeat zeros.
    A = np.array([[0.9, 0.1], [0.05, 0.8]])
    B = np.array([[0.5, 0.0], [0.1, 0.4]])
    G = np.array([[0.3, 0.1], [0.0, 0.2]])
    system = LinearSystem(A=A, B=B, C=[[1.0, 0.0], [0.0, 1.0]], G=G, dt=0.04)
    design = design_minimax_tracker(system, Q1=np.eye(2), Q2=np.eye(2), R=np.eye(2), R_d=np.eye(4),
                                    prestabilize=PolePlacement(poles=(0.6, 0.5)))
    estimator = design_inversion_ude(system, measured=(0, 1), input_delay=0)
    controller = design.controller(estimator)
    size = 2 + controller.initial_memory().size
    closed = np.empty((size, size))
    zero = np.zeros(2)
    for j in range(size):  # the loop is linear: probe it with unit vectors
        state = np.zeros(size)
        state[j] = 1.0
        x, memory = state[:2], state[2:]
        u, memory_next = controller.step(memory, x, zero, zero)
        closed[:, j] = np.concatenate([A @ x + B @ u, memory_next])
    found = np.sort_complex(np.linalg.eigvals(closed))
    expected = np.sort_complex(np.concatenate([np.linalg.eigvals(A - B @ design.K_x),
                                               [estimator.lowpass_pole] * 2, np.zeros(size - 4)]))
    np.testing.assert_allclose(found, expected, atol=1e-6)


def test_bisection_finds_the_critical_gamma(model, lq_config):
    design = design_minimax_tracker(model, **_weights(lq_config), R_d=np.eye(4))
    critical = design.gamma_critical
    args = (design.Phi, model.B, design.B_d, design.weights.Q, design.weights.R, design.R_d)
    solution, _ = solve_game_dare(*args, critical)
    assert solution is not None
    below, reason = solve_game_dare(*args, critical * 0.99)
    assert below is None and reason
    assert critical_gamma(*args) == pytest.approx(critical, rel=2e-3)
    for factor in (1.01, 2.0, 30.0):
        accepted = design_minimax_tracker(model, **_weights(lq_config), R_d=np.eye(4), gamma_factor=factor)
        assert np.max(np.abs(accepted.closed_loop_eigenvalues)) < 1.0
        assert accepted.gamma == pytest.approx(factor * critical, rel=1e-9)


def test_gamma_below_the_critical_level_raises(model, lq_config):
    critical = design_minimax_tracker(model, **_weights(lq_config), R_d=np.eye(4)).gamma_critical
    with pytest.raises(InfeasibleAttenuationError, match="below the achievable level"):
        design_minimax_tracker(model, **_weights(lq_config), R_d=np.eye(4), gamma=0.5 * critical)


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"R_d": np.eye(3)}, DimensionError, r"R_d must be \(2q, 2q\) = \(4, 4\)"),
    ({"R_d": -np.eye(4)}, InvalidValueError, "R_d must be positive definite"),
    ({"gamma_factor": 0.5}, InvalidValueError, "gamma_factor must be >= 1"),
    ({"gamma": -1.0}, InvalidValueError, "gamma must be a finite positive"),
    ({"Q2": np.eye(3)}, DimensionError, r"Q2 must be \(r, r\) = \(2, 2\)"),
])
def test_bad_input(model, lq_config, kwargs, error, match):
    arguments = {**_weights(lq_config), "R_d": np.eye(4), **kwargs}
    with pytest.raises(error, match=match):
        design_minimax_tracker(model, **arguments)


def test_system_without_disturbance_input_is_rejected():
    system = LinearSystem(A=[[0.5]], B=[[1.0]], C=[[1.0]], dt=0.1)
    with pytest.raises(DimensionError, match="disturbance input G"):
        design_minimax_tracker(system, Q1=[[1.0]], Q2=[[1.0]], R=[[1.0]], R_d=np.eye(0),
                               prestabilize=PrestabilizeLQR(Q=[[1.0]], R=[[1.0]]))


def test_control_gain_equals_the_closed_form(model, lq_config):
    # K_x2 = R_u^-1 B^T P (I + B_bar R_bar^-1 B_bar^T P)^-1 Phi (docs/theory/minimax-tracker.md) and the game DARE holds
    design = design_minimax_tracker(model, **_weights(lq_config), R_d=np.eye(4))
    B, P, R_u = model.B, design.P, design.weights.R
    B_bar = np.hstack([B, design.B_d])
    R_bar = np.block([[R_u, np.zeros((2, 4))], [np.zeros((4, 2)), -design.gamma**2 * design.R_d]])
    inner = np.linalg.solve(np.eye(8) + B_bar @ np.linalg.solve(R_bar, B_bar.T) @ P, design.Phi)
    np.testing.assert_allclose(design.K_x2, np.linalg.solve(R_u, B.T @ P @ inner), rtol=1e-8, atol=1e-10)
    residual = design.weights.Q + design.Phi.T @ P @ inner - P
    assert np.linalg.norm(residual) < 1e-9 * np.linalg.norm(design.weights.Q)
    assert np.linalg.eigvalsh(design.gamma**2 * design.R_d - design.B_d.T @ P @ design.B_d)[0] > 0
