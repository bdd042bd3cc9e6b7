"""Bad inputs that reach Python's own conversions must still raise the documented uavtrack errors."""

from __future__ import annotations

import control
import numpy as np
import pytest

from uavtrack.design import PolePlacement, PrestabilizeLQR, design_lq_tracker, finite_horizon_lqr
from uavtrack.errors import DimensionError, InvalidValueError, RiccatiError
from uavtrack.experiments.config import load_lq_tracker_config
from uavtrack.linalg import solve_dare
from uavtrack.models import LinearSystem, block_diagonal
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import NOMINAL, LateralParameters


@pytest.mark.parametrize("horizon", [float("nan"), float("inf"), None, 2.5, 0])
def test_horizon_must_be_a_whole_number(model, horizon):
    with pytest.raises(InvalidValueError, match="horizon must be a whole number"):
        finite_horizon_lqr(model, Q=np.eye(8), R=np.eye(2), horizon=horizon)


@pytest.mark.parametrize("delay", [float("nan"), None, -1, 1.5])
def test_input_delay_must_be_a_whole_number(delay):
    system = LinearSystem(A=[[0.5]], B=[[1.0]], C=[[1.0]], dt=0.1)
    with pytest.raises(InvalidValueError, match="input_delay must be a whole number"):
        SampledPlant(system, delay, [1.0], "x")


def test_scalar_reference_of_a_two_output_tracker(tracker):
    with pytest.raises(DimensionError, match="reference must have r = 2"):
        tracker.steady_state(5.0)


@pytest.mark.parametrize("count", [1.5, "1", -1])
def test_from_control_disturbance_inputs(count):
    system = control.ss([[0.5]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]], 0.1)
    with pytest.raises(InvalidValueError, match="disturbance_inputs must be a whole number"):
        LinearSystem.from_control(system, disturbance_inputs=count)


def test_config_that_is_a_directory_or_not_utf8(tmp_path):
    with pytest.raises(InvalidValueError, match="cannot be read"):
        load_lq_tracker_config(tmp_path)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(InvalidValueError, match="cannot be read as UTF-8"):
        load_lq_tracker_config(binary)


def test_block_diagonal_of_nothing():
    with pytest.raises(InvalidValueError, match="at least one system"):
        block_diagonal()


def test_lateral_parameters_must_be_numbers():
    values = dict.fromkeys(("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr"), 1.0)
    with pytest.raises(InvalidValueError, match="Lp must be a number"):
        LateralParameters(**{**values, "Lp": "abc"})
    with pytest.raises(InvalidValueError, match="factor of Lp must be a number"):
        NOMINAL.scaled(Lp="abc")
    with pytest.raises(InvalidValueError, match="factor of Nr must be finite"):
        NOMINAL.scaled(Nr=float("inf"))


@pytest.mark.parametrize(("name", "A", "B", "Q", "R"), [
    ("A", np.eye(2)[:1], np.ones((2, 1)), np.eye(2), np.eye(1)),
    ("B", np.eye(2), np.ones((3, 1)), np.eye(2), np.eye(1)),
    ("Q", np.eye(2), np.ones((2, 1)), np.eye(3), np.eye(1)),
    ("R", np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(2)),
])
def test_solve_dare_checks_shapes(name, A, B, Q, R):
    with pytest.raises(DimensionError, match=f"^{name} must be"):
        solve_dare(A, B, Q, R)


def test_marginal_prestabilization_is_a_riccati_error(model):
    # Q = 0 leaves the roll integrator on the unit circle: the diagnosis says so.
    with pytest.raises(RiccatiError, match="pre-stabilizing LQR DARE") as caught:
        design_lq_tracker(model, Q1=np.eye(8), Q2=np.eye(2), R=np.eye(2),
                          prestabilize=PrestabilizeLQR(Q=np.zeros((8, 8)), R=np.eye(2)))
    assert not caught.value.report.solvable


def test_nan_poles(model):
    with pytest.raises(InvalidValueError, match="inside the unit circle"):
        design_lq_tracker(model, Q1=np.eye(8), Q2=np.eye(2), R=np.eye(2),
                          prestabilize=PolePlacement(poles=(float("nan"),) * 8))
