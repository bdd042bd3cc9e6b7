"""Error paths of uavtrack.models: LinearSystem, its combinators, SampledPlant, truth_plant."""

from __future__ import annotations

import re
from dataclasses import asdict
from typing import Any

import control
import numpy as np
import pytest

from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.models import (
    LinearSystem,
    append_output_filter,
    first_order_washout,
    pade_delay,
    second_order_lag,
    series,
)
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import NOMINAL, LateralParameters, truth_plant


def _valid_kwargs() -> dict[str, Any]:
    """A valid 2-state, 1-input, 2-output, 1-disturbance continuous system."""
    return {
        "A": np.array([[0.0, 1.0], [-2.0, -3.0]]),
        "B": np.array([[0.0], [1.0]]),
        "C": np.eye(2),
        "D": np.zeros((2, 1)),
        "G": np.array([[1.0], [0.0]]),
    }


def _system(**overrides: Any) -> LinearSystem:
    kwargs = _valid_kwargs()
    kwargs.update(overrides)
    return LinearSystem(**kwargs)


# --- LinearSystem construction --------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"A": np.ones((2, 3))}, "A must be square (n, n); got (2, 3)"),
        ({"A": np.ones(2)}, "A must be a 2-D matrix (n, n); got 1-D array of shape (2,)"),
        ({"A": np.ones((2, 2, 2))}, "A must be a 2-D matrix (n, n); got 3-D array"),
        ({"B": np.ones((3, 1))}, "B must be (n, m) with n = 2 states; got (3, 1)"),
        ({"B": np.ones(2)}, "B must be a 2-D matrix (n, m) with n = 2 states; got 1-D"),
        ({"C": np.ones((2, 3))}, "C must be (p, n) with n = 2 states; got (2, 3)"),
        ({"D": np.zeros((2, 2))}, "D must be (p, m) = (2, 1); got (2, 2)"),
        ({"D": np.zeros((1, 1))}, "D must be (p, m) = (2, 1); got (1, 1)"),
        ({"G": np.ones((3, 1))}, "G must be (n, q) with n = 2 states; got (3, 1)"),
        ({"state_names": ("a",)}, "state_names must hold 2 names; got 1"),
        ({"state_names": ("a", "b", "c")}, "state_names must hold 2 names; got 3"),
        ({"input_names": ("u", "v")}, "input_names must hold 1 names; got 2"),
        ({"output_names": ("y",)}, "output_names must hold 2 names; got 1"),
        ({"disturbance_names": ()}, "disturbance_names must hold 1 names; got 0"),
    ],
)
def test_linear_system_wrong_shapes_raise_dimension_error(
    overrides: dict[str, Any], message: str
) -> None:
    with pytest.raises(DimensionError, match=re.escape(message)):
        _system(**overrides)


@pytest.mark.parametrize("matrix", ["A", "B", "C", "D", "G"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_linear_system_non_finite_entry_raises_invalid_value_error(matrix: str, bad: float) -> None:
    value = np.array(_valid_kwargs()[matrix], dtype=float)
    value[-1, 0] = bad
    with pytest.raises(
        InvalidValueError, match=rf"^{matrix} must have only finite entries; entry \(1, 0\)"
    ):
        _system(**{matrix: value})


@pytest.mark.parametrize("matrix", ["A", "B", "C"])
def test_linear_system_non_numeric_matrix_raises_invalid_value_error(matrix: str) -> None:
    with pytest.raises(InvalidValueError, match=rf"^{matrix} must be a numeric array"):
        _system(**{matrix: [[1.0, "x"], [0.0, 1.0]]})


@pytest.mark.parametrize(
    ("dt", "message"),
    [
        (0.0, "dt must be a finite positive number; got 0.0"),
        (-0.04, "dt must be a finite positive number; got -0.04"),
        (np.nan, "dt must be a finite positive number; got nan"),
        (np.inf, "dt must be a finite positive number; got inf"),
        ("fast", "dt must be a positive number; got 'fast'"),
    ],
)
def test_linear_system_bad_dt_raises_invalid_value_error(dt: Any, message: str) -> None:
    with pytest.raises(InvalidValueError, match=re.escape(message)):
        _system(dt=dt)


# --- LinearSystem methods -------------------------------------------------------------------


def test_discretize_a_discrete_system_raises() -> None:
    with pytest.raises(InvalidValueError, match=re.escape("already discrete (dt = 0.1)")):
        _system(dt=0.1).discretize(0.1)


@pytest.mark.parametrize("dt", [0.0, -1.0, np.nan])
def test_discretize_with_bad_dt_raises(dt: float) -> None:
    with pytest.raises(InvalidValueError, match=r"^dt must be a finite positive number"):
        _system().discretize(dt)


@pytest.mark.parametrize(
    "order",
    [("x0",), ("x0", "x0"), ("x0", "x2"), ("x1", "x0", "x2")],
)
def test_reorder_states_with_non_permutation_raises(order: tuple[str, ...]) -> None:
    with pytest.raises(
        InvalidValueError, match=r"^order must be a permutation of the state names \('x0', 'x1'\)"
    ):
        _system().reorder_states(order)


def test_select_outputs_with_unknown_name_raises() -> None:
    with pytest.raises(
        InvalidValueError, match=re.escape("names: unknown signal 'phi'; known: ('y0', 'y1')")
    ):
        _system().select_outputs(["y0", "phi"])


def test_state_index_with_unknown_name_raises() -> None:
    with pytest.raises(InvalidValueError, match=re.escape("name: unknown signal 'zz'")):
        _system().state_index("zz")


def test_with_outputs_of_wrong_width_raises() -> None:
    with pytest.raises(
        DimensionError, match=re.escape("C must be (p, n) with n = 2 states; got (1, 3)")
    ):
        _system().with_outputs(np.ones((1, 3)))


# --- combinators ----------------------------------------------------------------------------


def test_series_with_mismatched_sizes_raises_dimension_error() -> None:
    first = _system()  # 2 outputs
    second = LinearSystem(A=[[-1.0]], B=[[1.0, 1.0, 1.0]], C=[[1.0]])  # 3 inputs
    with pytest.raises(DimensionError, match="series: first has 2 outputs but second has 3 inputs"):
        series(first, second)


def test_series_with_different_dt_raises_invalid_value_error() -> None:
    first = _system(dt=0.1)
    second = LinearSystem(A=[[0.5]], B=[[1.0, 1.0]], C=[[1.0]], dt=0.2)
    with pytest.raises(
        InvalidValueError,
        match=re.escape("systems must share a time base; got dt = 0.1 and dt = 0.2"),
    ):
        series(first, second)


def test_series_discrete_with_continuous_raises_invalid_value_error() -> None:
    second = LinearSystem(A=[[-1.0]], B=[[1.0, 1.0]], C=[[1.0]])
    with pytest.raises(InvalidValueError, match=re.escape("dt = 0.1 and dt = None")):
        series(_system(dt=0.1), second)


def test_append_output_filter_errors() -> None:
    washout = first_order_washout(15.0, "y0", "y0_bar")
    with pytest.raises(
        DimensionError, match=r"^outputs must name 1 outputs \(the filter's inputs\); got 2"
    ):
        append_output_filter(_system(), washout, ["y0", "y1"])
    with pytest.raises(InvalidValueError, match=re.escape("outputs: unknown signal 'r'")):
        append_output_filter(_system(), washout, ["r"])
    with pytest.raises(InvalidValueError, match="systems must share a time base"):
        append_output_filter(_system(dt=0.1), washout, ["y0"])


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: pade_delay(0.0, ["a"]), "delay must be a finite positive number; got 0.0"),
        (lambda: pade_delay(np.nan, ["a"]), "delay must be a finite positive number; got nan"),
        (
            lambda: second_order_lag(-1.0, 0.7, ["a"]),
            "natural_frequency must be a finite positive number",
        ),
        (lambda: second_order_lag(25.0, 0.0, ["a"]), "damping must be a finite positive number"),
        (
            lambda: first_order_washout(-15.0, "r", "r_bar"),
            "corner must be a finite positive number",
        ),
    ],
)
def test_building_blocks_reject_non_positive_parameters(build: Any, message: str) -> None:
    with pytest.raises(InvalidValueError, match=re.escape(message)):
        build()


# --- python-control interop -----------------------------------------------------------------


@pytest.mark.parametrize("count", [4, 7])
def test_from_control_with_bad_disturbance_inputs_raises(count: int) -> None:
    ss = control.ss(0.5 * np.eye(2), np.ones((2, 3)), np.eye(2), np.zeros((2, 3)), 0.1)
    with pytest.raises(
        DimensionError, match=f"^disturbance_inputs must be between 0 and 3 inputs; got {count}$"
    ):
        LinearSystem.from_control(ss, disturbance_inputs=count)


def test_from_control_with_unspecified_sample_time_raises() -> None:
    ss = control.ss(0.5 * np.eye(2), np.ones((2, 1)), np.eye(2), np.zeros((2, 1)), True)
    with pytest.raises(InvalidValueError, match=re.escape("unspecified sample time (dt=True)")):
        LinearSystem.from_control(ss)


# --- SampledPlant and the Ultrastick models -------------------------------------------------


def _discrete(**overrides: Any) -> LinearSystem:
    kwargs = {"A": 0.5 * np.eye(2), "B": np.eye(2), "C": np.eye(2), "dt": 0.04}
    kwargs.update(overrides)
    return LinearSystem(**kwargs)


def test_sampled_plant_rejects_a_continuous_system() -> None:
    continuous = LinearSystem(A=-np.eye(2), B=np.eye(2), C=np.eye(2))
    with pytest.raises(InvalidValueError, match=re.escape("system must be discrete (dt set)")):
        SampledPlant(continuous, 0, [1.0, 1.0], "p")


def test_sampled_plant_rejects_non_zero_d() -> None:
    with pytest.raises(InvalidValueError, match=r"^system.D must be zero"):
        SampledPlant(_discrete(D=np.eye(2)), 0, [1.0, 1.0], "p")


@pytest.mark.parametrize("delay", [-1, 1.5, -0.5])
def test_sampled_plant_rejects_bad_input_delay(delay: float) -> None:
    with pytest.raises(
        InvalidValueError,
        match=f"^input_delay must be a whole number >= 0; got {delay!r}$",
    ):
        SampledPlant(_discrete(), delay, [1.0, 1.0], "p")


@pytest.mark.parametrize(
    ("limits", "shape"),
    [([1.0], "(1,)"), ([1.0, 1.0, 1.0], "(3,)"), ([[1.0, 1.0]], "(1, 2)")],
)
def test_sampled_plant_rejects_wrong_number_of_limits(limits: list[Any], shape: str) -> None:
    with pytest.raises(
        DimensionError,
        match=re.escape(f"input_limits must be (2,) (one limit per input); got shape {shape}"),
    ):
        SampledPlant(_discrete(), 0, limits, "p")


@pytest.mark.parametrize("limits", [[1.0, 0.0], [-1.0, 1.0]])
def test_sampled_plant_rejects_non_positive_limits(limits: list[float]) -> None:
    with pytest.raises(InvalidValueError, match=r"^input_limits must be positive"):
        SampledPlant(_discrete(), 0, limits, "p")


def test_sampled_plant_rejects_non_finite_limits() -> None:
    with pytest.raises(InvalidValueError, match=r"^input_limits must have only finite entries"):
        SampledPlant(_discrete(), 0, [1.0, np.inf], "p")


def test_truth_plant_with_unknown_kind_raises() -> None:
    with pytest.raises(
        InvalidValueError,
        match=re.escape("kind must be one of ('design', 'thesis', 'sideslip'); got 'jsbsim'"),
    ):
        truth_plant("jsbsim")


def test_truth_plant_with_bad_actuator_parameters_raises() -> None:
    with pytest.raises(InvalidValueError, match=r"^damping must be a finite positive number"):
        truth_plant("thesis", damping=0.0)
    with pytest.raises(
        InvalidValueError, match=r"^input_delay must be a whole number >= 0"
    ):
        truth_plant("thesis", delay_steps=-2)


def test_lateral_parameters_reject_non_finite_and_unknown_derivatives() -> None:
    values = asdict(NOMINAL)
    values["Nr"] = np.nan
    with pytest.raises(InvalidValueError, match=r"^Nr must be finite; got nan"):
        LateralParameters(**values)
    with pytest.raises(InvalidValueError, match=r"^unknown derivative 'Cl_beta'"):
        NOMINAL.scaled(Cl_beta=1.2)
