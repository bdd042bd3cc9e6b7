"""Properties of the causal infinite-horizon LQ tracker (thesis Section 2.2; docs/theory/lq-tracker.md)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from uavtrack.design import (
    LeastSquaresTrackingWarning,
    PolePlacement,
    PrestabilizeLQR,
    design_lq_tracker,
)
from uavtrack.models import LinearSystem
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import INPUT_LIMITS, truth_plant
from uavtrack.sim import Scenario, simulate

DEG = np.pi / 180


def test_dare_residual_and_stability(tracker):
    Q = tracker.weights.Q
    assert tracker.dare_residual < 1e-9 * np.linalg.norm(Q)
    assert np.max(np.abs(tracker.closed_loop_eigenvalues)) < 1.0
    np.testing.assert_allclose(
        np.sort_complex(tracker.closed_loop_eigenvalues),
        np.sort_complex(np.linalg.eigvals(tracker.system.A - tracker.system.B @ tracker.K_x)), atol=1e-12)


def test_centred_gain_is_python_control_dlqr(tracker):
    K, P, _ = control.dlqr(tracker.Phi, tracker.system.B, tracker.weights.Q, tracker.weights.R)
    np.testing.assert_allclose(tracker.K_x2, K, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(tracker.P, P, rtol=1e-7, atol=1e-8)


def test_lqr_prestabilization_is_dlqr(model):
    Qp, Rp = np.eye(8), np.diag([2.0, 3.0])
    design = design_lq_tracker(model, Q1=np.eye(8), Q2=np.eye(2), R=np.eye(2),
                               prestabilize=PrestabilizeLQR(Q=Qp, R=Rp))
    K, _, _ = control.dlqr(model.A, model.B, Qp, Rp)
    np.testing.assert_allclose(design.K_x1, K, rtol=1e-8, atol=1e-10)


def test_pole_placement_places_the_poles(tracker):
    from uavtrack.experiments.config import NOMINAL_PRESTABILIZING_POLES

    np.testing.assert_allclose(np.sort(tracker.prestabilized_eigenvalues.real),
                               np.sort(NOMINAL_PRESTABILIZING_POLES), atol=1e-8)
    np.testing.assert_allclose(tracker.prestabilized_eigenvalues.imag, 0.0, atol=1e-8)


def test_forcing_function_equations(tracker):
    # (2.18) with the signs restored: S1 - N S2 = Q H and N S1 + (I - 2N) S2 = 0
    n = tracker.system.n
    B, R, P = tracker.system.B, tracker.weights.R, tracker.P
    M2 = np.linalg.inv(np.eye(n) + P @ B @ np.linalg.solve(R, B.T))
    N = tracker.Phi.T @ M2
    QH = tracker.weights.Q @ tracker.weights.H
    np.testing.assert_allclose(tracker.S1 - N @ tracker.S2, QH, atol=1e-9 * np.abs(QH).max())
    np.testing.assert_allclose(N @ tracker.S1 + (np.eye(n) - 2 * N) @ tracker.S2, 0.0,
                               atol=1e-9 * np.abs(QH).max())
    # push-through identity: N = (Phi - B K_x2)^T
    np.testing.assert_allclose(N, (tracker.Phi - B @ tracker.K_x2).T, atol=1e-10)
    np.testing.assert_allclose(QH, tracker.system.C.T @ tracker.weights.Q2, atol=1e-12)


@pytest.mark.parametrize("phi_ref_deg", [20.0, -7.5])
def test_zero_steady_state_error_analytic(tracker, phi_ref_deg):
    reference = np.array([phi_ref_deg * DEG, 0.0])
    x_ss, _ = tracker.steady_state(reference)
    y_ss = tracker.system.C @ x_ss
    assert abs(y_ss[0] - reference[0]) <= 1e-9 * abs(reference[0])
    assert abs(y_ss[1]) <= 1e-9 * abs(reference[0])  # r_bar has zero DC gain: held at zero


def test_zero_steady_state_error_from_simulation(tracker):
    plant = truth_plant("design")
    steps = 1500
    reference = np.tile([10.0 * DEG, 0.0], (steps, 1))
    scenario = Scenario(0.04, reference, np.zeros((steps, 2)), ("phi", "r_bar"), "constant")
    result = simulate(plant, tracker.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS), scenario)
    phi_end = result.output("phi")[-1]
    assert abs(phi_end - 10.0 * DEG) <= 1e-9 * 10.0 * DEG
    x_ss, _ = tracker.steady_state(reference[0])
    np.testing.assert_allclose(result.x[-1], x_ss, atol=1e-10)


def test_zero_steady_state_error_on_random_systems(rng, random_system):
    for _ in range(5):
        system = random_system(rng)
        design = design_lq_tracker(system, Q1=np.eye(4), Q2=np.eye(2), R=np.eye(2),
                                   prestabilize=PrestabilizeLQR(Q=np.eye(4), R=np.eye(2)))
        reference = rng.normal(size=2)
        x_ss, _ = design.steady_state(reference)
        np.testing.assert_allclose(system.C @ x_ss, reference, rtol=1e-9, atol=1e-12)


def test_infinite_horizon_cost_equals_the_regulator_cost(tracker):
    # Constant reference from k = 0: the centred loop is the LQR, so its cost is dx0^T P dx0.
    system, Q, R = tracker.system, tracker.weights.Q, tracker.weights.R
    reference = np.array([15.0 * DEG, 0.0])
    u_inf = tracker.F_pinv @ reference
    x_inf = np.linalg.solve(np.eye(system.n) - tracker.Phi, system.B @ u_inf)
    x = np.zeros(system.n)
    cost = 0.0
    for _ in range(3000):
        u = tracker.control(x, reference, reference)
        dx = x - x_inf
        du = u + tracker.K_x1 @ x - u_inf
        cost += dx @ Q @ dx + du @ R @ du
        x = system.A @ x + system.B @ u
    dx0 = -x_inf
    assert cost == pytest.approx(dx0 @ tracker.P @ dx0, rel=1e-10)


def test_more_outputs_than_inputs_tracks_in_least_squares(rng, random_system):
    system = random_system(rng, n=5, m=2, r=3)
    with pytest.warns(LeastSquaresTrackingWarning, match="least-squares"):
        design = design_lq_tracker(system, Q1=np.eye(5), Q2=np.eye(3), R=np.eye(2),
                                   prestabilize=PrestabilizeLQR(Q=np.eye(5), R=np.eye(2)),
                                   allow_more_outputs_than_inputs=True)
    reference = rng.normal(size=3)
    x_ss, _ = design.steady_state(reference)
    np.testing.assert_allclose(system.C @ x_ss, design.F @ design.F_pinv @ reference, atol=1e-9)


def test_controller_broadcasts_over_a_batch(tracker, rng):
    controller = tracker.controller(measured=(0, 1, 2))
    memory = rng.normal(size=(4, controller.state_dim))
    measurement = rng.normal(size=(4, 3))
    ref_now, ref_next = np.array([0.1, 0.0]), np.array([0.2, 0.0])
    u_batch, memory_batch = controller.step(memory, measurement, ref_now, ref_next)
    for i in range(4):
        u_i, memory_i = controller.step(memory[i], measurement[i], ref_now, ref_next)
        np.testing.assert_allclose(u_batch[i], u_i, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(memory_batch[i], memory_i, rtol=1e-14, atol=1e-15)
    assert controller.state_dim == 5  # four Padé states and the washout


def test_reconstruction_is_exact_on_the_design_model(tracker):
    # The controller's internal Padé and washout states equal the design plant's.
    plant = SampledPlant(tracker.system.with_outputs(np.eye(8)[:3]), 0, INPUT_LIMITS, "design")
    steps = 300
    reference = np.tile([5.0 * DEG, 0.0], (steps, 1))
    scenario = Scenario(0.04, reference, np.zeros((steps, 2)), ("phi", "r_bar"), "step")
    controller = tracker.controller(measured=(0, 1, 2))
    result = simulate(plant, controller, scenario)
    memory = controller.initial_memory()
    for k in range(steps):
        np.testing.assert_allclose(memory, result.x[k, 3:], atol=1e-13)
        _, memory = controller.step(memory, result.y[k], reference[k], reference[min(k + 1, steps - 1)])


def test_nonsquare_prestabilization_via_poles(rng, random_system):
    system = random_system(rng)
    design = design_lq_tracker(system, Q1=np.eye(4), Q2=np.eye(2), R=np.eye(2),
                               prestabilize=PolePlacement(poles=(0.5, 0.4, 0.3, 0.2)))
    np.testing.assert_allclose(np.sort(design.prestabilized_eigenvalues.real), [0.2, 0.3, 0.4, 0.5], atol=1e-8)


def test_linear_system_must_be_discrete():
    system = LinearSystem(A=[[0.0]], B=[[1.0]], C=[[1.0]])
    with pytest.raises(ValueError, match="discrete"):
        design_lq_tracker(system, Q1=[[1.0]], Q2=[[1.0]], R=[[1.0]], prestabilize=PolePlacement(poles=(0.5,)))


def test_zero_dc_gain_output_is_dropped_from_the_pseudoinverse(tracker):
    # r_bar sits behind the washout: its row of F is zero up to rounding, and F^+ must not invert
    # that rounding (it once produced entries of 1e14 that depended on the last bit of a pole).
    assert np.linalg.matrix_rank(tracker.F, tol=1e-9 * np.abs(tracker.F).max()) == 1
    np.testing.assert_allclose(tracker.F_pinv[:, 1], 0.0, atol=1e-12)
    assert np.abs(tracker.K_r).max() < 10.0


def test_gains_are_continuous_in_the_prestabilizing_poles(model):
    from uavtrack.experiments.config import NOMINAL_PRESTABILIZING_POLES, LQTrackerConfig

    nominal = LQTrackerConfig().design()
    nudged_poles = np.array(NOMINAL_PRESTABILIZING_POLES) * (1 + 1e-13)
    config = LQTrackerConfig(prestabilize={"method": "poles", "poles": nudged_poles.tolist()})
    nudged = config.design()
    for name in ("K_x", "K_S2", "K_r"):
        np.testing.assert_allclose(getattr(nudged, name), getattr(nominal, name), rtol=1e-6, atol=1e-9)
