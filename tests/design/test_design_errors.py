"""Error paths of uavtrack.design: LQ tracker, pre-stabilization, finite horizon, reconstruction."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from uavtrack.design import (
    FiniteHorizonTracker,
    LeastSquaresTrackingWarning,
    LQTracker,
    NoPrestabilization,
    PolePlacement,
    PrestabilizeLQR,
    StateReconstruction,
    design_lq_tracker,
    finite_horizon_lq_tracker,
    finite_horizon_lqr,
)
from uavtrack.errors import DimensionError, InvalidValueError, NotStabilizableError, RiccatiError
from uavtrack.experiments.config import NOMINAL_PRESTABILIZING_POLES
from uavtrack.models import LinearSystem
from uavtrack.models.ultrastick import design_model

N_STATES, N_INPUTS, N_TRACKED = 8, 2, 2
GOOD_POLES = PolePlacement(NOMINAL_PRESTABILIZING_POLES)


@pytest.fixture(scope="module")
def model() -> LinearSystem:
    system = design_model()
    assert (system.n, system.m, system.p) == (N_STATES, N_INPUTS, N_TRACKED)
    return system


def _weights(**overrides: Any) -> dict[str, Any]:
    weights: dict[str, Any] = {
        "Q1": np.eye(N_STATES),
        "Q2": np.eye(N_TRACKED),
        "R": np.eye(N_INPUTS),
    }
    weights.update(overrides)
    return weights


def _with_entry(matrix: np.ndarray, index: tuple[int, int], value: float) -> np.ndarray:
    changed = np.array(matrix, dtype=float)
    changed[index] = value
    return changed


@pytest.fixture(scope="module")
def tracker(model: LinearSystem) -> LQTracker:
    return design_lq_tracker(model, **_weights(), prestabilize=GOOD_POLES)


# --- design_lq_tracker: weights -------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"Q1": np.eye(7)}, "Q1 must be (n, n) = (8, 8) for 8 states; got (7, 7)"),
        ({"Q1": np.ones((8, 7))}, "Q1 must be (n, n) = (8, 8) for 8 states; got (8, 7)"),
        (
            {"Q1": np.ones(3)},
            "Q1 must be a 2-D matrix (n, n) = (8, 8) for 8 states; got 1-D array of shape (3,)",
        ),
        ({"Q2": np.eye(3)}, "Q2 must be (r, r) = (2, 2) for 2 tracked outputs; got (3, 3)"),
        ({"Q2": np.ones(8)}, "Q2 must be a 2-D matrix (r, r) = (2, 2) for 2 tracked outputs"),
        (
            {"Q2": 1.0},
            "Q2 must be a 2-D matrix (r, r) = (2, 2) for 2 tracked outputs; got 0-D array",
        ),
        ({"R": np.eye(3)}, "R must be (m, m) = (2, 2) for 2 inputs; got (3, 3)"),
        ({"R": np.ones((1, 2))}, "R must be (m, m) = (2, 2) for 2 inputs; got (1, 2)"),
    ],
)
def test_weights_of_wrong_shape_raise_dimension_error(
    model: LinearSystem, overrides: dict[str, Any], message: str
) -> None:
    with pytest.raises(DimensionError, match=re.escape(message)):
        design_lq_tracker(model, **_weights(**overrides), prestabilize=GOOD_POLES)


@pytest.mark.parametrize("name", ["Q1", "Q2", "R"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_weight_raises_invalid_value_error(
    model: LinearSystem, name: str, bad: float
) -> None:
    weight = _with_entry(_weights()[name], (1, 1), bad)
    with pytest.raises(
        InvalidValueError, match=rf"^{name} must have only finite entries; entry \(1, 1\)"
    ):
        design_lq_tracker(model, **_weights(**{name: weight}), prestabilize=GOOD_POLES)


@pytest.mark.parametrize("name", ["Q1", "Q2", "R"])
def test_non_symmetric_weight_raises_invalid_value_error(model: LinearSystem, name: str) -> None:
    weight = _with_entry(_weights()[name], (0, 1), 0.5)
    with pytest.raises(
        InvalidValueError, match=rf"^{name} must be symmetric; \|\|{name} - {name}\^T\|\|"
    ):
        design_lq_tracker(model, **_weights(**{name: weight}), prestabilize=GOOD_POLES)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (
            {"Q1": _with_entry(np.eye(8), (3, 3), -1.0)},
            "Q1 must be positive semidefinite; its smallest eigenvalue is -1",
        ),
        ({"Q1": -np.ones(8)}, "Q1 must be positive semidefinite; its smallest eigenvalue is -1"),
        ({"Q2": np.diag([1.0, 0.0])}, "Q2 must be positive definite; its smallest eigenvalue is 0"),
        ({"Q2": np.zeros((2, 2))}, "Q2 must be positive definite"),
        (
            {"Q2": np.array([[1.0, 2.0], [2.0, 1.0]])},
            "Q2 must be positive definite; its smallest eigenvalue is -1",
        ),
        ({"R": np.diag([1.0, 0.0])}, "R must be positive definite; its smallest eigenvalue is 0"),
        ({"R": np.diag([1.0, -2.0])}, "R must be positive definite; its smallest eigenvalue is -2"),
    ],
)
def test_indefinite_weights_raise_invalid_value_error(
    model: LinearSystem, overrides: dict[str, Any], message: str
) -> None:
    with pytest.raises(InvalidValueError, match=re.escape(message)):
        design_lq_tracker(model, **_weights(**overrides), prestabilize=GOOD_POLES)


def test_semidefinite_q1_is_accepted(model: LinearSystem) -> None:
    # the counterpart of the checks above: Q1 only has to be semidefinite
    design = design_lq_tracker(model, **_weights(Q1=np.zeros(8)), prestabilize=GOOD_POLES)
    assert np.all(np.abs(design.closed_loop_eigenvalues) < 1.0)


def test_non_numeric_weight_raises_invalid_value_error(model: LinearSystem) -> None:
    with pytest.raises(InvalidValueError, match=r"^R must be a numeric array"):
        design_lq_tracker(model, **_weights(R="identity"), prestabilize=GOOD_POLES)


# --- design_lq_tracker: the system ----------------------------------------------------------


def _three_outputs_two_inputs() -> LinearSystem:
    return LinearSystem(
        A=0.5 * np.eye(3), B=[[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], C=np.eye(3), dt=0.1
    )


def test_more_outputs_than_inputs_raises_dimension_error() -> None:
    with pytest.raises(
        DimensionError,
        match=(
            r"r = 3 tracked outputs but only m = 2 inputs \(r > m\); "
            r"pass allow_more_outputs_than_inputs=True"
        ),
    ):
        design_lq_tracker(
            _three_outputs_two_inputs(),
            Q1=np.eye(3),
            Q2=np.eye(3),
            R=np.eye(2),
            prestabilize=NoPrestabilization(),
        )


def test_more_outputs_than_inputs_warns_when_allowed() -> None:
    with pytest.warns(LeastSquaresTrackingWarning, match="r = 3 tracked outputs for m = 2 inputs"):
        design = design_lq_tracker(
            _three_outputs_two_inputs(),
            Q1=np.eye(3),
            Q2=np.eye(3),
            R=np.eye(2),
            prestabilize=NoPrestabilization(),
            allow_more_outputs_than_inputs=True,
        )
    assert design.K_r.shape == (2, 3)


def test_rank_deficient_tracked_outputs_raise_invalid_value_error(model: LinearSystem) -> None:
    phi_row = np.eye(model.n)[model.state_index("phi")]
    twice_phi = model.with_outputs(np.vstack([phi_row, phi_row]))
    with pytest.raises(
        InvalidValueError,
        match=re.escape(
            "C_r must have full row rank r = 2 (independent tracked outputs); its rank is 1"
        ),
    ):
        design_lq_tracker(twice_phi, **_weights(), prestabilize=GOOD_POLES)


def test_continuous_system_raises_invalid_value_error() -> None:
    continuous = LinearSystem(A=-np.eye(2), B=np.eye(2), C=np.eye(2))
    with pytest.raises(InvalidValueError, match=re.escape("system must be discrete (dt set)")):
        design_lq_tracker(
            continuous, Q1=np.eye(2), Q2=np.eye(2), R=np.eye(2), prestabilize=NoPrestabilization()
        )


def test_non_system_raises_invalid_value_error() -> None:
    with pytest.raises(InvalidValueError, match=r"^system must be a LinearSystem; got dict"):
        design_lq_tracker({"A": np.eye(2)}, **_weights(), prestabilize=GOOD_POLES)  # type: ignore[arg-type]


def _unstabilizable() -> LinearSystem:
    """Mode 1.2 (state x0) is unstable and no input reaches it."""
    return LinearSystem(A=np.diag([1.2, 0.5]), B=[[0.0], [1.0]], C=[[0.0, 1.0]], dt=0.1)


@pytest.mark.parametrize(
    "prestabilize",
    [PrestabilizeLQR(Q=np.eye(2), R=np.eye(1)), PolePlacement((0.1, 0.2)), NoPrestabilization()],
)
def test_not_stabilizable_raises_not_stabilizable_error(prestabilize: Any) -> None:
    with pytest.raises(
        NotStabilizableError, match=r"^\(A, B\) is not stabilizable: the modes \[\(?1\.2"
    ):
        design_lq_tracker(
            _unstabilizable(), Q1=np.eye(2), Q2=np.eye(1), R=np.eye(1), prestabilize=prestabilize
        )


def test_not_stabilizable_error_is_a_linalg_error() -> None:
    with pytest.raises(np.linalg.LinAlgError, match="no input reaches them"):
        design_lq_tracker(
            _unstabilizable(),
            Q1=np.eye(2),
            Q2=np.eye(1),
            R=np.eye(1),
            prestabilize=NoPrestabilization(),
        )


def test_unsolvable_prestabilizing_dare_raises_riccati_error_with_diagnosis() -> None:
    # integrator at 1 on x0: reachable, but invisible through the pre-stabilizing
    # weight Q = diag(0, 1)
    system = LinearSystem(A=[[1.0, 0.0], [0.0, 0.5]], B=[[1.0], [1.0]], C=[[0.0, 1.0]], dt=0.1)
    with pytest.raises(
        RiccatiError, match=r"^the pre-stabilizing LQR DARE has no valid stabilizing solution"
    ) as info:
        design_lq_tracker(
            system,
            Q1=np.eye(2),
            Q2=np.eye(1),
            R=np.eye(1),
            prestabilize=PrestabilizeLQR(Q=np.diag([0.0, 1.0]), R=np.eye(1)),
        )
    assert "DARE solvability diagnosis" in str(info.value)
    assert info.value.report.solvable is False
    assert info.value.report.unit_circle_modes[0].unseen_states == ("x0",)


# --- pre-stabilization ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("poles", "message"),
    [
        ((0.5, 0.4, 0.3), "prestabilize.poles must hold n = 8 poles; got 3"),
        ((*NOMINAL_PRESTABILIZING_POLES, 0.1), "prestabilize.poles must hold n = 8 poles; got 9"),
        (
            (1.2, 0.36, 0.44, 0.45, 0.49, 0.55, 0.56, 0.86),
            "prestabilize.poles must lie inside the unit circle",
        ),
        (
            (1.0, 0.36, 0.44, 0.45, 0.49, 0.55, 0.56, 0.86),
            "prestabilize.poles must lie inside the unit circle",
        ),
        (
            (0.6 + 0.9j, 0.6 - 0.9j, 0.44, 0.45, 0.49, 0.55, 0.56, 0.86),
            "prestabilize.poles must lie inside the unit circle",
        ),
        (
            (0.5, 0.5, 0.5, 0.45, 0.49, 0.55, 0.56, 0.86),
            "prestabilize.poles: a pole may repeat at most rank(B) = 2 times",
        ),
        (
            (0.5 + 0.1j, 0.36, 0.44, 0.45, 0.49, 0.55, 0.56, 0.86),
            "prestabilize.poles could not be placed",
        ),
    ],
)
def test_bad_pole_placement_raises_invalid_value_error(
    model: LinearSystem, poles: tuple[complex, ...], message: str
) -> None:
    with pytest.raises(InvalidValueError, match=re.escape(message)):
        design_lq_tracker(model, **_weights(), prestabilize=PolePlacement(poles))


def test_no_prestabilization_on_the_design_model_raises(model: LinearSystem) -> None:
    # the roll angle phi is an integrator: eigenvalue 1
    with pytest.raises(
        InvalidValueError,
        match=re.escape("prestabilize: A is not Schur stable (spectral radius 1)"),
    ):
        design_lq_tracker(model, **_weights(), prestabilize=NoPrestabilization())


@pytest.mark.parametrize(
    ("spec", "error", "message"),
    [
        (
            PrestabilizeLQR(Q=np.eye(3), R=np.eye(2)),
            DimensionError,
            "prestabilize.Q must be (n, n) = (8, 8); got (3, 3)",
        ),
        (
            PrestabilizeLQR(Q=np.eye(8), R=np.eye(3)),
            DimensionError,
            "prestabilize.R must be (m, m) = (2, 2); got (3, 3)",
        ),
        (
            PrestabilizeLQR(Q=-np.eye(8), R=np.eye(2)),
            InvalidValueError,
            "prestabilize.Q must be positive semidefinite",
        ),
        (
            PrestabilizeLQR(Q=_with_entry(np.eye(8), (0, 7), 1.0), R=np.eye(2)),
            InvalidValueError,
            "prestabilize.Q must be symmetric",
        ),
        (
            PrestabilizeLQR(Q=_with_entry(np.eye(8), (2, 2), np.nan), R=np.eye(2)),
            InvalidValueError,
            "prestabilize.Q must have only finite entries",
        ),
        (
            PrestabilizeLQR(Q=np.eye(8), R=np.zeros((2, 2))),
            InvalidValueError,
            "prestabilize.R must be positive definite",
        ),
    ],
)
def test_bad_prestabilizing_lqr_weights_raise(
    model: LinearSystem, spec: PrestabilizeLQR, error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=re.escape(message)):
        design_lq_tracker(model, **_weights(), prestabilize=spec)


def test_unknown_prestabilization_raises(model: LinearSystem) -> None:
    with pytest.raises(
        InvalidValueError,
        match=(
            r"^prestabilize must be PrestabilizeLQR, PolePlacement or NoPrestabilization; "
            r"got 'lqr'"
        ),
    ):
        design_lq_tracker(model, **_weights(), prestabilize="lqr")  # type: ignore[arg-type]


# --- finite horizon -------------------------------------------------------------------------


@pytest.mark.parametrize("horizon", [0, -3, 2.5, "10"])
def test_finite_horizon_lqr_with_bad_horizon_raises(model: LinearSystem, horizon: Any) -> None:
    with pytest.raises(
        InvalidValueError, match=f"^horizon must be a whole number >= 1; got {horizon!r}$"
    ):
        finite_horizon_lqr(model, Q=np.eye(8), R=np.eye(2), horizon=horizon)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"Q": np.eye(2)}, DimensionError, "Q must be (n, n) = (8, 8); got (2, 2)"),
        ({"R": np.eye(8)}, DimensionError, "R must be (m, m) = (2, 2); got (8, 8)"),
        ({"R": np.zeros(2)}, InvalidValueError, "R must be positive definite"),
        ({"P_terminal": -np.eye(8)}, InvalidValueError, "P_terminal must be positive semidefinite"),
        (
            {"P_terminal": np.eye(3)},
            DimensionError,
            "P_terminal must be (n, n) = (8, 8); got (3, 3)",
        ),
    ],
)
def test_finite_horizon_lqr_with_bad_weights_raises(
    model: LinearSystem, kwargs: dict[str, Any], error: type[Exception], message: str
) -> None:
    arguments: dict[str, Any] = {"Q": np.eye(8), "R": np.eye(2), "horizon": 10}
    arguments.update(kwargs)
    with pytest.raises(error, match=re.escape(message)):
        finite_horizon_lqr(model, **arguments)


def test_finite_horizon_on_a_continuous_system_raises() -> None:
    continuous = LinearSystem(A=-np.eye(2), B=np.eye(2), C=np.eye(2))
    with pytest.raises(InvalidValueError, match=re.escape("system must be discrete (dt set)")):
        finite_horizon_lqr(continuous, Q=np.eye(2), R=np.eye(2), horizon=5)
    with pytest.raises(InvalidValueError, match=re.escape("system must be discrete (dt set)")):
        finite_horizon_lq_tracker(
            continuous, Q1=np.eye(2), Q2=np.eye(2), R=np.eye(2), reference=np.zeros((5, 2))
        )


@pytest.mark.parametrize(
    ("reference", "error", "message"),
    [
        (
            np.zeros((10, 3)),
            DimensionError,
            "reference must be (N + 1, r) with r = 2 tracked outputs; got (10, 3)",
        ),
        (
            np.zeros((10, 1)),
            DimensionError,
            "reference must be (N + 1, r) with r = 2 tracked outputs; got (10, 1)",
        ),
        (
            np.zeros(10),
            DimensionError,
            "reference must be a 2-D matrix (N + 1, r) with r = 2 tracked outputs",
        ),
        (
            np.zeros((1, 2)),
            DimensionError,
            "reference must hold at least 2 samples (N + 1 with N >= 1); got 1",
        ),
        (
            np.zeros((0, 2)),
            DimensionError,
            "reference must hold at least 2 samples (N + 1 with N >= 1); got 0",
        ),
        (
            _with_entry(np.zeros((5, 2)), (3, 0), np.nan),
            InvalidValueError,
            "reference must have only finite entries; entry (3, 0)",
        ),
    ],
)
def test_finite_horizon_tracker_with_bad_reference_raises(
    model: LinearSystem, reference: np.ndarray, error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=re.escape(message)):
        finite_horizon_lq_tracker(model, **_weights(), reference=reference)


def test_finite_horizon_tracker_with_bad_weights_raises(model: LinearSystem) -> None:
    with pytest.raises(
        DimensionError, match=re.escape("Q2 must be (r, r) = (2, 2) for 2 tracked outputs")
    ):
        finite_horizon_lq_tracker(model, **_weights(Q2=np.eye(8)), reference=np.zeros((5, 2)))


@pytest.fixture(scope="module")
def preview(model: LinearSystem) -> FiniteHorizonTracker:
    return finite_horizon_lq_tracker(model, **_weights(), reference=np.zeros((11, 2)))


@pytest.mark.parametrize("k", [-1, 10, 11, 100])
def test_finite_horizon_control_with_k_out_of_range_raises(
    preview: FiniteHorizonTracker, k: int
) -> None:
    assert preview.horizon == 10
    with pytest.raises(InvalidValueError, match=f"^k must be in 0..9; got {k}$"):
        preview.control(k, np.zeros(8))


# --- LQTracker and the state reconstruction -------------------------------------------------


@pytest.mark.parametrize("reference", [[0.1], [0.1, 0.0, 0.0], np.zeros((4, 3))])
def test_steady_state_with_wrong_reference_length_raises(
    tracker: LQTracker, reference: Any
) -> None:
    shape = np.shape(reference)
    with pytest.raises(
        DimensionError, match=re.escape(f"reference must have r = 2 entries; got shape {shape}")
    ):
        tracker.steady_state(reference)


@pytest.mark.parametrize("measured", [(0, 0, 1), (0, 1, 8), (-1, 0, 1)])
def test_state_reconstruction_with_bad_measured_indices_raises(
    model: LinearSystem, measured: tuple[int, ...]
) -> None:
    message = f"measured must list distinct state indices in 0..7; got {measured}"
    with pytest.raises(DimensionError, match=re.escape(message)):
        StateReconstruction(model.A, model.B, measured)


def test_controller_with_duplicate_measured_indices_raises(
    tracker: LQTracker, preview: FiniteHorizonTracker
) -> None:
    with pytest.raises(
        DimensionError,
        match=re.escape("measured must list distinct state indices in 0..7; got (2, 2)"),
    ):
        tracker.controller(measured=(2, 2))
    with pytest.raises(
        DimensionError,
        match=re.escape("measured must list distinct state indices in 0..7; got (0, 0)"),
    ):
        preview.controller(measured=(0, 0))


def test_state_reconstruction_with_wrong_measurement_size_raises(model: LinearSystem) -> None:
    reconstruction = StateReconstruction(model.A, model.B, (0, 1, 2))
    with pytest.raises(
        DimensionError,
        match=re.escape("measurement must have 3 entries (the measured states); got shape (8,)"),
    ):
        reconstruction.full_state(np.zeros(8), np.zeros(5))
