"""Disturbance variant of the static-gain MPC (thesis Section 3.4; docs/theory/baseline-controllers.md).

Gains against a direct QP solve with an independent forward prediction (exact delay line, washout,
Omega d^, levels relative to u_ss(d^)); stability; zero steady roll error under a constant torque with
the converged UDE; the disturbed roll doublet on the thesis plant; batch = single; errors.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uavtrack.analysis.metrics import roll_doublet_metrics
from uavtrack.design.baselines.mpc import (
    DISTURBANCE_DEFAULT_Q,
    DISTURBANCE_DEFAULT_R,
    DISTURBANCE_DEFAULT_S,
    MPCDisturbanceDesign,
    design_mpc_disturbance,
)
from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.models import LinearSystem
from uavtrack.models.ultrastick import INPUT_DELAY_STEPS, INPUT_LIMITS, lateral_model, truth_plant
from uavtrack.sim import Scenario, simulate
from uavtrack.sim.linear.scenario import roll_doublet

DEG = np.pi / 180
DT = 0.04
CORNER = 15.0


@pytest.fixture(scope="module")
def aircraft() -> LinearSystem:
    return lateral_model()


@pytest.fixture(scope="module")
def mpc(aircraft: LinearSystem) -> MPCDisturbanceDesign:
    return design_mpc_disturbance(aircraft)


def _root(W: np.ndarray) -> np.ndarray:
    """``F`` with ``F^T F = W`` for a PSD weight."""
    values, vectors = np.linalg.eigh(W)
    return np.diag(np.sqrt(np.clip(values, 0.0, None))) @ vectors.T


def _steady_input(d: np.ndarray) -> np.ndarray:
    """Input holding the continuous aircraft at rest (p = r = 0) against ``d``: ``B_pr u + G_pr d = 0``."""
    continuous = lateral_model()
    return np.linalg.solve(continuous.B[:2], -continuous.G[:2] @ d)


def _direct_qp_command(Q: np.ndarray, R: np.ndarray, S: np.ndarray, Hp: int, Hu: int, delay: int,
                       x3: np.ndarray, x_w: float, past: list[np.ndarray], u_prev: np.ndarray,
                       r_now: np.ndarray, r_next: np.ndarray, d_hat: np.ndarray) -> np.ndarray:
    """``u[k]`` of the unconstrained QP by explicit forward simulation, solved by least squares.

    Independent of the package's prediction model: the ZOH aircraft is advanced with the command of
    ``delay`` samples ago (``past`` holds ``u[k-delay] .. u[k-1]``, then the planned inputs), the washout
    filters the sampled yaw rate, the disturbance ``d^`` is held. The cost covers every predicted sample
    ``z[k+1] .. z[k+delay+Hp]`` (the first ``delay`` do not depend on the moves, so the minimizer is that of
    the package's window); levels are weighted relative to the continuous-model steady input.
    """
    plane = lateral_model().discretize(DT)
    A, B, G = plane.A, plane.B, plane.G
    m = 2
    decay = np.exp(-CORNER * DT)
    r_far = 2.0 * r_next - r_now
    u_ss = _steady_input(d_hat)
    sqrt_Q, sqrt_R, sqrt_S = (_root(W) for W in (Q, R, S))

    def residual(moves: np.ndarray) -> np.ndarray:
        parts = []
        x, w, u = x3.copy(), float(x_w), u_prev.copy()
        planned = []
        for i in range(delay + Hp):
            if i < Hu:
                du = moves[i * m : (i + 1) * m]
                u = u + du
                parts += [sqrt_R @ du, sqrt_S @ (u - u_ss)]
            planned.append(u.copy())
            applied = past[i] if i < delay else planned[i - delay]
            w = decay * w + (1.0 - decay) / CORNER * x[1]
            x = A @ x + B @ applied + G @ d_hat
            z = np.array([x[0], x[2], x[1] - CORNER * w])
            target = np.array([0.0, *(r_next if i == 0 else r_far)])
            parts.append(sqrt_Q @ (z - target))
        return np.concatenate(parts)

    offset = residual(np.zeros(m * Hu))
    jacobian = np.column_stack([residual(e) - offset for e in np.eye(m * Hu)])
    moves, *_ = np.linalg.lstsq(jacobian, -offset, rcond=None)
    return u_prev + moves[:m]


@pytest.mark.parametrize(("Hp", "Hu", "delay"), [(2, 2, 5), (2, 1, 5), (4, 2, 5), (3, 3, 2), (2, 2, 0)])
def test_gains_equal_a_direct_solve_of_the_qp_with_the_disturbance(aircraft, rng, Hp, Hu, delay):
    Q, R, S = (np.diag(w) for w in (DISTURBANCE_DEFAULT_Q, DISTURBANCE_DEFAULT_R, DISTURBANCE_DEFAULT_S))
    design = design_mpc_disturbance(aircraft, delay_steps=delay, horizon_prediction=Hp, horizon_control=Hu)
    assert design.K_x.shape == (2, 4 + 2 * delay)
    for _ in range(5):
        x3 = rng.normal(size=3) * 0.2
        x_w = float(rng.normal()) * 0.01
        past = [rng.normal(size=2) * 0.05 for _ in range(delay)]
        u_prev = rng.normal(size=2) * 0.05  # independent of the newest slot: the QP is affine in both
        r_now = np.array([rng.normal() * 0.3, rng.normal() * 0.05])
        r_next = r_now + rng.normal(size=2) * 0.1
        d_hat = rng.normal(size=2) * 0.05
        expected = _direct_qp_command(Q, R, S, Hp, Hu, delay, x3, x_w, past, u_prev, r_now, r_next, d_hat)
        xi = np.concatenate([x3, [x_w], *past])
        got = design.control(xi, u_prev, r_now, r_next, d_hat)
        np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-9 * np.abs(expected).max())


def test_the_disturbance_gain_holds_the_rest_point(mpc, rng):
    # At phi = phi_ref, p = r = 0, every past command = u_ss(d^): the law returns u_ss(d^) (zero cost).
    d_hat = rng.normal(size=2) * 0.05
    u_ss = _steady_input(d_hat)
    np.testing.assert_allclose(mpc.steady_input(d_hat), u_ss, rtol=1e-10)
    phi_ref = 0.3
    xi = np.concatenate([[0.0, 0.0, phi_ref, 0.0], np.tile(u_ss, INPUT_DELAY_STEPS)])
    ref = np.array([phi_ref, 0.0])
    np.testing.assert_allclose(mpc.control(xi, u_ss, ref, ref, d_hat), u_ss, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(mpc.K_d, -mpc.M1 @ mpc.Omega + mpc.N1 @ mpc.N_d, atol=1e-15)


def test_continuous_and_discretized_aircraft_give_the_same_design(aircraft, mpc):
    discrete = design_mpc_disturbance(aircraft.discretize(DT))
    for name, value in mpc.gains().items():
        np.testing.assert_allclose(discrete.gains()[name], value, rtol=1e-12, atol=1e-15)


def test_prediction_model_loop_is_schur_stable(mpc):
    model = mpc.prediction_model
    A, B = model.A, model.B
    closed = np.block([[A - B @ mpc.K_x, B @ mpc.K_u], [-mpc.K_x, mpc.K_u]])
    assert closed.shape == (4 + 10 + 2, 4 + 10 + 2)
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 0.95
    np.testing.assert_allclose(np.sort_complex(mpc.closed_loop_eigenvalues), np.sort_complex(np.linalg.eigvals(closed)),
                               atol=1e-10)
    np.testing.assert_allclose(mpc.closed_loop_matrix, closed)


def test_delay_line_is_exact(mpc):
    # u[k] reaches p, r, phi after exactly delay + 1 samples of the prediction model
    model = mpc.prediction_model
    state = np.zeros(model.n)
    u = np.array([0.01, -0.02])
    for step in range(INPUT_DELAY_STEPS + 1):
        assert np.all(state[:3] == 0.0), step
        state = model.A @ state + model.B @ (u if step == 0 else np.zeros(2))
    np.testing.assert_allclose(state[:3], lateral_model().discretize(DT).B @ u, rtol=1e-12)


@pytest.mark.parametrize("kind", ["design", "thesis"])
def test_zero_steady_state_roll_error_under_a_constant_disturbance(mpc, kind):
    steps = 2500
    phi_ref = 10.0 * DEG
    reference = np.tile([phi_ref, 0.0], (steps, 1))
    disturbance = np.zeros((steps, 2))
    disturbance[50:] = [0.05, 0.03]
    scenario = Scenario(DT, reference, disturbance, ("phi", "r_bar"), "constant-disturbed")
    result = simulate(truth_plant(kind), mpc.controller(input_limits=INPUT_LIMITS), scenario)
    assert result.status == "ok"
    error_deg = (result.output("phi")[-1] - phi_ref) / DEG
    assert abs(error_deg) < 1e-6
    # the steady command is the one that balances the torque (u_ss of the converged estimate)
    np.testing.assert_allclose(result.u[-1], _steady_input(np.array([0.05, 0.03])), rtol=1e-6)
    # and the loop does reject it: the same run with d^ = 0 in the law keeps a steady error
    blind = dataclasses.replace(mpc, K_d=np.zeros((2, 2)))
    leaky = simulate(truth_plant(kind), blind.controller(input_limits=INPUT_LIMITS), scenario)
    assert abs((leaky.output("phi")[-1] - phi_ref) / DEG) > 0.1


def test_disturbed_roll_doublet_on_the_thesis_plant(mpc):
    result = simulate(truth_plant("thesis"), mpc.controller(input_limits=INPUT_LIMITS, name="mpc"),
                      roll_doublet(disturbances=True))
    assert result.status == "ok"
    metrics = roll_doublet_metrics(result)
    assert not metrics.saturated
    assert metrics.peak_da_deg <= 0.9 * 25.0 and metrics.peak_dr_deg <= 0.9 * 10.0
    assert abs(metrics.e_phi_31s_deg) < 0.1 and abs(metrics.e_phi_end_deg) < 0.1
    assert np.isfinite(metrics.Ts1_s) and np.isfinite(metrics.Ts2_s)


def test_controller_broadcasts_over_a_batch(mpc, rng):
    controller = mpc.controller(input_limits=INPUT_LIMITS)
    assert controller.state_dim == 1 + 10 + 2 + 2 + 2  # washout, delay line, u[k-1], UDE y_prev, low-pass
    assert "6-sample command buffer" in controller.state_description
    assert "not counted" in controller.state_description
    memory = rng.normal(size=(4, controller.initial_memory().shape[0])) * 0.05
    measurement = rng.normal(size=(4, 3)) * 0.1
    ref_now, ref_next = rng.normal(size=(4, 2)) * 0.1, rng.normal(size=(4, 2)) * 0.1
    u_batch, memory_batch = controller.step(memory, measurement, ref_now, ref_next)
    assert u_batch.shape == (4, 2) and memory_batch.shape == memory.shape
    for i in range(4):
        u_i, memory_i = controller.step(memory[i], measurement[i], ref_now[i], ref_next[i])
        np.testing.assert_allclose(u_batch[i], u_i, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(memory_batch[i], memory_i, rtol=1e-14, atol=1e-15)


def test_controller_memory_holds_the_saturated_commands(mpc, rng):
    limits = np.array([1e-3, 1e-3])
    controller = mpc.controller(input_limits=limits)
    memory = controller.initial_memory()
    assert memory.shape == (1 + 10 + 2 + (2 + 12 + 2),)
    sent = []
    for k in range(8):
        measurement = rng.normal(size=3) * 0.05
        ref = np.array([0.3 * (k % 2), 0.0])
        u, memory = controller.step(memory, measurement, ref, ref)
        assert np.all(np.abs(u) <= limits)
        sent.append(u)
    np.testing.assert_array_equal(memory[1:11], np.concatenate(sent[-5:]))  # the delay line, oldest first
    np.testing.assert_array_equal(memory[11:13], sent[-1])  # u[k-1]
    np.testing.assert_array_equal(memory[15:27], np.concatenate(sent[-6:]))  # the UDE's command buffer


def test_result_is_frozen_with_read_only_arrays_and_json_gains(mpc):
    with pytest.raises(ValueError, match="read-only"):
        mpc.K_d[0, 0] = 1.0
    with pytest.raises(AttributeError):
        mpc.K_d = np.zeros((2, 2))  # type: ignore[misc]
    gains = mpc.gains()
    assert {"K_x", "K_u", "K_r1", "K_r2", "K_d", "N_d", "Omega", "M1", "N1", "Q", "R", "S"} <= set(gains)
    assert gains["K_x"].shape == (2, 14) and gains["K_d"].shape == (2, 2) and gains["Omega"].shape == (6, 2)
    gains["K_d"][0, 0] = 123.0
    assert mpc.K_d[0, 0] != 123.0
    assert all(isinstance(v.tolist(), list) for v in gains.values())
    assert mpc.dt == DT and mpc.delay_steps == INPUT_DELAY_STEPS


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "error", "pattern"),
    [
        ({"Q": np.eye(2)}, DimensionError, r"Q must be \(3, 3\) for the outputs \[p, phi, r_bar\]; got \(2, 2\)"),
        ({"Q": [1.0, np.nan, 1.0]}, InvalidValueError, r"Q must have only finite entries"),
        ({"Q": [1.0, -1.0, 1.0]}, InvalidValueError, r"Q must be positive semidefinite"),
        ({"R": np.eye(3)}, DimensionError, r"R must be \(m, m\) = \(2, 2\) for 2 inputs; got \(3, 3\)"),
        ({"R": [1.0, 0.0]}, InvalidValueError, r"R must be positive definite"),
        ({"S": [1.0, -1.0]}, InvalidValueError, r"S must be positive semidefinite"),
        ({"S": "heavy"}, InvalidValueError, r"S must be a numeric array"),
        ({"horizon_prediction": 0}, InvalidValueError, r"horizon_prediction must be a whole number >= 1"),
        ({"horizon_control": 1.5}, InvalidValueError, r"horizon_control must be a whole number >= 1"),
        ({"horizon_prediction": 2, "horizon_control": 3}, InvalidValueError,
         r"horizon_control must not exceed horizon_prediction"),
        ({"delay_steps": -1}, InvalidValueError, r"delay_steps must be a whole number >= 0"),
        ({"delay_steps": 2.5}, InvalidValueError, r"delay_steps must be a whole number >= 0"),
        ({"dt": 0.0}, InvalidValueError, r"dt must be a finite positive number"),
        ({"washout_corner": -15.0}, InvalidValueError, r"washout_corner must be a finite positive number"),
        ({"lowpass_time_constant": 0.0}, InvalidValueError, r"lowpass_time_constant must be a finite positive"),
        ({"S": [0.0, 0.0]}, InvalidValueError, r"not Schur stable.*give S > 0.*eigenvalue at 1"),
    ],
)
def test_bad_input_raises(aircraft, overrides, error, pattern):
    with pytest.raises(error, match=pattern):
        design_mpc_disturbance(aircraft, **overrides)


def test_bad_aircraft_raises(aircraft):
    with pytest.raises(InvalidValueError, match="aircraft must be a LinearSystem"):
        design_mpc_disturbance("plane")  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match=r"aircraft must have n = 3 states \[p, r, phi\]"):
        design_mpc_disturbance(LinearSystem(A=-np.eye(4), B=np.ones((4, 2)), C=np.eye(4), G=np.ones((4, 2))))
    no_g = LinearSystem(A=aircraft.A, B=aircraft.B, C=aircraft.C)
    with pytest.raises(DimensionError, match=r"aircraft must have a disturbance input G"):
        design_mpc_disturbance(no_g)
    with pytest.raises(InvalidValueError, match=r"aircraft\.dt = 0\.02 differs from dt = 0\.04"):
        design_mpc_disturbance(aircraft.discretize(0.02))
    singular_g = LinearSystem(A=aircraft.A, B=aircraft.B, C=aircraft.C, G=np.ones((3, 2)))
    with pytest.raises(InvalidValueError, match=r"aircraft\.G\[\[p, r\]\] must be square and invertible"):
        design_mpc_disturbance(singular_g)
    weak_b = LinearSystem(A=aircraft.A, B=np.ones((3, 2)), C=aircraft.C, G=aircraft.G)
    with pytest.raises(InvalidValueError, match=r"aircraft\.B\[\[p, r\]\] must have full row rank"):
        design_mpc_disturbance(weak_b)
    coupled = LinearSystem(A=aircraft.A + np.outer([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]), B=aircraft.B,
                           C=aircraft.C, G=aircraft.G)
    with pytest.raises(InvalidValueError, match=r"aircraft's p and r rows must not depend on phi"):
        design_mpc_disturbance(coupled)


def test_controller_rejects_bad_input_limits(mpc):
    with pytest.raises(DimensionError, match=r"input_limits must be \(2,\)"):
        mpc.controller(input_limits=[0.1, 0.1, 0.1])
    with pytest.raises(InvalidValueError, match="input_limits must be positive"):
        mpc.controller(input_limits=[0.1, 0.0])
