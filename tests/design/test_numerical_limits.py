"""Designs at the numerical limits (issue 13): tiny input weights, zero DC gain, complex input.

- fault 3: ``R = 1e-20 I`` crashed in the ``M2`` inverse with a raw ``LinAlgError: Singular matrix``;
  now every DARE-based design raises :class:`RiccatiError` naming ``R`` and the numbers, and cheap
  control that is still representable (``R = 1e-12 I``) is designed without forming ``R^-1``;
- ``B = 0`` or tracked outputs that all have zero DC gain gave ``K_r = 0`` silently;
- complex weights and matrices were cast to real (the imaginary part dropped).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uavtrack._validation import finite_number, positive_scalar, weight_matrix, whole_number
from uavtrack.design import NoPrestabilization, PolePlacement, PrestabilizeLQR, design_lq_tracker
from uavtrack.design.baselines.lq_baselines import design_lq_servo, design_simple_lq
from uavtrack.design.baselines.pid import design_pid
from uavtrack.design.minimax import design_minimax_tracker
from uavtrack.errors import InvalidValueError, RiccatiError
from uavtrack.experiments.config import NOMINAL_PRESTABILIZING_POLES, LQTrackerConfig
from uavtrack.models import LinearSystem
from uavtrack.models.ultrastick import design_model

POLES = PolePlacement(NOMINAL_PRESTABILIZING_POLES)
TINY_R = 1e-20 * np.eye(2)
LOST_R = (r"input weight R is lost to rounding next to B\^T P B in R\[\d, \d\] \(eigenvalue of R 1e-20, against .* "
          r"below machine epsilon 2\.22e-16; condition number of R \+ B\^T P B")


@pytest.fixture(scope="module")
def model() -> LinearSystem:
    return design_model()


def _weights(**overrides: Any) -> dict[str, Any]:
    config = LQTrackerConfig()
    weights: dict[str, Any] = {"Q1": np.diag(config.Q1_diag), "Q2": np.diag(config.Q2_diag),
                               "R": np.diag(config.R_diag)}
    weights.update(overrides)
    return weights


# --- fault 3: a tiny input weight ------------------------------------------------------------------


def test_tiny_input_weight_in_the_lq_tracker_raises_riccati_error_naming_r(model):
    with pytest.raises(RiccatiError, match=LOST_R) as info:
        design_lq_tracker(model, **_weights(R=TINY_R), prestabilize=POLES)
    message = str(info.value)
    assert "the centred tracking DARE" in message and "\n" not in message
    assert isinstance(info.value, np.linalg.LinAlgError)


def test_tiny_input_weight_in_the_minimax_tracker_raises_riccati_error_naming_r(model):
    with pytest.raises(RiccatiError, match=LOST_R):
        design_minimax_tracker(model, **_weights(R=TINY_R), R_d=np.eye(4), prestabilize=POLES)


@pytest.mark.parametrize("design", [
    lambda system: design_simple_lq(system, w_p=1e-4, w_phi=87.9, w_rbar=5500.0, R=TINY_R),
    lambda system: design_lq_servo(system, w_p=1.84, w_rbar=365.0, w_integral=100.0, R=TINY_R),
], ids=("simple-lq", "lq-servo"))
def test_tiny_input_weight_in_the_lq_baselines_raises_riccati_error_naming_r(model, design):
    with pytest.raises(RiccatiError, match=LOST_R):
        design(model)


def test_tiny_prestabilizing_input_weight_is_named(model):
    with pytest.raises(RiccatiError, match=r"pre-stabilizing LQR DARE.*input weight prestabilize\.R is lost to "
                                           r"rounding next to B\^T P B in prestabilize\.R\[\d, \d\]"):
        design_lq_tracker(model, **_weights(), prestabilize=PrestabilizeLQR(Q=np.eye(8), R=TINY_R))


def test_cheap_control_that_is_still_representable_is_designed_without_r_inverse(model):
    # R = 1e-12 I: I + P B R^-1 B^T has condition number ~1e15, R + B^T P B ~1.4; the forcing-function
    # matrices must still satisfy eqs. 2.18 with N = (Phi - B K_x2)^T, and K_S2 = (R + B^T P B)^-1 B^T S2
    design = design_lq_tracker(model, **_weights(R=1e-12 * np.eye(2)), prestabilize=POLES)
    B, P, R = design.system.B, design.P, design.weights.R
    N = (design.Phi - B @ design.K_x2).T
    QH = design.weights.Q @ design.weights.H
    scale = np.linalg.norm(design.S1) + np.linalg.norm(N @ design.S2) + np.linalg.norm(QH)  # S ~ 1e7 here
    assert np.linalg.norm(design.S1 - N @ design.S2 - QH) <= 1e-10 * scale
    assert np.linalg.norm(N @ design.S1 + (np.eye(design.system.n) - 2 * N) @ design.S2) <= 1e-10 * scale
    np.testing.assert_allclose(design.K_S2, np.linalg.solve(R + B.T @ P @ B, B.T @ design.S2), rtol=1e-9,
                               atol=1e-12 * np.max(np.abs(design.K_S2)))


# --- B = 0 and zero DC gain ------------------------------------------------------------------------


def _stable_system(B: np.ndarray) -> LinearSystem:
    A = np.array([[0.5, 0.1], [0.0, 0.6]])
    return LinearSystem(A=A, B=B, C=np.array([[1.0, 0.0]]), dt=0.1, output_names=("y_pos",))


def test_zero_input_matrix_raises_instead_of_a_zero_feedforward():
    with pytest.raises(InvalidValueError, match=r"y_pos all have zero DC gain.*B is zero.*K_r would be 0"):
        design_lq_tracker(_stable_system(np.zeros((2, 1))), Q1=np.eye(2), Q2=np.eye(1), R=np.eye(1),
                          prestabilize=NoPrestabilization())


def test_only_zero_dc_gain_outputs_tracked_raises_naming_them(model):
    washout_only = LinearSystem(A=model.A, B=model.B, C=model.C[1:], dt=model.dt, state_names=model.state_names,
                                output_names=("r_bar",))
    with pytest.raises(InvalidValueError, match=r"tracked outputs r_bar all have zero DC gain.*no input moves them"):
        design_lq_tracker(washout_only, Q1=np.eye(8), Q2=np.eye(1), R=np.eye(2), prestabilize=POLES)


def test_minimax_refuses_zero_dc_gain_before_the_gamma_search(model):
    washout_only = LinearSystem(A=model.A, B=model.B, C=model.C[1:], G=model.G, dt=model.dt,
                                output_names=("r_bar",))
    with pytest.raises(InvalidValueError, match=r"r_bar all have zero DC gain"):
        design_minimax_tracker(washout_only, Q1=np.eye(8), Q2=np.eye(1), R=np.eye(2), R_d=np.eye(4),
                               prestabilize=POLES)


def test_a_zero_dc_gain_output_beside_others_is_recorded(tracker):
    # the washed-out yaw rate is zero in any steady state: its column of K_r is zero, and the design says so
    assert tracker.zero_dc_gain_outputs == ("r_bar",)
    np.testing.assert_allclose(tracker.K_r[:, 1], 0.0, atol=1e-12)
    assert np.all(np.abs(tracker.K_r[:, 0]) > 1e-3)


# --- complex input ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["Q1", "Q2", "R"])
def test_complex_weight_is_refused_naming_it(model, name):
    complex_weight = _weights()[name].astype(complex)
    complex_weight[0, 0] += 1e-3j
    with pytest.raises(InvalidValueError, match=rf"^{name} must be real; entry \(0, 0\) is complex"):
        design_lq_tracker(model, **_weights(**{name: complex_weight}), prestabilize=POLES)


@pytest.mark.parametrize("name", ["A", "B", "C", "D", "G"])
def test_complex_system_matrix_is_refused_naming_it(name):
    matrices: dict[str, Any] = {"A": np.eye(2) * 0.5, "B": np.ones((2, 1)), "C": np.eye(2), "D": np.zeros((2, 1)),
                                "G": np.ones((2, 1))}
    matrices[name] = matrices[name] * (1.0 + 0.5j)
    with pytest.raises(InvalidValueError, match=rf"^{name} must be real"):
        LinearSystem(**matrices, dt=0.1)


def test_complex_array_with_zero_imaginary_part_is_refused_too():
    with pytest.raises(InvalidValueError, match=r"R must be real; got a complex array .*imaginary parts zero"):
        weight_matrix("R", np.eye(2, dtype=complex), 2, "(2, 2)", definite=True)


@pytest.mark.parametrize("check", [
    lambda: positive_scalar("dt", np.complex128(0.1 + 0j)),
    lambda: positive_scalar("dt", 0.1 + 1j),
    lambda: finite_number("gamma", 2j),
    lambda: whole_number("horizon", np.complex128(10)),
    lambda: LinearSystem(A=np.eye(1) * 0.5, B=np.ones((1, 1)), C=np.eye(1), dt=np.complex128(0.1)),
    lambda: design_simple_lq(design_model(), w_p=1e-4 + 0j, w_phi=87.9, w_rbar=5500.0, R=np.eye(2)),
    lambda: design_pid(K_p=np.complex128(0.25)),
], ids=("numpy-complex-dt", "python-complex-dt", "gamma", "horizon", "system-dt", "simple-lq-w_p", "pid-K_p"))
def test_complex_scalars_are_refused(check):
    with pytest.raises(InvalidValueError, match=r"\(real\)|must be a finite|complex"):
        check()
