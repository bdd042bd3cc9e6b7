"""The constrained MPC (``cmpc``): constraints, the unconstrained law, fallback, bad input."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

pytest.importorskip("osqp")

from uavtrack.analysis import roll_doublet_metrics
from uavtrack.design.baselines.cmpc import CMPCDesign, design_cmpc
from uavtrack.design.controller import Controller
from uavtrack.design.result import DesignResult
from uavtrack.errors import DimensionError, InvalidValueError, MissingDependencyError
from uavtrack.models.ultrastick import INPUT_LIMITS, truth_plant
from uavtrack.sim import roll_doublet, simulate

DOUBLET = roll_doublet()
SHORT = roll_doublet(duration=8.0)  # the +20 deg step at 5 s and 3 s after it


@pytest.fixture(scope="module")
def thesis_run():
    design = design_cmpc()
    controller = design.controller()
    return design, controller, simulate(truth_plant("thesis"), controller, DOUBLET)


def test_is_a_design_result_and_a_controller(thesis_run):
    design, controller, _ = thesis_run
    assert isinstance(design, DesignResult)
    assert isinstance(controller, Controller)
    data = design.to_json()
    assert json.loads(json.dumps(data)) == data
    assert design.residuals["DARE"] < 1e-8
    assert np.abs(design.closed_loop_eigenvalues).max() < 1.0
    assert controller.state_dim == 5 + 10  # servo x4 + washout, 5-sample buffer of 2 commands


def test_commands_stay_in_the_box_and_use_it(thesis_run):
    design, _, result = thesis_run
    box = 0.9 * INPUT_LIMITS
    np.testing.assert_allclose(design.box, box)
    assert np.all(np.abs(result.u) <= box * (1.0 + 1e-9))
    assert not result.saturated.any()
    # the reversal is limited by the box: the aileron reaches it
    assert np.abs(result.u[:, 0]).max() > 0.99 * box[0]


def test_thesis_doublet_settles_fast_with_zero_steady_error(thesis_run):
    _, _, result = thesis_run
    metrics = roll_doublet_metrics(result)
    assert metrics.Ts1_s <= 0.65 and metrics.Ts2_s <= 0.65
    assert abs(metrics.e_phi_end_deg) < 0.01 and abs(metrics.e_phi_31s_deg) < 0.01
    assert metrics.peak_da_deg <= 0.9 * 25.0 + 1e-6 and metrics.peak_dr_deg <= 0.9 * 10.0 + 1e-6


def _batch_least_squares(design: CMPCDesign, z0: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """The plan minimizing the cost, as a least-squares problem in residual form (no condensed matrices)."""
    N, m = design.horizon, design.system.m
    A, B, C = design.A_z, design.B_z, design.C_z
    nz = A.shape[0]
    newest = slice(nz - m, nz)
    e_phi = np.zeros(nz)
    e_phi[design.system.state_names.index("phi")] = 1.0
    target = np.array([0.0, ref[0], ref[1]])

    def root(M):
        w, V = np.linalg.eigh(M)
        return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T

    Qh, Rh, Sh, Ph = root(design.Q), root(design.R), root(design.S), root(design.P_f)

    def residual(U):
        U = U.reshape(N, m)
        z, u_prev, parts = z0.copy(), z0[newest].copy(), []
        for i in range(N):
            parts += [Rh @ U[i], Sh @ (U[i] - u_prev)]
            u_prev = U[i]
            z = A @ z + B @ U[i]
            parts.append(Qh @ (C @ z - target))
        parts.append(Ph @ (z - ref[0] * e_phi))
        return np.concatenate(parts)

    offset = residual(np.zeros(N * m))
    J = np.column_stack([residual(column) - offset for column in np.eye(N * m)])
    return np.linalg.lstsq(J, -offset, rcond=None)[0]


@pytest.mark.parametrize("prediction", ["buffer", "pade"])
def test_unconstrained_equals_batch_least_squares(prediction):
    design = design_cmpc(prediction=prediction, horizon=12, input_limits=[1e3, 1e3], limit_fraction=1.0,
                         eps=1e-10, max_iter=20000)
    controller = design.controller()
    rng = np.random.default_rng(2101)
    plant = truth_plant("thesis" if prediction == "buffer" else "design")
    memory = controller.initial_memory()
    x = rng.normal(scale=0.05, size=plant.system.n)
    for _ in range(15):
        y = plant.system.C @ x
        ref = np.array([rng.uniform(-0.4, 0.4), 0.0])
        z = controller.prediction_state(memory, y)
        expected = _batch_least_squares(design, z, ref)
        np.testing.assert_allclose(design.unconstrained_plan(z, ref), expected, atol=1e-9)
        u, memory = controller.step(memory, y, ref, ref)
        np.testing.assert_allclose(u, expected[:2], atol=1e-6)
        np.testing.assert_allclose(controller.plan(memory).ravel(), expected, atol=1e-6)
        x = plant.system.A @ x + plant.system.B @ rng.normal(scale=0.02, size=2)
    assert controller.fallbacks(memory) == 0


def test_rate_limits_hold():
    rate = np.array([2.0, 1.0])  # rad/s
    design = design_cmpc(rate_limits=rate)
    result = simulate(truth_plant("thesis"), design.controller(), SHORT)
    moves = np.abs(np.diff(np.vstack([np.zeros(2), result.u]), axis=0))
    assert np.all(moves <= rate * 0.04 + 1e-5)  # to solver tolerance (eps = 1e-6, rad)
    assert moves[:, 0].max() > 0.9 * rate[0] * 0.04  # the rate limit binds


def test_rate_limited_long_horizon_keeps_solving_through_the_reversal():
    # a stale warm start once made every solve after the reversal hit the cap (fallbacks forever)
    result = simulate(truth_plant("thesis"), design_cmpc(horizon=30, rate_limits=[5.0, 5.0]).controller(), DOUBLET)
    metrics = roll_doublet_metrics(result)
    assert metrics.Ts2_s <= 0.65 and abs(metrics.e_phi_end_deg) < 0.01


def test_pade_prediction_model_on_the_design_plant():
    design = design_cmpc(prediction="pade")
    design.check_plant(truth_plant("design"))
    result = simulate(truth_plant("design"), design.controller(), SHORT)
    error = np.rad2deg(result.output("phi")[-10:] - SHORT.reference[-10:, 0])
    assert np.abs(error).max() < 0.01


def test_batch_equals_single_runs():
    controller = design_cmpc(horizon=8).controller()
    rng = np.random.default_rng(7)
    y = rng.normal(scale=0.1, size=(3, 3))
    ref = np.array([0.3, 0.0])
    memory = controller.initial_memory((3,))
    u_batch, memory_batch = controller.step(memory, y, ref, ref)
    for i in range(3):
        u, mem = controller.step(controller.initial_memory(), y[i], ref, ref)
        np.testing.assert_allclose(u_batch[i], u, atol=1e-12)
        np.testing.assert_allclose(memory_batch[i], mem, atol=1e-12)


def test_iteration_cap_falls_back_and_counts():
    controller = design_cmpc(max_iter=1).controller()
    result = simulate(truth_plant("thesis"), controller, SHORT)
    # every solve hits the cap: the (zero) initial plan is followed and every sample is counted
    assert np.all(result.u == 0.0)
    memory = controller.initial_memory()
    ref = np.array([np.deg2rad(20.0), 0.0])
    for _ in range(4):
        u, memory = controller.step(memory, np.zeros(3), ref, ref)
        assert np.all(u == 0.0)
    assert controller.fallbacks(memory) == 4


def test_failed_solve_sends_the_previous_plans_next_command(monkeypatch):
    controller = design_cmpc(horizon=10).controller()
    memory = controller.initial_memory()
    ref = np.array([np.deg2rad(20.0), 0.0])
    y = np.zeros(3)
    for _ in range(3):
        _, memory = controller.step(memory, y, ref, ref)
    previous = controller.plan(memory)
    solver = controller._solver

    def broken(*args, **kwargs):
        raise ValueError("solver failure")

    monkeypatch.setattr(solver, "solve", broken)
    u, memory = controller.step(memory, y, ref, ref)
    np.testing.assert_array_equal(u, previous[1])
    assert controller.fallbacks(memory) == 1
    u, memory = controller.step(memory, y, ref, ref)
    np.testing.assert_array_equal(u, previous[2])
    assert controller.fallbacks(memory) == 2
    monkeypatch.undo()
    _, memory = controller.step(memory, y, ref, ref)
    assert controller.fallbacks(memory) == 2


@pytest.mark.parametrize(("kwargs", "error", "field"), [
    ({"horizon": 0}, InvalidValueError, "horizon"),
    ({"horizon": 2.5}, InvalidValueError, "horizon"),
    ({"Q": [0.0, -1.0, 1.0]}, InvalidValueError, "Q"),
    ({"R": [[1.0, 2.0], [2.0, 1.0]]}, InvalidValueError, "R"),
    ({"S": [-1.0, 1.0]}, InvalidValueError, "S"),
    ({"R": [0.0, 0.0], "S": [0.0, 1.0]}, InvalidValueError, "R + S"),
    ({"Q": [1.0, 1.0]}, DimensionError, "Q"),
    ({"input_limits": [0.4, 0.0]}, InvalidValueError, "input_limits"),
    ({"input_limits": [0.4, -0.1]}, InvalidValueError, "input_limits"),
    ({"limit_fraction": 0.0}, InvalidValueError, "limit_fraction"),
    ({"limit_fraction": 1.5}, InvalidValueError, "limit_fraction"),
    ({"rate_limits": [1.0, 0.0]}, InvalidValueError, "rate_limits"),
    ({"input_delay": -1}, InvalidValueError, "input_delay"),
    ({"prediction": "pade", "input_delay": 3}, DimensionError, "input_delay"),
    ({"prediction": "smith"}, InvalidValueError, "prediction"),
    ({"max_iter": 0}, InvalidValueError, "max_iter"),
])
def test_bad_input_is_refused_naming_the_field(kwargs, error, field):
    with pytest.raises(error) as info:
        design_cmpc(**kwargs)
    message = str(info.value)
    assert field in message and "\n" not in message


def test_a_plant_with_another_delay_is_refused():
    design = design_cmpc()
    design.check_plant(truth_plant("thesis"))
    with pytest.raises(DimensionError, match=r"input_delay.*5.*3"):
        design.check_plant(truth_plant("thesis", delay_steps=3))
    with pytest.raises(DimensionError, match="input_delay"):
        design.check_plant(truth_plant("design"))


def test_controller_refuses_estimator_other_measurement_and_tighter_limits():
    design = design_cmpc(horizon=5)
    with pytest.raises(InvalidValueError, match="estimator"):
        design.controller(estimator=object())
    with pytest.raises(InvalidValueError, match="measured"):
        design.controller(measured=(0, 2))
    with pytest.raises(InvalidValueError, match="input_limits"):
        design.controller(input_limits=0.5 * INPUT_LIMITS)
    design.controller(input_limits=INPUT_LIMITS)


def test_missing_osqp_is_a_missing_dependency(monkeypatch):
    design = design_cmpc(horizon=5)
    monkeypatch.setitem(sys.modules, "osqp", None)
    with pytest.raises(MissingDependencyError, match=r"uavtrack\[mpc\]"):
        design.controller()
