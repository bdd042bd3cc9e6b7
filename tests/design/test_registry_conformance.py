"""Every registered controller through the same checks (src/uavtrack/experiments/registry.py).

The design result offers the protocol (:class:`uavtrack.design.result.DesignResult`); the controller's step
is pure, broadcasts over a batch exactly as a loop over its rows, and keeps its declared memory shape; the
registry's flags agree with what the code does: the linear form exists (and equals the controller) exactly
for the controllers marked ``linear``, the piecewise form for the others, the robustness kernel accepts the
ones marked ``robust`` and only those, ``--variant disturbance`` exports the ones marked so.
"""

from __future__ import annotations

import json
import tomllib
import typing
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from uavtrack.design.controller import Controller
from uavtrack.design.json_values import eigenvalues_json
from uavtrack.design.result import DesignResult
from uavtrack.errors import InvalidValueError
from uavtrack.experiments.compare import COMPARED, default_configs
from uavtrack.experiments.config import config_class
from uavtrack.experiments.registry import (
    CONFIGS,
    REGISTRY,
    disturbance_exportable,
    entry,
    piecewise_ids,
    plot_groups,
    robust_ids,
)
from uavtrack.export.piecewise import piecewise_form
from uavtrack.sim.robust.linear_form import linear_form

IDS = tuple(REGISTRY)
N_MEASURED = 3
ROOT = Path(__file__).resolve().parents[2]


@cache
def _design(name: str) -> DesignResult:
    if REGISTRY[name].extra == "robust":
        pytest.importorskip("slycot")
    return REGISTRY[name].config().design()  # type: ignore[no-any-return]


@cache
def _controllers(name: str) -> tuple[Controller, Controller]:
    """The nominal controller and the variant of the disturbance runs."""
    config = REGISTRY[name].config()
    return config.build(_design(name)), config.disturbance_controller()


def _inputs(rng: np.random.Generator, batch: tuple[int, ...], scale: float = 1.0
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measurement and references (``scale`` times large enough to saturate now and then)."""
    return (rng.normal(scale=0.5 * scale, size=(*batch, N_MEASURED)), rng.normal(scale=0.3 * scale, size=(*batch, 2)),
            rng.normal(scale=0.3 * scale, size=(*batch, 2)))


def _memory(controller: Controller, rng: np.random.Generator, batch: tuple[int, ...]) -> np.ndarray:
    """A memory of the declared shape, reached by a few steps from the initial one (a reachable state)."""
    memory = controller.initial_memory(batch)
    for _ in range(5):
        _, memory = controller.step(memory, *_inputs(rng, batch))
    return memory


VARIANTS = ("nominal", "disturbance")


def _controller(name: str, variant: str) -> Controller:
    nominal, disturbed = _controllers(name)
    return nominal if variant == "nominal" else disturbed


@pytest.mark.parametrize("name", IDS)
def test_design_result_offers_the_protocol(name: str) -> None:
    design = _design(name)
    assert isinstance(design, DesignResult)
    gains = design.gains()
    assert gains and all(isinstance(key, str) for key in gains)
    assert all(np.all(np.isfinite(np.asarray(value, dtype=float))) for value in gains.values())
    data = design.to_json()
    assert json.loads(json.dumps(data)) == data
    assert data["closed_loop_eigenvalues"] == eigenvalues_json(design.closed_loop_eigenvalues)
    eigenvalues = np.asarray(design.closed_loop_eigenvalues)
    assert np.all(np.abs(eigenvalues) < 1.0)  # stable on the design model (empty for the PID)
    assert all(isinstance(value, float) and 0.0 <= value < 1e-8 for value in design.residuals.values())
    # one signature: an estimator is refused where none runs, and the minimax tracker needs one
    refused = {"name": name} if name == "minimax" else {"name": name, "estimator": object()}
    with pytest.raises(InvalidValueError, match="estimator"):
        design.controller(**refused)


@pytest.mark.parametrize("name", IDS)
def test_registry_entry_is_consistent(name: str) -> None:
    item = entry(name)
    assert item.config.controller_id == name and config_class(name) is item.config is CONFIGS[name]
    assert _controllers(name)[0].name == name
    assert item.in_every_group or any(name in members for _, members in plot_groups())
    if item.extra is not None:
        extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
        assert item.extra in extras


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", IDS)
def test_step_is_pure(name: str, variant: str) -> None:
    controller = _controller(name, variant)
    rng = np.random.default_rng(3)
    memory = _memory(controller, rng, (4,))
    kept = memory.copy()
    inputs = _inputs(rng, (4,))
    u1, m1 = controller.step(memory, *inputs)
    u2, m2 = controller.step(memory, *inputs)
    np.testing.assert_array_equal(memory, kept)
    np.testing.assert_array_equal(u1, u2)
    np.testing.assert_array_equal(m1, m2)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", IDS)
def test_batch_equals_loop_and_memory_shape(name: str, variant: str) -> None:
    controller = _controller(name, variant)
    rng = np.random.default_rng(5)
    width = controller.initial_memory(()).shape[-1]
    assert controller.initial_memory(()).shape == (width,)
    assert controller.initial_memory((2, 3)).shape == (2, 3, width)
    assert 0 <= controller.state_dim <= width
    memory = _memory(controller, rng, (6,))
    for _ in range(4):
        inputs = _inputs(rng, (6,))
        u, memory_next = controller.step(memory, *inputs)
        assert u.shape == (6, 2) and memory_next.shape == (6, width)
        for row in range(6):
            u_row, m_row = controller.step(memory[row], *(value[row] for value in inputs))
            assert u_row.shape == (2,) and m_row.shape == (width,)
            np.testing.assert_allclose(u_row, u[row], rtol=0, atol=1e-12)
            np.testing.assert_allclose(m_row, memory_next[row], rtol=0, atol=1e-12)
        memory = memory_next


@pytest.mark.parametrize("name", IDS)
def test_export_form_is_the_registered_one(name: str) -> None:
    controller = _controller(name, "nominal")
    form = linear_form(controller, n_measured=N_MEASURED)
    width = controller.initial_memory(()).shape[-1]
    if not REGISTRY[name].has_linear_form:  # conditional-integration anti-windup: piecewise only
        assert form is None and piecewise_form(controller) is not None
        return
    assert form is not None and form.A.shape == (width, width)
    rng = np.random.default_rng(7)
    memory = _memory(controller, rng, (32,))
    saturated = 0
    for _ in range(20):
        y, ref_now, ref_next = _inputs(rng, (32,), scale=4.0)
        inputs = (y, ref_now[0], ref_next[0])  # the form's references are shared by the batch
        u_c, m_c = controller.step(memory, *inputs)
        u_f, m_f = form.step(memory, *inputs)
        np.testing.assert_allclose(u_f, u_c, rtol=0, atol=1e-9)
        np.testing.assert_allclose(m_f, m_c, rtol=0, atol=1e-9)
        saturated += int(np.sum(np.abs(u_c) >= form.limits * (1 - 1e-12)))
        memory = m_c
    assert saturated > 0  # the probes reach the saturation: the form is checked where it bends


@pytest.mark.parametrize("name", IDS)
def test_disturbance_variant_flag(name: str) -> None:
    form = linear_form(_controller(name, "disturbance"), n_measured=N_MEASURED)
    assert (form is not None) == REGISTRY[name].disturbance_linear


@pytest.mark.parametrize("name", IDS)
def test_robustness_flag_matches_the_kernel(name: str) -> None:
    from uavtrack.experiments.robustness.campaign import CONTROLLER_PARAMETERS, RobustnessConfig

    robust = REGISTRY[name].robust
    assert (name in CONTROLLER_PARAMETERS) == robust
    if robust:
        assert RobustnessConfig(controller=name).controller == name
        assert linear_form(_controller(name, "nominal"), n_measured=N_MEASURED) is not None
    else:
        with pytest.raises(ValueError, match="controller"):
            RobustnessConfig(controller=name)


def test_the_commands_read_the_registry() -> None:
    from uavtrack import cli
    from uavtrack.experiments.export.job import DISTURBANCE_EXPORTABLE, PIECEWISE
    from uavtrack.experiments.robustness.campaign import RobustnessConfig

    assert [choice.value for choice in cli.ControllerChoice] == list(IDS)
    assert [choice.value for choice in cli.RobustController] == list(robust_ids())
    literal = typing.get_args(RobustnessConfig.model_fields["controller"].annotation)
    assert set(literal) == set(robust_ids())
    assert IDS == COMPARED == tuple(default_configs())
    assert frozenset(piecewise_ids()) == PIECEWISE and disturbance_exportable() == DISTURBANCE_EXPORTABLE
    assert len({item.label for item in REGISTRY.values()}) == len(IDS)
    assert len({item.short for item in REGISTRY.values()}) == len(IDS)
