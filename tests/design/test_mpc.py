"""Static-gain MPC baseline (thesis Section 2.5): gains against a direct QP solve, stability, tracking, errors."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uavtrack.analysis.metrics import roll_doublet_metrics
from uavtrack.design.baselines.mpc import (
    DEFAULT_Q,
    DEFAULT_R,
    DEFAULT_S,
    MPCDesign,
    design_mpc,
)
from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.models import LinearSystem
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import INPUT_LIMITS, design_model, truth_plant
from uavtrack.sim import Scenario, simulate
from uavtrack.sim.linear.scenario import roll_doublet

DEG = np.pi / 180


@pytest.fixture(scope="module")
def model() -> LinearSystem:
    return design_model()


@pytest.fixture(scope="module")
def mpc(model: LinearSystem) -> MPCDesign:
    return design_mpc(model, Q=DEFAULT_Q, R=DEFAULT_R)


def _root(W: np.ndarray) -> np.ndarray:
    """``F`` with ``F^T F = W`` for a PSD weight (so that ``|F v|^2 = v^T W v``)."""
    values, vectors = np.linalg.eigh(W)
    return np.diag(np.sqrt(np.clip(values, 0.0, None))) @ vectors.T


def _direct_qp_command(system: LinearSystem, Q: np.ndarray, R: np.ndarray, S: np.ndarray, Hp: int, Hu: int,
                       x: np.ndarray, u_prev: np.ndarray, r_now: np.ndarray, r_next: np.ndarray) -> np.ndarray:
    """``u[k]`` of the unconstrained QP, built by explicit forward prediction and solved by least squares.

    Independent of the package's stacked matrices: the cost's residual vector is an affine function
    of DeltaU, evaluated by simulating the model forward; its matrix comes from unit moves.
    """
    A, B = np.asarray(system.A), np.asarray(system.B)
    m = B.shape[1]
    C_z = np.vstack([np.eye(system.n)[0], np.eye(system.n)[2], np.asarray(system.C)[1]])  # p, phi, r_bar
    r_far = 2.0 * r_next - r_now
    targets = [np.array([0.0, *(r_next if i == 0 else r_far)]) for i in range(Hp)]
    sqrt_Q, sqrt_R, sqrt_S = (_root(W) for W in (Q, R, S))

    def residual(moves: np.ndarray) -> np.ndarray:
        parts = []
        state, u = x.copy(), u_prev.copy()
        for i in range(Hp):
            if i < Hu:
                du = moves[i * m : (i + 1) * m]
                u = u + du
                parts += [sqrt_R @ du, sqrt_S @ u]
            state = A @ state + B @ u
            parts.append(sqrt_Q @ (C_z @ state - targets[i]))
        return np.concatenate(parts)

    offset = residual(np.zeros(m * Hu))
    jacobian = np.column_stack([residual(e) - offset for e in np.eye(m * Hu)])
    moves, *_ = np.linalg.lstsq(jacobian, -offset, rcond=None)
    return u_prev + moves[:m]


@pytest.mark.parametrize(("Hp", "Hu"), [(2, 2), (2, 1), (3, 1), (6, 3)])
def test_gains_equal_a_direct_solve_of_the_qp(model, rng, Hp, Hu):
    Q, R, S = np.diag(DEFAULT_Q), np.diag(DEFAULT_R), np.diag(DEFAULT_S)
    design = design_mpc(model, Q=DEFAULT_Q, R=DEFAULT_R, S=DEFAULT_S, horizon_prediction=Hp, horizon_control=Hu)
    for _ in range(5):
        x = rng.normal(size=model.n) * 0.2
        u_prev = rng.normal(size=2) * 0.1
        r_now = np.array([rng.normal() * 0.3, rng.normal() * 0.05])
        r_next = r_now + rng.normal(size=2) * 0.1
        expected = _direct_qp_command(model, Q, R, S, Hp, Hu, x, u_prev, r_now, r_next)
        got = design.control(x, u_prev, r_now, r_next)
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_literal_delta_u_gains_equal_the_qp_on_a_stable_model(rng):
    # S = 0 (the thesis' cost) on a system where that loop is stable: the textbook formula.
    A = rng.normal(size=(4, 4))
    A *= 0.5 / np.max(np.abs(np.linalg.eigvals(A)))
    system = LinearSystem(A=A, B=rng.normal(size=(4, 2)), C=rng.normal(size=(2, 4)), dt=0.1)
    Q, R = np.diag([1.0, 2.0, 0.5]), np.diag([30.0, 20.0])
    design = design_mpc(system, Q=Q, R=R, S=np.zeros(2), horizon_prediction=5, horizon_control=3)
    np.testing.assert_array_equal(design.N1, 0.0)
    x, u_prev = rng.normal(size=4), rng.normal(size=2)
    r_now, r_next = rng.normal(size=2), rng.normal(size=2)
    expected = _direct_qp_command(system, Q, R, np.zeros((2, 2)), 5, 3, x, u_prev, r_now, r_next)
    np.testing.assert_allclose(design.control(x, u_prev, r_now, r_next), expected, rtol=1e-9, atol=1e-12)
    # and the stacked formula of docs/theory/baseline-controllers.md: u = u_prev + M1 eps
    Q_bar, R_bar = np.kron(np.eye(5), Q), np.kron(np.eye(3), R)
    Theta = design.Theta
    M1 = np.linalg.solve(Theta.T @ Q_bar @ Theta + R_bar, Theta.T @ Q_bar)[:2]
    target = design.Lambda_1 @ r_next - design.Lambda_2 @ r_now
    eps = target - design.Psi @ x - design.Upsilon @ u_prev
    np.testing.assert_allclose(M1, design.M1, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(u_prev + M1 @ eps, expected, rtol=1e-9, atol=1e-12)


def test_stacked_prediction_matches_forward_simulation(mpc, model, rng):
    x, u_prev = rng.normal(size=model.n), rng.normal(size=2)
    moves = rng.normal(size=4)
    predicted = mpc.Psi @ x + mpc.Upsilon @ u_prev + mpc.Theta @ moves
    state, u, simulated = x.copy(), u_prev.copy(), []
    for i in range(2):
        u = u + moves[2 * i : 2 * i + 2]
        state = model.A @ state + model.B @ u
        simulated.append(mpc.C_z @ state)
    np.testing.assert_allclose(predicted, np.concatenate(simulated), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(mpc.C_z[2], model.C[1])  # r_bar = r - 15 xF


def test_design_model_loop_is_schur_stable(mpc, model):
    A, B = model.A, model.B
    closed = np.block([[A - B @ mpc.K_x, B @ mpc.K_u], [-mpc.K_x, mpc.K_u]])
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
    np.testing.assert_allclose(np.sort_complex(mpc.closed_loop_eigenvalues), np.sort_complex(np.linalg.eigvals(closed)),
                               atol=1e-12)
    assert mpc.closed_loop_eigenvalues.shape == (model.n + 2,)


def test_augmented_loop_matches_the_simulated_controller(mpc, model, rng):
    # On the design plant, [x, u[k-1]] evolves by the reported closed-loop matrix (zero reference).
    plant = SampledPlant(model.with_outputs(np.eye(model.n)[:3]), 0, INPUT_LIMITS, "design")
    steps = 40
    scenario = Scenario(0.04, np.zeros((steps, 2)), np.zeros((steps, 2)), ("phi", "r_bar"), "zero")
    x0 = rng.normal(size=model.n) * 1e-3
    x0[3:] = 0.0  # the controller's reconstructed states start at zero
    result = simulate(plant, mpc.controller(), scenario, x0=x0)
    augmented = np.concatenate([x0, np.zeros(2)])
    for k in range(steps - 1):
        augmented = mpc.closed_loop_matrix @ augmented
        np.testing.assert_allclose(augmented[: model.n], result.x[k + 1], atol=1e-14)
        np.testing.assert_allclose(augmented[model.n :], result.u[k], atol=1e-14)


def test_zero_steady_state_roll_error_on_the_design_model(mpc):
    steps = 1500
    phi_ref = 10.0 * DEG
    reference = np.tile([phi_ref, 0.0], (steps, 1))
    scenario = Scenario(0.04, reference, np.zeros((steps, 2)), ("phi", "r_bar"), "constant")
    result = simulate(truth_plant("design"), mpc.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS), scenario)
    assert abs(result.output("phi")[-1] - phi_ref) <= 1e-9 * phi_ref


@pytest.mark.parametrize("kind", ["design", "thesis"])
def test_roll_doublet_is_stable_unsaturated_and_settles(mpc, kind):
    result = simulate(truth_plant(kind), mpc.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS),
                      roll_doublet())
    assert result.status == "ok"
    metrics = roll_doublet_metrics(result)
    assert not metrics.saturated
    assert np.isfinite(metrics.Ts1_s) and np.isfinite(metrics.Ts2_s)
    assert metrics.Ts1_s < 3.0 and metrics.Ts2_s < 3.0
    assert abs(metrics.e_phi_31s_deg) < 1e-6 and abs(metrics.e_phi_end_deg) < 1e-6
    phi = result.output("phi")
    assert np.max(phi) <= 20.0 * DEG * 1.05 and np.min(phi) >= -20.0 * DEG - 0.05 * 40.0 * DEG


def test_controller_broadcasts_over_a_batch(mpc, rng):
    controller = mpc.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS)
    assert controller.state_dim == 7  # four Padé states, the washout, u[k-1]
    memory = rng.normal(size=(4, controller.state_dim)) * 0.05
    measurement = rng.normal(size=(4, 3)) * 0.1
    ref_now, ref_next = rng.normal(size=(4, 2)) * 0.1, rng.normal(size=(4, 2)) * 0.1
    u_batch, memory_batch = controller.step(memory, measurement, ref_now, ref_next)
    assert u_batch.shape == (4, 2) and memory_batch.shape == (4, 7)
    for i in range(4):
        u_i, memory_i = controller.step(memory[i], measurement[i], ref_now[i], ref_next[i])
        np.testing.assert_allclose(u_batch[i], u_i, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(memory_batch[i], memory_i, rtol=1e-14, atol=1e-15)


def test_controller_remembers_the_saturated_command(mpc):
    limits = np.array([1e-4, 1e-4])
    controller = mpc.controller(input_limits=limits)
    memory = controller.initial_memory()
    assert memory.shape == (7,)
    ref_now, ref_next = np.array([0.0, 0.0]), np.array([0.5, 0.0])
    x_hat = np.zeros(8)
    demand = mpc.control(x_hat, np.zeros(2), ref_now, ref_next)
    assert np.any(np.abs(demand) > limits)
    u, memory = controller.step(memory, np.zeros(3), ref_now, ref_next)
    np.testing.assert_allclose(u, np.clip(demand, -limits, limits))
    np.testing.assert_array_equal(memory[-2:], u)
    # the next command starts from the saturated one
    x_next = np.concatenate([np.zeros(3), memory[:5]])
    expected = mpc.control(x_next, u, ref_next, ref_next)
    u_next, _ = controller.step(memory, np.zeros(3), ref_next, ref_next)
    np.testing.assert_allclose(u_next, np.clip(expected, -limits, limits))


def test_result_is_frozen_with_read_only_arrays_and_json_gains(mpc):
    with pytest.raises(ValueError, match="read-only"):
        mpc.K_x[0, 0] = 1.0
    with pytest.raises(AttributeError):
        mpc.K_x = np.zeros((2, 8))  # type: ignore[misc]
    gains = mpc.gains()
    assert {"K_x", "K_u", "K_r1", "K_r2", "M1", "Psi", "Upsilon", "Theta", "Q", "R", "S"} <= set(gains)
    assert gains["K_x"].shape == (2, 8) and gains["K_r1"].shape == (2, 2) and gains["M1"].shape == (2, 6)
    gains["K_x"][0, 0] = 123.0  # a copy
    assert mpc.K_x[0, 0] != 123.0
    assert all(isinstance(v.tolist(), list) for v in gains.values())
    np.testing.assert_allclose(mpc.K_r1 - mpc.K_r2, mpc.M1 @ np.kron(np.ones((2, 1)), [[0, 0], [1, 0], [0, 1]]))


# --- bad input ---------------------------------------------------------------------------------


def _kwargs(**overrides: Any) -> dict[str, Any]:
    kwargs: dict[str, Any] = {"Q": DEFAULT_Q, "R": DEFAULT_R}
    kwargs.update(overrides)
    return kwargs


@pytest.mark.parametrize(
    ("overrides", "error", "pattern"),
    [
        ({"Q": np.eye(2)}, DimensionError, r"Q must be \(3, 3\) for the outputs \[p, phi, r_bar\]; got \(2, 2\)"),
        ({"Q": np.ones(4)}, DimensionError, r"Q must be a 2-D matrix"),
        ({"Q": np.ones((3, 3, 1))}, DimensionError, r"Q must be a 2-D matrix"),
        ({"Q": [1.0, np.nan, 1.0]}, InvalidValueError, r"Q must have only finite entries"),
        ({"Q": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, InvalidValueError, r"Q must be symmetric"),
        ({"Q": [1.0, -1.0, 1.0]}, InvalidValueError, r"Q must be positive semidefinite"),
        ({"Q": "heavy"}, InvalidValueError, r"Q must be a numeric array"),
        ({"R": np.eye(3)}, DimensionError, r"R must be \(m, m\) = \(2, 2\) for 2 inputs; got \(3, 3\)"),
        ({"R": [1.0, np.inf]}, InvalidValueError, r"R must have only finite entries"),
        ({"R": [[1.0, 0.2], [0.0, 1.0]]}, InvalidValueError, r"R must be symmetric"),
        ({"R": [1.0, 0.0]}, InvalidValueError, r"R must be positive definite"),
        ({"R": [[1.0, 2.0], [2.0, 1.0]]}, InvalidValueError, r"R must be positive definite"),
        ({"S": np.eye(3)}, DimensionError, r"S must be \(m, m\) = \(2, 2\) for 2 inputs; got \(3, 3\)"),
        ({"S": [1.0, -1.0]}, InvalidValueError, r"S must be positive semidefinite"),
        ({"S": [np.nan, 1.0]}, InvalidValueError, r"S must have only finite entries"),
        ({"horizon_prediction": 0}, InvalidValueError, r"horizon_prediction must be a whole number >= 1"),
        ({"horizon_prediction": 2.5}, InvalidValueError, r"horizon_prediction must be a whole number >= 1"),
        ({"horizon_control": 0}, InvalidValueError, r"horizon_control must be a whole number >= 1"),
        ({"horizon_control": True}, InvalidValueError, r"horizon_control must be a whole number >= 1"),
        ({"horizon_prediction": 2, "horizon_control": 3}, InvalidValueError,
         r"horizon_control must not exceed horizon_prediction"),
        ({"S": [0.0, 0.0]}, InvalidValueError, r"not Schur stable.*give S > 0.*eigenvalue at 1"),
        ({"Q": [0.912, 32.8, 365.0], "R": [5.25, 32.8], "S": [0.0, 1.0]}, InvalidValueError,
         r"not Schur stable.*increase R"),
    ],
)
def test_bad_input_raises(model, overrides, error, pattern):
    with pytest.raises(error, match=pattern):
        design_mpc(model, **_kwargs(**overrides))


def test_delta_u_cost_alone_leaves_an_eigenvalue_at_one(model):
    # Why S exists: the Delta-u cost cannot see the steady yaw-rate trim of the 3-state airframe.
    from uavtrack.design.baselines.mpc import prediction_matrices

    C_z = np.vstack([np.eye(8)[0], np.eye(8)[2], model.C[1]])
    Psi, Upsilon, Theta = prediction_matrices(model.A, model.B, C_z, 2, 2)
    Q_bar, R_bar = np.kron(np.eye(2), np.diag(DEFAULT_Q)), np.kron(np.eye(2), np.diag(DEFAULT_R))
    M1 = np.linalg.solve(Theta.T @ Q_bar @ Theta + R_bar, Theta.T @ Q_bar)[:2]
    K_x, K_u = M1 @ Psi, np.eye(2) - M1 @ Upsilon
    A, B = model.A, model.B
    closed = np.block([[A - B @ K_x, B @ K_u], [-K_x, K_u]])
    assert np.min(np.abs(np.linalg.eigvals(closed) - 1.0)) < 1e-9


def test_bad_system_raises(model):
    with pytest.raises(InvalidValueError, match="system must be a LinearSystem"):
        design_mpc("model", **_kwargs())  # type: ignore[arg-type]
    continuous = LinearSystem(A=-np.eye(3), B=np.ones((3, 2)), C=np.eye(3)[:2])
    with pytest.raises(InvalidValueError, match="system must be discrete"):
        design_mpc(continuous, **_kwargs())
    small = LinearSystem(A=0.5 * np.eye(2), B=np.eye(2), C=np.eye(2), dt=0.1)
    with pytest.raises(DimensionError, match="system must have n >= 3 states"):
        design_mpc(small, **_kwargs())
    one_output = LinearSystem(A=0.5 * np.eye(3), B=np.ones((3, 2)), C=np.ones((1, 3)), dt=0.1)
    with pytest.raises(DimensionError, match="system must have p >= 2 outputs"):
        design_mpc(one_output, **_kwargs())
    feedthrough = LinearSystem(A=0.5 * np.eye(3), B=np.ones((3, 2)), C=np.eye(3)[:2], D=np.ones((2, 2)), dt=0.1)
    with pytest.raises(InvalidValueError, match=r"system\.D must be zero in the r_bar output row"):
        design_mpc(feedthrough, **_kwargs())


def test_controller_rejects_bad_measured_indices(mpc):
    with pytest.raises(DimensionError, match="measured must list distinct state indices"):
        mpc.controller(measured=(0, 0, 2))
    with pytest.raises(DimensionError, match="measured must list distinct state indices"):
        mpc.controller(measured=(0, 1, 9))
