"""The probed linear form of the saturating controllers (docs/theory/robustness-campaign.md:
closed-loop assembly, batched engine, determinism)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.evaluate import CampaignSetup, evaluate_corners
from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS, MM_PARAMETERS
from uavtrack.experiments.config import CONFIGS
from uavtrack.sim.linear.scenario import roll_doublet
from uavtrack.sim.robust.corner_plants import corner_plants
from uavtrack.sim.robust.engine import closed_loop_matrices, simulate_corners
from uavtrack.sim.robust.linear_form import closed_loop_from_form, linear_form

CONTROLLERS = ("lq-tracker", "minimax")


@cache
def _controller(name: str):
    return CONFIGS[name]().controller()


@pytest.mark.parametrize("name", CONTROLLERS)
def test_linear_form_reproduces_the_controller_when_saturating(name: str) -> None:
    controller = _controller(name)
    form = linear_form(controller, n_measured=3)
    assert form is not None
    rng = np.random.default_rng(11)
    memory = rng.normal(scale=2.0, size=(64, form.A.shape[0]))
    y = rng.normal(size=(64, 3))
    for _ in range(3):
        ref_now, ref_next = rng.normal(size=2), rng.normal(size=2)
        u_c, m_c = controller.step(memory, y, ref_now, ref_next)
        u_f, m_f = form.step(memory, y, ref_now, ref_next)
        assert np.mean(np.abs(u_c) >= controller.input_limits * (1 - 1e-12)) > 0.5  # most probes saturate
        np.testing.assert_allclose(u_f, u_c, atol=1e-12)
        np.testing.assert_allclose(m_f, m_c, atol=1e-12)
        memory = m_c


def test_a_controller_without_limits_has_no_form() -> None:
    tracker = CONFIGS["lq-tracker"]().design()
    assert linear_form(tracker.controller(measured=(0, 1, 2)), n_measured=3) is None


@pytest.mark.parametrize(("name", "parameters"), [("lq-tracker", LQ_PARAMETERS), ("minimax", MM_PARAMETERS)])
def test_closed_loop_from_the_form_equals_the_probed_loop(name: str, parameters) -> None:
    values = corner_values(parameters, 35.0, np.arange(0, 32768 if name == "minimax" else 4096, 997))
    plants = corner_plants({p.name: values[:, j] for j, p in enumerate(parameters)})
    form = linear_form(_controller(name), n_measured=3)
    A_probe, B_probe = closed_loop_matrices(plants, _controller(name))
    A_form, B_form = closed_loop_from_form(plants.A, plants.B, plants.C, form)
    np.testing.assert_allclose(A_form, A_probe, atol=1e-10)
    np.testing.assert_allclose(B_form, B_probe, atol=1e-10)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_engine_with_the_form_equals_the_engine_with_the_controller(name: str) -> None:
    parameters = MM_PARAMETERS if name == "minimax" else LQ_PARAMETERS
    values = corner_values(parameters, 35.0, np.arange(24))
    plants = corner_plants({p.name: values[:, j] for j, p in enumerate(parameters)})
    scenario = roll_doublet(duration=20.0, disturbances=name == "minimax")
    direct = simulate_corners(plants, _controller(name), scenario)
    formed = simulate_corners(plants, _controller(name), scenario, form=linear_form(_controller(name), 3))
    np.testing.assert_allclose(formed.norms, direct.norms, rtol=1e-11)
    np.testing.assert_array_equal(formed.saturated, direct.saturated)
    np.testing.assert_allclose(formed.settling, direct.settling, atol=1e-9)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_chunk_results_are_bitwise_independent_of_the_chunk_size(name: str) -> None:
    """Determinism: with the linear form every product is per corner (einsum), so chunks of 1, 7 or 40 agree."""
    parameters = MM_PARAMETERS if name == "minimax" else LQ_PARAMETERS
    controller = _controller(name)
    setup = CampaignSetup(parameters=parameters, controller=controller,
                          scenario=roll_doublet(duration=10.0, disturbances=name == "minimax"), noise=None, saw=None,
                          form=linear_form(controller, 3))
    whole = evaluate_corners(setup, 35.0, 0, 40)
    for size in (1, 7):
        parts = [evaluate_corners(setup, 35.0, start, min(start + size, 40)) for start in range(0, 40, size)]
        for key in ("valid", "stable", "rho", "settling", "norms", "gain", "saturated", "diverged"):
            np.testing.assert_array_equal(np.concatenate([p[key] for p in parts]), whole[key], err_msg=key)
