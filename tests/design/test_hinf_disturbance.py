"""Disturbance variant of the H-infinity baseline (thesis Section 3.4; docs/theory/baseline-controllers.md).

Norm bound against an independent frequency sweep, Schur stability of the loop with the UDE, the
disturbed roll doublet on the "thesis" truth plant, the controller protocol and the errors.
"""

from __future__ import annotations

import json
import sys

import control
import numpy as np
import pytest

from uavtrack.analysis.metrics import roll_doublet_metrics
from uavtrack.design.baselines.hinf import (
    DEFAULT_WD_SHAPE,
    DISTURBANCE_MEASUREMENT_NAMES,
    SLYCOT_MISSING,
    HinfDisturbanceController,
    HinfDisturbanceDesign,
    _generalized_plant,
    design_hinf,
    design_hinf_disturbance,
)
from uavtrack.design.controller import Controller
from uavtrack.errors import DimensionError, InfeasibleAttenuationError, InvalidValueError
from uavtrack.estimation.inversion_ude import design_inversion_ude
from uavtrack.models import LinearSystem
from uavtrack.models.ultrastick import (
    INPUT_DELAY_STEPS,
    INPUT_LIMITS,
    design_model,
    lateral_model,
    truth_plant,
)
from uavtrack.sim import simulate
from uavtrack.sim.linear.scenario import roll_doublet


@pytest.fixture(scope="module")
def hinf_d() -> HinfDisturbanceDesign:
    return design_hinf_disturbance(design_model())


def _lft(design: HinfDisturbanceDesign, full: bool) -> control.StateSpace:
    """Independent closed loop: python-control's lower LFT of the generalized plant and the controller."""
    P = design.plant
    plant = control.ss(P.A, P.B, P.C, P.D, P.dt)
    K = (design.Ak_full, design.Bk_full, design.Ck_full, design.Dk_full) if full else (
        design.Ak, design.Bk, design.Ck, design.Dk)
    return plant.lft(control.ss(*K, P.dt), nu=P.n_u, ny=P.n_y)


def _peak_gain(system: control.StateSpace, points: int = 2000) -> float:
    """Largest singular value of the frequency response on a dense grid of [0, pi/dt] (log-spaced at the low end)."""
    omega = np.unique(np.concatenate([np.linspace(0.0, np.pi / system.dt, points),
                                      np.logspace(-3, 0, 200)]))
    response = system(np.exp(1j * omega * system.dt))
    return float(max(np.linalg.svd(response[:, :, i], compute_uv=False)[0] for i in range(omega.size)))


def _radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _protocol_loop_by_probing(ctrl: HinfDisturbanceController, kind: str) -> np.ndarray:
    """State matrix of a truth plant (with its input-delay pipeline) and the controller, from ``step`` itself.

    Without input limits and with zero references the loop is linear; column ``i`` is the next state
    from the ``i``-th unit state ``[plant x, controller memory, delay pipeline (oldest first)]``.
    """
    plant = truth_plant(kind)
    A, B, C, delay = plant.system.A, plant.system.B, plant.system.C, plant.input_delay
    n, m, width = A.shape[0], B.shape[1], ctrl.memory_size
    size = n + width + delay * m
    loop = np.zeros((size, size))
    for i in range(size):
        z = np.zeros(size)
        z[i] = 1.0
        x, memory, pipe = z[:n], z[n:n + width], z[n + width:].reshape(delay, m)
        u, memory_next = ctrl.step(memory, C @ x, np.zeros(2), np.zeros(2))
        applied = pipe[0] if delay else u
        pipe_next = np.vstack([pipe[1:], u[None]]) if delay else pipe
        loop[:, i] = np.concatenate([A @ x + B @ applied, memory_next, pipe_next.ravel()])
    return loop


# --- norm bound ---------------------------------------------------------------------------------
def test_closed_loop_peak_gain_is_at_most_gamma(hinf_d):
    full = _lft(hinf_d, full=True)
    assert _radius(full.A) < 1.0
    peak_full = _peak_gain(full)
    assert peak_full <= hinf_d.gamma * (1.0 + 1e-6)
    assert peak_full <= hinf_d.hinf_norm_full * (1.0 + 1e-6)
    assert peak_full >= 0.99 * hinf_d.hinf_norm_full  # the grid sees the reported norm
    reduced = _lft(hinf_d, full=False)
    assert _radius(reduced.A) < 1.0
    peak_reduced = _peak_gain(reduced)
    assert peak_reduced <= hinf_d.hinf_norm * (1.0 + 1e-6)
    assert hinf_d.hinf_norm <= 1.1 * hinf_d.hinf_norm_full


def test_reported_closed_loop_matches_python_control(hinf_d):
    for full in (True, False):
        ours = control.ss(*hinf_d.closed_loop(full=full), hinf_d.dt)
        theirs = _lft(hinf_d, full)
        z = np.exp(1j * np.array([0.0, 0.3, 2.0, 10.0, 50.0]) * hinf_d.dt)
        np.testing.assert_allclose(ours(z), theirs(z), rtol=1e-8, atol=1e-10)


def test_bisection_brackets_gamma(hinf_d):
    assert hinf_d.gamma_rejected is not None
    assert hinf_d.gamma_rejected < hinf_d.gamma <= hinf_d.gamma_rejected * (1.0 + 1e-3)
    assert hinf_d.gamma_min_tried <= hinf_d.gamma_rejected


def test_given_gamma_is_used_or_rejected(hinf_d):
    design = design_hinf_disturbance(design_model(), gamma=2.0 * hinf_d.gamma)
    assert design.gamma == 2.0 * hinf_d.gamma and design.gamma_rejected is None
    assert design.hinf_norm_full <= design.gamma
    with pytest.raises(InfeasibleAttenuationError, match="raise gamma"):
        design_hinf_disturbance(design_model(), gamma=0.5 * hinf_d.gamma)


def test_reduction_and_orders(hinf_d):
    P = hinf_d.plant
    assert hinf_d.full_order == P.n == 14
    assert hinf_d.reduced and hinf_d.order == 4
    assert hinf_d.Bk.shape == (hinf_d.order, 6) and hinf_d.Dk.shape == (2, 6)
    design = design_hinf_disturbance(design_model(), reduce_to=None)
    assert not design.reduced and design.order == design.full_order == 14


# --- generalized plant --------------------------------------------------------------------------
def test_generalized_plant_structure(hinf_d):
    P, w = hinf_d.plant, hinf_d.weights
    assert (P.n, P.n_w, P.n_u, P.n_z, P.n_y) == (14, 10, 2, 5, 6)
    assert len(DISTURBANCE_MEASUREMENT_NAMES) == P.n_y
    assert np.linalg.matrix_rank(P.D12) == 2 and np.linalg.matrix_rank(P.D21) == 6
    np.testing.assert_array_equal(P.D22, 0.0)
    # the nominal generalized plant sits inside, unchanged
    nominal = _generalized_plant(hinf_d.system, w, hinf_d.measured)
    np.testing.assert_array_equal(P.A[:nominal.n, :nominal.n], nominal.A)
    np.testing.assert_array_equal(P.B1[:nominal.n, :nominal.n_w], nominal.B1)
    np.testing.assert_array_equal(P.C2[:nominal.n_y, :nominal.n], nominal.C2)
    # the shaped torques enter through the design model's G
    model = hinf_d.system
    np.testing.assert_array_equal(P.A[:model.n, nominal.n:nominal.n + 2], model.G)
    # w_L -> d^_L (the measurement, u = 0) is W_d(s) times the UDE's model (1 - a) / (z - a), unit DC gain
    gain, corner = hinf_d.Wd_shape
    a = hinf_d.estimator.lowpass_pole
    for omega in (0.01, 0.7):  # (z = 1 is a pole of the open loop: the roll integrator)
        z = np.exp(1j * omega * P.dt)
        response = P.C2[4] @ np.linalg.solve(z * np.eye(P.n) - P.A, P.B1[:, 6])
        zoh_pole = np.exp(-corner * P.dt)
        expected = gain * (1.0 - zoh_pole) / (z - zoh_pole) * (1.0 - a) / (z - a)
        assert response == pytest.approx(expected, rel=1e-7)
    np.testing.assert_allclose(np.abs(P.D21[4:, 8:]), np.diag(hinf_d.Wn_d))


# --- stability ----------------------------------------------------------------------------------
def test_closed_loop_with_design_model_is_schur_stable(hinf_d):
    loop = _protocol_loop_by_probing(hinf_d.controller(), "design")
    assert _radius(loop) < 1.0
    assert np.max(np.abs(hinf_d.closed_loop_eigenvalues)) < 1.0
    # the reported eigenvalues are this loop's (the command buffer's delay line adds a nilpotent block at
    # zero, whose computed eigenvalues scatter around 0: compare the others)
    reported, probed = np.abs(hinf_d.closed_loop_eigenvalues), np.abs(np.linalg.eigvals(loop))
    assert reported.size == probed.size
    np.testing.assert_allclose(np.sort(reported[reported > 0.05]), np.sort(probed[probed > 0.05]), atol=1e-8)
    assert np.max(np.abs(hinf_d.generalized_closed_loop_eigenvalues)) < 1.0


def test_closed_loop_with_the_thesis_plant_is_schur_stable(hinf_d):
    """Actuators and the pure 5-sample delay, which the UDE's model of d^ does not know."""
    assert _radius(_protocol_loop_by_probing(hinf_d.controller(), "thesis")) < 0.99


# --- the disturbed roll doublet (acceptance) -----------------------------------------------------
def test_disturbed_roll_doublet_on_the_thesis_plant(hinf_d):
    ctrl = hinf_d.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS)
    result = simulate(truth_plant("thesis"), ctrl, roll_doublet(disturbances=True))
    assert result.status == "ok"
    metrics = roll_doublet_metrics(result)
    assert not metrics.saturated
    assert metrics.peak_da_deg < 0.9 * np.degrees(INPUT_LIMITS[0])
    assert metrics.peak_dr_deg < 0.9 * np.degrees(INPUT_LIMITS[1])
    assert abs(metrics.e_phi_31s_deg) < 0.1 and abs(metrics.e_phi_end_deg) < 0.1
    assert np.isfinite(metrics.Ts1_s) and np.isfinite(metrics.Ts2_s)
    assert ctrl.state_dim == hinf_d.order + 4


def test_the_estimate_is_what_rejects_the_45s_step(hinf_d):
    """The nominal design (no d^) leaves a large error 5 s after the last step; the variant does not."""
    scenario = roll_doublet(disturbances=True)
    nominal = design_hinf(design_model()).controller(input_limits=INPUT_LIMITS)
    end_nominal = roll_doublet_metrics(simulate(truth_plant("thesis"), nominal, scenario)).e_phi_end_deg
    ctrl = hinf_d.controller(input_limits=INPUT_LIMITS)
    end_variant = roll_doublet_metrics(simulate(truth_plant("thesis"), ctrl, scenario)).e_phi_end_deg
    assert abs(end_nominal) > 0.3 > 0.1 > abs(end_variant)


def test_undisturbed_roll_doublet_still_settles(hinf_d):
    for kind in ("design", "thesis", "sideslip"):
        result = simulate(truth_plant(kind), hinf_d.controller(input_limits=INPUT_LIMITS), roll_doublet())
        assert result.status == "ok"
        metrics = roll_doublet_metrics(result)
        assert not metrics.saturated and metrics.Ts1_s < 3.0 and metrics.Ts2_s < 3.0


# --- controller protocol ------------------------------------------------------------------------
def test_controller_protocol_state_dim_and_memory(hinf_d):
    ctrl = hinf_d.controller(input_limits=INPUT_LIMITS)
    assert isinstance(ctrl, Controller)
    ude = hinf_d.estimator
    assert (ude.n, ude.q, ude.input_delay) == (2, 2, INPUT_DELAY_STEPS)
    assert ctrl.state_dim == hinf_d.order + 2 + 2 and ctrl.name == "hinf"
    assert ctrl.memory_size == hinf_d.order + ude.memory_size
    assert ctrl.initial_memory((3,)).shape == (3, ctrl.memory_size)
    assert "command buffer" in ctrl.state_description and "delay line" in ctrl.state_description
    assert f"{hinf_d.order} H-infinity" in ctrl.state_description


def test_controller_batch_equals_single_steps(hinf_d, rng):
    ctrl = hinf_d.controller(input_limits=INPUT_LIMITS)
    batch = (4, 3)
    memory = ctrl.initial_memory(batch)
    singles = {index: ctrl.initial_memory() for index in np.ndindex(*batch)}
    for _ in range(8):
        measurement = rng.normal(size=(*batch, 3)) * 0.3
        ref_now, ref_next = rng.normal(size=(*batch, 2)), rng.normal(size=(*batch, 2))
        u, memory = ctrl.step(memory, measurement, ref_now, ref_next)
        assert u.shape == (*batch, 2) and memory.shape == (*batch, ctrl.memory_size)
        for index in np.ndindex(*batch):
            u_one, singles[index] = ctrl.step(singles[index], measurement[index], ref_now[index], ref_next[index])
            np.testing.assert_allclose(u[index], u_one, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(memory[index], singles[index], rtol=1e-12, atol=1e-15)
    # a single memory broadcasts against a batch of measurements
    u_b, memory_b = ctrl.step(ctrl.initial_memory(), np.ones((5, 3)) * 0.1, np.zeros(2), np.zeros(2))
    assert u_b.shape == (5, 2) and memory_b.shape == (5, ctrl.memory_size)


def test_controller_step_runs_the_ude_and_the_state_space_law(hinf_d, rng):
    ctrl = hinf_d.controller()
    ude, order = hinf_d.estimator, hinf_d.order
    memory = rng.normal(size=ctrl.memory_size) * 0.1
    measurement, ref_now, ref_next = rng.normal(size=3) * 0.1, rng.normal(size=2), rng.normal(size=2)
    u, memory_next = ctrl.step(memory, measurement, ref_now, ref_next)
    xk = memory[:order]
    updated = ude.update(memory[order:], measurement[:2])
    y = np.concatenate([[ref_next[0]], measurement, ude.estimate(updated)])
    np.testing.assert_allclose(u, hinf_d.Ck @ xk + hinf_d.Dk @ y, rtol=1e-12)
    np.testing.assert_allclose(memory_next[:order], hinf_d.Ak @ xk + hinf_d.Bk @ y, rtol=1e-12)
    np.testing.assert_allclose(memory_next[order:], ude.push(updated, u), rtol=1e-12)
    # ref_now and the yaw reference are not used
    u_other, _ = ctrl.step(memory, measurement, ref_now + 1.0, ref_next + np.array([0.0, 1.0]))
    np.testing.assert_array_equal(u, u_other)


def test_controller_clips_and_records_the_clipped_command(hinf_d):
    ctrl = hinf_d.controller(input_limits=INPUT_LIMITS)
    u, memory = ctrl.step(ctrl.initial_memory(), np.array([0.0, 0.0, -50.0]), np.zeros(2), np.array([50.0, 0.0]))
    assert np.all(np.abs(u) <= INPUT_LIMITS) and np.any(np.abs(u) == INPUT_LIMITS)
    ude = hinf_d.estimator
    newest = memory[hinf_d.order + ude.n + ude.buffer_size - 2: hinf_d.order + ude.n + ude.buffer_size]
    np.testing.assert_array_equal(newest, u)


def test_explicit_estimator_like_the_configuration_builds_it(hinf_d):
    estimator = design_inversion_ude(lateral_model().discretize(0.04), measured=(0, 1), input_delay=INPUT_DELAY_STEPS)
    design = design_hinf_disturbance(design_model(), estimator=estimator)
    np.testing.assert_allclose(design.Dk, hinf_d.Dk, rtol=1e-9, atol=1e-12)
    ctrl = hinf_d.controller(estimator=estimator)
    assert ctrl.estimator is estimator


def test_result_is_frozen_and_gains_are_json_ready(hinf_d):
    with pytest.raises(ValueError, match="read-only"):
        hinf_d.Ak[0, 0] = 1.0
    with pytest.raises(AttributeError):
        hinf_d.gamma = 1.0  # type: ignore[misc]
    gains = hinf_d.gains()
    for key in ("Ak", "Bk", "Ck", "Dk", "gamma", "weight_Wd_shape", "weight_Wn_d", "ude_lowpass_pole", "weight_Wu"):
        assert key in gains
    assert all(isinstance(value, np.ndarray) and np.isrealobj(value) for value in gains.values())
    json.dumps({key: value.tolist() for key, value in gains.items()})
    assert hinf_d.Wd_shape == DEFAULT_WD_SHAPE


# --- bad input ----------------------------------------------------------------------------------
def _small_ude(dt: float = 0.04):
    return design_inversion_ude(LinearSystem(A=[[0.9]], B=[[1.0, 1.0]], C=[[1.0]], G=[[1.0]], dt=dt), measured=(0,))


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"Wd_shape": (0.0, 1.0)}, InvalidValueError, "Wd_shape"),
        ({"Wd_shape": (0.1, -1.0)}, InvalidValueError, "Wd_shape"),
        ({"Wd_shape": (np.nan, 1.0)}, InvalidValueError, "Wd_shape"),
        ({"Wd_shape": ("big", 1.0)}, InvalidValueError, "Wd_shape"),
        ({"Wd_shape": 0.1}, InvalidValueError, "Wd_shape"),
        ({"Wd_shape": (0.1, 1.0, 2.0)}, DimensionError, "Wd_shape"),
        ({"Wn_d": 0.0}, InvalidValueError, "Wn_d"),
        ({"Wn_d": (0.1, np.inf)}, InvalidValueError, "Wn_d"),
        ({"Wn_d": (0.1, 0.1, 0.1)}, DimensionError, "Wn_d"),
        ({"estimator": "ude"}, InvalidValueError, "estimator"),
        ({"tau": 0.0}, InvalidValueError, "tau"),
        ({"We1_gain": -1.0}, InvalidValueError, "We1_gain"),
        ({"We1_pole": np.inf}, InvalidValueError, "We1_pole"),
        ({"Wp": "big"}, InvalidValueError, "Wp"),
        ({"Wu": (1.0, 1.0, 1.0)}, DimensionError, "Wu"),
        ({"Wn": 0.0}, InvalidValueError, "Wn"),
        ({"Wd": 0.0}, InvalidValueError, "Wd"),
        ({"measured": (0, 1)}, DimensionError, "measured"),
        ({"measured": (0, 0, 2)}, InvalidValueError, "measured"),
        ({"gamma": -1.0}, InvalidValueError, "gamma"),
        ({"gamma_tol": 0.0}, InvalidValueError, "gamma_tol"),
        ({"gamma_backoff": 0.9}, InvalidValueError, "gamma_backoff"),
        ({"reduce_to": 2.5}, InvalidValueError, "reduce_to"),
        ({"max_norm_increase": -0.1}, InvalidValueError, "max_norm_increase"),
    ],
)
def test_bad_arguments_raise_naming_the_argument(kwargs, error, match):
    with pytest.raises(error, match=match):
        design_hinf_disturbance(design_model(), **kwargs)


def test_bad_estimators_raise_naming_the_estimator(hinf_d):
    with pytest.raises(DimensionError, match="estimator must estimate q = 2"):
        design_hinf_disturbance(design_model(), estimator=_small_ude())
    other_rate = design_inversion_ude(lateral_model().discretize(0.02), measured=(0, 1), input_delay=10)
    with pytest.raises(InvalidValueError, match="estimator must run at"):
        design_hinf_disturbance(design_model(), estimator=other_rate)
    with pytest.raises(InvalidValueError, match="estimator must be an InversionUDE"):
        hinf_d.controller(estimator=object())  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match="estimator"):
        hinf_d.controller(estimator=_small_ude())


def test_bad_systems_raise_naming_the_system():
    model = design_model()
    with pytest.raises(InvalidValueError, match="system must be discrete"):
        design_hinf_disturbance(lateral_model())
    with pytest.raises(InvalidValueError, match="system must be a LinearSystem"):
        design_hinf_disturbance(model.to_control())  # type: ignore[arg-type]
    no_torques = LinearSystem(A=model.A, B=model.B, C=model.C, dt=model.dt)
    with pytest.raises(DimensionError, match="system must have q = 2 disturbance inputs"):
        design_hinf_disturbance(no_torques)


def test_controller_rejects_bad_arguments(hinf_d):
    with pytest.raises(InvalidValueError, match="measured"):
        hinf_d.controller(measured=(1, 0, 2))
    with pytest.raises(InvalidValueError, match="input_limits"):
        hinf_d.controller(input_limits=(0.1, -0.1))
    ctrl = hinf_d.controller()
    with pytest.raises(DimensionError, match="measurement"):
        ctrl.step(ctrl.initial_memory(), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(DimensionError, match="memory"):
        ctrl.step(np.zeros(hinf_d.order), np.zeros(3), np.zeros(2), np.zeros(2))


def test_missing_slycot_raises_the_nominal_import_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "slycot", None)
    with pytest.raises(ImportError, match=r"uavtrack\[robust\]") as caught:
        design_hinf_disturbance(design_model())
    assert str(caught.value) == SLYCOT_MISSING
