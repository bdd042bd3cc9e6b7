"""Error paths of uavtrack.sim: simulate, Scenario, roll_doublet, PlantBatch.stack."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from uavtrack.design import LQTrackerController, PolePlacement, design_lq_tracker
from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.experiments.config import NOMINAL_PRESTABILIZING_POLES
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import design_model, truth_plant
from uavtrack.sim import PlantBatch, Scenario, roll_doublet, simulate


@pytest.fixture(scope="module")
def plant() -> SampledPlant:
    return truth_plant("thesis")  # 7 states, 2 inputs, 2 disturbances, dt = 0.04


@pytest.fixture(scope="module")
def controller(plant: SampledPlant) -> LQTrackerController:
    design = design_lq_tracker(
        design_model(),
        Q1=np.eye(8),
        Q2=np.eye(2),
        R=np.eye(2),
        prestabilize=PolePlacement(NOMINAL_PRESTABILIZING_POLES),
    )
    return design.controller(measured=(0, 1, 2), input_limits=plant.input_limits)


def _scenario(dt: float = 0.04, steps: int = 10, r: int = 2, q: int = 2) -> Scenario:
    names = ("phi", "r_bar", "extra")[:r]
    return Scenario(dt, np.zeros((steps, r)), np.zeros((steps, q)), names, "test")


# --- simulate -------------------------------------------------------------------------------


def test_simulate_runs_with_valid_inputs(
    plant: SampledPlant, controller: LQTrackerController
) -> None:
    # the counterpart of the error tests below: the same objects are valid together
    result = simulate(plant, controller, _scenario())
    assert result.ok


@pytest.mark.parametrize("dt", [0.02, 0.05, 0.040001])
def test_simulate_with_other_dt_raises(
    plant: SampledPlant, controller: LQTrackerController, dt: float
) -> None:
    with pytest.raises(
        InvalidValueError, match=re.escape(f"scenario.dt = {dt} differs from the plant's dt = 0.04")
    ):
        simulate(plant, controller, _scenario(dt=dt))


def test_simulate_batch_with_other_dt_raises(
    plant: SampledPlant, controller: LQTrackerController
) -> None:
    batch = PlantBatch.stack([plant, plant])
    with pytest.raises(
        InvalidValueError, match=re.escape("scenario.dt = 0.02 differs from the plant's dt = 0.04")
    ):
        simulate(batch, controller, _scenario(dt=0.02))


@pytest.mark.parametrize("q", [0, 1, 3])
def test_simulate_with_wrong_disturbance_columns_raises(
    plant: SampledPlant, controller: LQTrackerController, q: int
) -> None:
    message = f"scenario.disturbance has {q} columns but the plant has q = 2 disturbance inputs"
    with pytest.raises(DimensionError, match=re.escape(message)):
        simulate(plant, controller, _scenario(q=q))


@pytest.mark.parametrize("x0", [np.zeros(2), np.zeros(8), np.zeros((1, 7)), 0.0])
def test_simulate_with_wrong_x0_length_raises(
    plant: SampledPlant, controller: LQTrackerController, x0: Any
) -> None:
    shape = np.atleast_1d(x0).shape
    with pytest.raises(
        DimensionError, match=re.escape(f"x0 must be (7,) (n,) = (7,); got shape {shape}")
    ):
        simulate(plant, controller, _scenario(), x0=x0)


def test_simulate_with_non_finite_x0_raises(
    plant: SampledPlant, controller: LQTrackerController
) -> None:
    x0 = np.zeros(7)
    x0[4] = np.nan
    with pytest.raises(
        InvalidValueError, match=re.escape("x0 must have only finite entries; entry (4,) is nan")
    ):
        simulate(plant, controller, _scenario(), x0=x0)


# --- Scenario and roll_doublet --------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        (
            {"reference": np.zeros((10, 3))},
            DimensionError,
            "reference must be (T, r) with r = 2 references; got (10, 3)",
        ),
        (
            {"reference": np.zeros(10)},
            DimensionError,
            "reference must be a 2-D matrix (T, r) with r = 2 references",
        ),
        (
            {"disturbance": np.zeros((9, 2))},
            DimensionError,
            "disturbance must be (T, q) with T = 10 samples; got (9, 2)",
        ),
        (
            {"disturbance": np.zeros(10)},
            DimensionError,
            "disturbance must be a 2-D matrix (T, q) with T = 10 samples",
        ),
        (
            {"reference": np.zeros((1, 2)), "disturbance": np.zeros((1, 2))},
            DimensionError,
            "reference must hold at least 2 samples; got 1",
        ),
        (
            {"reference": np.full((10, 2), np.inf)},
            InvalidValueError,
            "reference must have only finite entries",
        ),
        (
            {"disturbance": np.full((10, 2), np.nan)},
            InvalidValueError,
            "disturbance must have only finite entries",
        ),
        ({"dt": 0.0}, InvalidValueError, "dt must be a finite positive number; got 0.0"),
        ({"dt": -0.04}, InvalidValueError, "dt must be a finite positive number; got -0.04"),
    ],
)
def test_scenario_with_bad_arrays_raises(
    kwargs: dict[str, Any], error: type[Exception], message: str
) -> None:
    arguments: dict[str, Any] = {
        "dt": 0.04,
        "reference": np.zeros((10, 2)),
        "disturbance": np.zeros((10, 2)),
        "reference_names": ("phi", "r_bar"),
        "name": "test",
    }
    arguments.update(kwargs)
    with pytest.raises(error, match=re.escape(message)):
        Scenario(**arguments)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, "dt must be a finite positive number; got 0.0"),
        ({"dt": -0.04}, "dt must be a finite positive number; got -0.04"),
        ({"dt": np.nan}, "dt must be a finite positive number; got nan"),
        ({"duration": 0.0}, "duration must be a finite positive number; got 0.0"),
        ({"duration": -5.0}, "duration must be a finite positive number; got -5.0"),
    ],
)
def test_roll_doublet_with_bad_timing_raises(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(InvalidValueError, match=re.escape(message)):
        roll_doublet(**kwargs)


def test_roll_doublet_shorter_than_two_samples_raises() -> None:
    with pytest.raises(
        DimensionError, match=re.escape("reference must hold at least 2 samples; got 1")
    ):
        roll_doublet(dt=0.04, duration=0.04)


# --- PlantBatch.stack -----------------------------------------------------------------------


def test_stack_of_nothing_raises() -> None:
    with pytest.raises(InvalidValueError, match=r"^plants must hold at least one SampledPlant$"):
        PlantBatch.stack([])


def test_stack_with_mismatched_shapes_raises(plant: SampledPlant) -> None:
    with pytest.raises(
        DimensionError, match=re.escape("plants[2] has other matrix shapes than plants[0]")
    ):
        PlantBatch.stack([plant, plant, truth_plant("sideslip")])


@pytest.mark.parametrize(
    "other",
    [
        {"delay_steps": 3},
        {"dt": 0.02},
    ],
)
def test_stack_with_differing_delay_or_dt_raises(
    plant: SampledPlant, other: dict[str, Any]
) -> None:
    message = "plants[1] differs from plants[0] in dt, input_delay or input_limits"
    with pytest.raises(InvalidValueError, match=re.escape(message)):
        PlantBatch.stack([plant, truth_plant("thesis", **other)])


def test_stack_with_differing_limits_raises(plant: SampledPlant) -> None:
    tighter = SampledPlant(plant.system, plant.input_delay, plant.input_limits / 2.0, "tight")
    with pytest.raises(InvalidValueError, match=re.escape("plants[1] differs from plants[0]")):
        PlantBatch.stack([plant, tighter])
