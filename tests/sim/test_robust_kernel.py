"""The fused compiled step kernel equals the NumPy engine (NumPy is the reference;
docs/theory/robustness-campaign.md)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.effects import common_noise, saw
from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS, MM_PARAMETERS
from uavtrack.errors import InvalidValueError
from uavtrack.experiments.config import CONFIGS
from uavtrack.sim.linear.scenario import roll_doublet
from uavtrack.sim.robust import kernel as robust_kernel
from uavtrack.sim.robust.corner_plants import corner_plants
from uavtrack.sim.robust.engine import simulate_corners
from uavtrack.sim.robust.linear_form import linear_form

pytestmark = pytest.mark.skipif(not robust_kernel.AVAILABLE, reason="the compiled kernel needs numba ([fast] extra)")


@cache
def _case(name: str, level: float, count: int):
    parameters = MM_PARAMETERS if name == "minimax" else LQ_PARAMETERS
    controller = CONFIGS[name]().controller()
    values = corner_values(parameters, level, np.arange(count) * 37)
    plants = corner_plants({p.name: values[:, j] for j, p in enumerate(parameters)})
    return controller, linear_form(controller, 3), plants, roll_doublet(disturbances=name == "minimax")


def _members(plants, index):
    from uavtrack.sim.linear.batch import PlantBatch

    return PlantBatch(A=plants.A[index], B=plants.B[index], G=plants.G[index], C=plants.C[index], dt=plants.dt,
                      input_delay=0, input_limits=plants.input_limits, name="members")


def _radii(plants, form):
    from uavtrack.sim.robust.engine import spectral_radii
    from uavtrack.sim.robust.linear_form import closed_loop_from_form

    return spectral_radii(closed_loop_from_form(plants.A, plants.B, plants.C, form)[0])[0]


@pytest.mark.parametrize("name", ["lq-tracker", "minimax"])
def test_compiled_kernel_equals_the_numpy_engine_on_stable_corners(name: str) -> None:
    """What the campaign simulates: the stable corners of a level, with noise, saw and saturation."""
    controller, form, all_plants, scenario = _case(name, 60.0, 64)
    plants = _members(all_plants, np.flatnonzero(_radii(all_plants, form) < 1 - 1e-9))
    noise, sawtooth = common_noise(3, scenario.steps), saw(np.arange(scenario.steps))
    numpy_run = simulate_corners(plants, controller, scenario, noise=noise, saw=sawtooth, form=form, compiled=False)
    fused = simulate_corners(plants, controller, scenario, noise=noise, saw=sawtooth, form=form, compiled=True)
    np.testing.assert_array_equal(fused.diverged, numpy_run.diverged)
    np.testing.assert_array_equal(fused.saturated, numpy_run.saturated)
    np.testing.assert_array_equal(fused.settling, numpy_run.settling)
    np.testing.assert_allclose(fused.norms, numpy_run.norms, rtol=1e-11)
    np.testing.assert_allclose(fused.envelope_min, numpy_run.envelope_min, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(fused.envelope_max, numpy_run.envelope_max, rtol=1e-11, atol=1e-12)


def test_compiled_kernel_flags_the_same_diverging_corners() -> None:
    controller, form, plants, scenario = _case("lq-tracker", 90.0, 64)
    rho = _radii(plants, form)
    numpy_run = simulate_corners(plants, controller, scenario, form=form, compiled=False)
    fused = simulate_corners(plants, controller, scenario, form=form, compiled=True)
    assert numpy_run.diverged.any() and not numpy_run.diverged[rho < 1.0].any()
    np.testing.assert_array_equal(fused.diverged, numpy_run.diverged)


def test_compiled_kernel_is_bitwise_independent_of_the_batch() -> None:
    controller, form, plants, scenario = _case("lq-tracker", 35.0, 12)
    whole = simulate_corners(plants, controller, scenario, form=form, compiled=True)
    for k in (0, 5, 11):
        from uavtrack.sim.linear.batch import PlantBatch

        one = PlantBatch(A=plants.A[k:k + 1], B=plants.B[k:k + 1], G=plants.G[k:k + 1], C=plants.C[k:k + 1],
                         dt=plants.dt, input_delay=0, input_limits=plants.input_limits, name="one")
        alone = simulate_corners(one, controller, scenario, form=form, compiled=True)
        np.testing.assert_array_equal(alone.norms[0], whole.norms[k])
        np.testing.assert_array_equal(alone.settling[0], whole.settling[k])


def test_compiled_refuses_runs_it_cannot_do() -> None:
    controller, form, plants, scenario = _case("lq-tracker", 35.0, 12)
    with pytest.raises(InvalidValueError, match="compiled=True"):
        simulate_corners(plants, controller, scenario, form=form, keep=np.array([0]), compiled=True)
    with pytest.raises(InvalidValueError, match="compiled=True"):
        simulate_corners(plants, controller, scenario, compiled=True)


def test_auto_uses_the_kernel_only_when_it_qualifies() -> None:
    controller, form, plants, scenario = _case("lq-tracker", 35.0, 12)
    auto = simulate_corners(plants, controller, scenario, form=form)
    fused = simulate_corners(plants, controller, scenario, form=form, compiled=True)
    np.testing.assert_array_equal(auto.norms, fused.norms)
    traced = simulate_corners(plants, controller, scenario, form=form, keep=np.array([2]))
    assert np.isfinite(traced.traces["phi"]).all()
