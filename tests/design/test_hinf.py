"""Discrete H-infinity baseline (thesis Section 2.5): norm bound, stability, bisection, reduction, errors."""

from __future__ import annotations

import json
import sys
import types

import control
import numpy as np
import pytest
import slycot

from uavtrack.analysis.metrics import roll_doublet_metrics
from uavtrack.design.baselines.hinf import (
    HinfDesign,
    _balanced_truncation,
    _import_slycot,
    _synthesize,
    design_hinf,
)
from uavtrack.design.controller import Controller
from uavtrack.errors import DimensionError, InfeasibleAttenuationError, InvalidValueError
from uavtrack.models import LinearSystem
from uavtrack.models.ultrastick import INPUT_LIMITS, design_model, lateral_model, truth_plant
from uavtrack.sim import simulate
from uavtrack.sim.linear.scenario import roll_doublet


@pytest.fixture(scope="module")
def hinf() -> HinfDesign:
    return design_hinf(design_model())


def _lft(design: HinfDesign, full: bool) -> control.StateSpace:
    """Independent closed loop: python-control's lower LFT of the generalized plant and the controller."""
    P = design.plant
    plant = control.ss(P.A, P.B, P.C, P.D, P.dt)
    K = (design.Ak_full, design.Bk_full, design.Ck_full, design.Dk_full) if full else (
        design.Ak, design.Bk, design.Ck, design.Dk)
    return plant.lft(control.ss(*K, P.dt), nu=P.n_u, ny=P.n_y)


def _peak_gain(system: control.StateSpace, points: int = 2000) -> float:
    """Largest singular value of the frequency response on a dense grid of [0, pi/dt]."""
    omega = np.linspace(0.0, np.pi / system.dt, points)
    response = system(np.exp(1j * omega * system.dt))
    return float(max(np.linalg.svd(response[:, :, i], compute_uv=False)[0] for i in range(points)))


def _radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


# --- norm bound and stability -------------------------------------------------------------------
def test_full_controller_peak_gain_is_at_most_gamma(hinf):
    loop = _lft(hinf, full=True)
    assert _radius(loop.A) < 1.0
    peak = _peak_gain(loop)
    assert peak <= hinf.gamma * (1.0 + 1e-6)
    assert peak <= hinf.hinf_norm_full * (1.0 + 1e-6)
    # the grid sees (nearly) the reported norm: it is not a loose bound
    assert peak >= 0.99 * hinf.hinf_norm_full


def test_reported_closed_loop_matches_python_control(hinf):
    for full in (True, False):
        A, B, C, D = hinf.closed_loop(full=full)
        ours = control.ss(A, B, C, D, hinf.dt)
        theirs = _lft(hinf, full)
        omega = np.array([0.0, 0.3, 2.0, 10.0, 50.0])
        z = np.exp(1j * omega * hinf.dt)
        np.testing.assert_allclose(ours(z), theirs(z), rtol=1e-8, atol=1e-10)


def test_reduced_controller_closed_loop_is_stable_and_close(hinf):
    assert hinf.full_order == 10
    assert hinf.reduced and hinf.order == 4
    assert hinf.Ak.shape == (4, 4) and hinf.Bk.shape == (4, 4) and hinf.Ck.shape == (2, 4) and hinf.Dk.shape == (2, 4)
    loop = _lft(hinf, full=False)
    assert _radius(loop.A) < 1.0
    peak = _peak_gain(loop)
    assert peak <= hinf.hinf_norm * (1.0 + 1e-6)
    assert hinf.hinf_norm <= 1.1 * hinf.hinf_norm_full


def test_closed_loop_with_design_model_is_schur_stable(hinf):
    model = design_model()
    select = np.eye(model.n)[:3]
    controller = control.ss(hinf.Ak, hinf.Bk[:, 1:], hinf.Ck, hinf.Dk[:, 1:], model.dt)
    plant = control.ss(model.A, model.B, select, np.zeros((3, 2)), model.dt)
    loop = control.feedback(plant, controller, sign=+1)  # u = K y (the H-infinity sign)
    assert _radius(loop.A) < 1.0
    assert np.max(np.abs(hinf.closed_loop_eigenvalues)) < 1.0
    np.testing.assert_allclose(np.sort(np.abs(hinf.closed_loop_eigenvalues)),
                               np.sort(np.abs(np.linalg.eigvals(loop.A))), atol=1e-8)
    assert np.max(np.abs(hinf.generalized_closed_loop_eigenvalues)) < 1.0


def test_generalized_plant_structure(hinf):
    P, w = hinf.plant, hinf.weights
    assert (P.n, P.n_w, P.n_u, P.n_z, P.n_y) == (10, 6, 2, 5, 4)
    assert np.linalg.matrix_rank(P.D12) == 2 and np.linalg.matrix_rank(P.D21) == 4
    np.testing.assert_array_equal(P.D22, 0.0)
    # phi_ref -> We1 (T_ry phi_ref - phi) with u = 0 is W_e1(s) T_ry(s) at low frequency
    omega = 0.01
    z = np.exp(1j * omega * P.dt)
    gain = P.C1[0] @ np.linalg.solve(z * np.eye(P.n) - P.A, P.B1[:, 0])
    s = 1j * omega
    expected = w.We1_gain * (s / w.We1_zero + 1) / (s / w.We1_pole + 1) / (w.tau * s + 1)
    assert abs(gain) == pytest.approx(abs(expected), rel=1e-3)


# --- bisection ----------------------------------------------------------------------------------
def test_bisection_brackets_and_rejects_below(hinf):
    assert hinf.gamma_rejected is not None
    assert hinf.gamma_rejected < hinf.gamma <= hinf.gamma_rejected * (1.0 + 1e-3)
    assert hinf.gamma_min_tried <= hinf.gamma_rejected
    assert hinf.hinf_norm_full <= hinf.gamma * (1.0 + 1e-6)
    lib = _import_slycot()
    for gamma in (hinf.gamma_rejected, hinf.gamma * (1.0 - 2e-3), 0.5 * hinf.gamma):
        attempt = _synthesize(lib, hinf.plant, gamma)
        assert not attempt.accepted
        if attempt.controller is not None:  # the routine reported success: the check must have caught it
            A_cl = hinf.plant.closed_loop(*attempt.controller)[0]
            assert _radius(A_cl) >= 1.0 - 1e-9 or attempt.norm > gamma


def test_success_reported_by_sb10dd_is_not_trusted(monkeypatch):
    """A fake routine that reports success with a zero controller below gamma = 1 must not be accepted."""
    threshold = 1.0

    def fake_sb10dd(n, m, np_, ncon, nmeas, gamma, A, B, C, D, *args, **kwargs):
        if gamma >= threshold:
            return slycot.sb10dd(n, m, np_, ncon, nmeas, gamma, A, B, C, D)
        zeros = (np.zeros((n, n)), np.zeros((n, nmeas)), np.zeros((ncon, n)), np.zeros((ncon, nmeas)))
        return (gamma, *zeros, np.zeros((n, n)), np.zeros((n, n)), np.ones(8))

    fake = types.SimpleNamespace(sb10dd=fake_sb10dd, ab13dd=slycot.ab13dd)
    monkeypatch.setitem(sys.modules, "slycot", fake)
    design = design_hinf(design_model())
    assert design.gamma >= threshold
    assert design.gamma_rejected is not None and design.gamma_rejected < threshold
    assert _radius(design.closed_loop(full=True)[0]) < 1.0
    attempt = _synthesize(fake, design.plant, 0.9 * threshold)
    assert attempt.controller is not None and not attempt.accepted
    assert "unstable" in attempt.reason


def test_given_gamma_is_used_or_rejected(hinf):
    design = design_hinf(design_model(), gamma=2.0 * hinf.gamma)
    assert design.gamma == 2.0 * hinf.gamma and design.gamma_rejected is None
    assert design.hinf_norm_full <= design.gamma
    with pytest.raises(InfeasibleAttenuationError, match="raise gamma"):
        design_hinf(design_model(), gamma=0.5 * hinf.gamma)


def test_unstabilizable_system_is_infeasible():
    model = design_model()
    dead = LinearSystem(A=model.A, B=np.zeros_like(model.B), C=model.C, dt=model.dt)
    with pytest.raises(InfeasibleAttenuationError, match="stabilizable"):
        design_hinf(dead)


# --- reduction ----------------------------------------------------------------------------------
def test_balanced_truncation_of_a_stable_system(rng):
    n, m, p = 6, 2, 3
    A = rng.normal(size=(n, n))
    A *= 0.8 / _radius(A)
    B, C, D = rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m))
    (Ar, Br, Cr, Dr), hsv = _balanced_truncation(A, B, C, D, n)
    full, same = control.ss(A, B, C, D, 0.1), control.ss(Ar, Br, Cr, Dr, 0.1)
    z = np.exp(1j * np.array([0.0, 1.0, 5.0, 20.0]) * 0.1)
    np.testing.assert_allclose(same(z), full(z), rtol=1e-8, atol=1e-10)
    P = control.dlyap(A, B @ B.T)
    Q = control.dlyap(A.T, C.T @ C)
    np.testing.assert_allclose(np.sort(hsv)[::-1], np.sort(np.sqrt(np.linalg.eigvals(P @ Q).real))[::-1], rtol=1e-7)
    (Ar, Br, Cr, Dr), _ = _balanced_truncation(A, B, C, D, 3)
    reduced = control.ss(Ar, Br, Cr, Dr, 0.1)
    # the truncation error bound 2 * sum of the discarded Hankel singular values
    assert _peak_gain(full - reduced, 500) <= 2.0 * np.sum(hsv[3:]) * (1.0 + 1e-9)


def test_balanced_truncation_keeps_unstable_modes(rng):
    A = np.diag([0.5, -0.3, 0.2, 1.5, 0.1])
    T = rng.normal(size=(5, 5))
    A = T @ A @ np.linalg.inv(T)
    B, C, D = rng.normal(size=(5, 2)), rng.normal(size=(2, 5)), np.zeros((2, 2))
    (Ar, _, _, _), hsv = _balanced_truncation(A, B, C, D, 3)
    assert Ar.shape == (3, 3) and hsv.size == 4
    eigs = np.linalg.eigvals(Ar)
    assert np.min(np.abs(eigs - 1.5)) < 1e-9


def test_no_reduction_keeps_the_full_controller():
    design = design_hinf(design_model(), reduce_to=None)
    assert not design.reduced and design.order == design.full_order == 10
    np.testing.assert_array_equal(design.Ak, design.Ak_full)
    assert "reduce_to=None" in design.reduction_note
    assert design.hinf_norm == design.hinf_norm_full


# --- the roll doublet ---------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["design", "thesis"])
def test_roll_doublet_is_stable_unsaturated_and_settles(hinf, kind):
    result = simulate(truth_plant(kind), hinf.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS),
                      roll_doublet())
    assert result.status == "ok"
    metrics = roll_doublet_metrics(result)
    assert not metrics.saturated
    assert np.isfinite(metrics.Ts1_s) and np.isfinite(metrics.Ts2_s)
    assert abs(metrics.e_phi_31s_deg) < 0.5 and abs(metrics.e_phi_end_deg) < 0.5


# --- controller protocol ------------------------------------------------------------------------
def test_controller_protocol_and_batch_equals_single_steps(hinf, rng):
    ctrl = hinf.controller(input_limits=INPUT_LIMITS)
    assert isinstance(ctrl, Controller)
    assert ctrl.state_dim == hinf.order and ctrl.name == "hinf"
    batch = (4, 3)
    memory = ctrl.initial_memory(batch)
    assert memory.shape == (*batch, hinf.order)
    singles = {index: ctrl.initial_memory() for index in np.ndindex(*batch)}
    for _ in range(5):
        measurement = rng.normal(size=(*batch, 3)) * 0.3
        ref_now, ref_next = rng.normal(size=(*batch, 2)), rng.normal(size=(*batch, 2))
        u, memory = ctrl.step(memory, measurement, ref_now, ref_next)
        assert u.shape == (*batch, 2)
        for index in np.ndindex(*batch):
            u_one, singles[index] = ctrl.step(singles[index], measurement[index], ref_now[index], ref_next[index])
            np.testing.assert_allclose(u[index], u_one, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(memory[index], singles[index], rtol=1e-12, atol=1e-15)


def test_controller_step_is_the_state_space_law(hinf, rng):
    ctrl = hinf.controller()
    x = rng.normal(size=hinf.order)
    measurement, ref_now, ref_next = rng.normal(size=3), rng.normal(size=2), rng.normal(size=2)
    u, x_next = ctrl.step(x, measurement, ref_now, ref_next)
    y = np.concatenate([[ref_next[0]], measurement])
    np.testing.assert_allclose(u, hinf.Ck @ x + hinf.Dk @ y, rtol=1e-12)
    np.testing.assert_allclose(x_next, hinf.Ak @ x + hinf.Bk @ y, rtol=1e-12)
    # ref_now and the yaw reference are not used
    u_other, _ = ctrl.step(x, measurement, ref_now + 1.0, ref_next + np.array([0.0, 1.0]))
    np.testing.assert_array_equal(u, u_other)


def test_controller_clips_to_input_limits(hinf):
    ctrl = hinf.controller(input_limits=INPUT_LIMITS)
    u, _ = ctrl.step(ctrl.initial_memory(), np.array([0.0, 0.0, -50.0]), np.zeros(2), np.array([50.0, 0.0]))
    assert np.all(np.abs(u) <= INPUT_LIMITS) and np.any(np.abs(u) == INPUT_LIMITS)


def test_controller_rejects_other_measured_indices_and_bad_limits(hinf):
    with pytest.raises(InvalidValueError, match="measured"):
        hinf.controller(measured=(1, 0, 2))
    with pytest.raises(InvalidValueError, match="input_limits"):
        hinf.controller(input_limits=(0.1, -0.1))
    with pytest.raises(DimensionError, match="measurement"):
        hinf.controller().step(np.zeros(hinf.order), np.zeros(2), np.zeros(2), np.zeros(2))


def test_result_is_frozen_and_gains_are_json_ready(hinf):
    with pytest.raises(ValueError, match="read-only"):
        hinf.Ak[0, 0] = 1.0
    with pytest.raises(AttributeError):
        hinf.gamma = 1.0  # type: ignore[misc]
    gains = hinf.gains()
    for key in ("Ak", "Bk", "Ck", "Dk", "gamma", "gamma_min_tried", "hinf_norm", "weight_Wu", "weight_tau"):
        assert key in gains
    assert all(isinstance(value, np.ndarray) and np.isrealobj(value) for value in gains.values())
    json.dumps({key: value.tolist() for key, value in gains.items()})
    np.testing.assert_array_equal(gains["Ak"], hinf.Ak)


# --- bad input ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"tau": 0.0}, InvalidValueError, "tau"),
        ({"tau": -0.3}, InvalidValueError, "tau"),
        ({"We1_gain": -1.0}, InvalidValueError, "We1_gain"),
        ({"We1_gain": np.nan}, InvalidValueError, "We1_gain"),
        ({"We1_zero": 0.0}, InvalidValueError, "We1_zero"),
        ({"We1_pole": np.inf}, InvalidValueError, "We1_pole"),
        ({"We2_gain": -0.1}, InvalidValueError, "We2_gain"),
        ({"Wp": np.inf}, InvalidValueError, "Wp"),
        ({"Wp": "big"}, InvalidValueError, "Wp"),
        ({"Wu": (1.0, -1.0)}, InvalidValueError, "Wu"),
        ({"Wu": (1.0, 1.0, 1.0)}, DimensionError, "Wu"),
        ({"Wn": 0.0}, InvalidValueError, "Wn"),
        ({"Wn": (0.1, np.nan, 0.1)}, InvalidValueError, "Wn"),
        ({"Wn": (0.1, 0.1)}, DimensionError, "Wn"),
        ({"Wd": 0.0}, InvalidValueError, "Wd"),
        ({"measured": (0, 1)}, DimensionError, "measured"),
        ({"measured": (0, 0, 2)}, InvalidValueError, "measured"),
        ({"measured": (0, 1, 8)}, InvalidValueError, "measured"),
        ({"gamma": -1.0}, InvalidValueError, "gamma"),
        ({"gamma_tol": 0.0}, InvalidValueError, "gamma_tol"),
        ({"gamma_backoff": 0.9}, InvalidValueError, "gamma_backoff"),
        ({"reduce_to": -1}, InvalidValueError, "reduce_to"),
        ({"reduce_to": 2.5}, InvalidValueError, "reduce_to"),
        ({"reduce_to": "four"}, InvalidValueError, "reduce_to"),
        ({"max_norm_increase": -0.1}, InvalidValueError, "max_norm_increase"),
    ],
)
def test_bad_arguments_raise_naming_the_argument(kwargs, error, match):
    with pytest.raises(error, match=match):
        design_hinf(design_model(), **kwargs)


def test_bad_systems_raise_naming_the_system():
    model = design_model()
    with pytest.raises(InvalidValueError, match="system must be discrete"):
        design_hinf(lateral_model())
    with pytest.raises(InvalidValueError, match="system must be a LinearSystem"):
        design_hinf(model.to_control())  # type: ignore[arg-type]
    one_input = LinearSystem(A=model.A, B=model.B[:, :1], C=model.C, dt=model.dt)
    with pytest.raises(DimensionError, match="system must have m = 2 inputs"):
        design_hinf(one_input)
    three_outputs = model.with_outputs(np.eye(model.n)[:3])
    with pytest.raises(DimensionError, match="system must have 2 outputs"):
        design_hinf(three_outputs)


def test_missing_slycot_raises_import_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "slycot", None)
    with pytest.raises(ImportError, match=r"uavtrack\[robust\]"):
        design_hinf(design_model())
