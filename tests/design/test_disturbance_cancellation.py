"""UDEB disturbance cancellation of the baselines (thesis eqs. 3.35-3.36; docs/theory/baseline-controllers.md)."""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.analysis.metrics import roll_doublet_metrics
from uavtrack.design.baselines.disturbance import DEFAULT_UDEB_POLES, UDEBCancellation, baseline_udeb, with_udeb
from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import INPUT_DELAY_STEPS, INPUT_LIMITS, MOD1, MOD3, lateral_model, truth_plant
from uavtrack.sim import simulate
from uavtrack.sim.linear.batch import PlantBatch
from uavtrack.sim.linear.scenario import roll_doublet

BASELINES = ("ff", "integral-ff", "simple-lq", "lq-servo", "pid")
STEADY_BOUND_DEG = 0.01
"""Roll error at 31 s (11 s after the 20 s disturbance step) for every wrapped baseline."""
END_BOUND_DEG = {"ff": 0.05, "integral-ff": 0.05, "simple-lq": 0.05, "lq-servo": 0.05, "pid": 0.12}
"""Roll error at the last sample (4.96 s after the 45 s step): the PID recovers slowest (0.103 deg measured)."""


@pytest.fixture(scope="module")
def bases():
    return {cid: CONFIGS[cid]().controller() for cid in BASELINES}


class _Scripted:
    """A base controller whose command is a known function of the sample count (kept in its memory)."""

    name = "scripted"
    state_dim = 0

    def initial_memory(self, batch_shape=()):
        return np.zeros((*batch_shape, 1))

    def step(self, memory, measurement, ref_now, ref_next):
        k = memory[..., 0]
        u = np.stack([0.01 * (k + 1), -0.001 * (k + 1) ** 2], axis=-1)
        return u, memory + 1.0


@pytest.mark.parametrize("plant_id", ["thesis", "design"])
@pytest.mark.parametrize("cid", BASELINES)
def test_wrapped_baselines_remove_the_disturbance_error(bases, cid, plant_id):
    scenario = roll_doublet(disturbances=True)
    plain = roll_doublet_metrics(simulate(truth_plant(plant_id), bases[cid], scenario))
    result = simulate(truth_plant(plant_id), with_udeb(bases[cid]), scenario)
    metrics = roll_doublet_metrics(result)
    assert result.status == "ok"
    assert not metrics.saturated
    assert abs(metrics.e_phi_31s_deg) < STEADY_BOUND_DEG
    assert abs(metrics.e_phi_end_deg) < END_BOUND_DEG[cid]
    if cid in ("ff", "simple-lq", "pid"):  # without an effective integrator they keep ~1 deg alone
        assert abs(plain.e_phi_end_deg) > 10 * abs(metrics.e_phi_end_deg)
    assert np.isfinite(metrics.Ts1_s) and np.isfinite(metrics.Ts2_s)


def test_without_the_udeb_the_proportional_baselines_keep_a_disturbance_error(bases):
    """The bound above has power: FF and Simple LQ alone are off by more than 1 deg."""
    for cid in ("ff", "simple-lq"):
        metrics = roll_doublet_metrics(simulate(truth_plant("thesis"), bases[cid], roll_doublet(disturbances=True)))
        assert abs(metrics.e_phi_31s_deg) > 1.0 and abs(metrics.e_phi_end_deg) > 1.0


def test_wrapped_pid_converges_after_the_last_disturbance_step(bases):
    """The PID's end error is a transient of its recovery, not a steady error: 15 s after the step it is gone."""
    result = simulate(truth_plant("thesis"), with_udeb(bases["pid"]), roll_doublet(duration=60.0, disturbances=True))
    e_phi_deg = np.rad2deg(result.output("phi") - result.ref[:, 0])
    assert abs(e_phi_deg[-1]) < 1e-3


def test_the_estimator_is_driven_by_the_command_that_reached_the_plant(bases):
    """Exact aircraft model with a 5-sample delay, no disturbance: the estimate stays zero (u = u_base) only
    when the buffer delays by exactly the plant's delay."""
    model = lateral_model().discretize(0.04)
    plant = SampledPlant(model, INPUT_DELAY_STEPS, INPUT_LIMITS, "aircraft")
    scenario = roll_doublet(duration=12.0)
    base = bases["ff"]
    reference = simulate(plant, base, scenario).u
    matched = simulate(plant, with_udeb(base, input_delay=INPUT_DELAY_STEPS), scenario).u
    np.testing.assert_allclose(matched, reference, atol=1e-12)
    for wrong in (INPUT_DELAY_STEPS - 1, INPUT_DELAY_STEPS + 1):
        shifted = simulate(plant, with_udeb(base, input_delay=wrong), scenario).u
        assert np.max(np.abs(shifted - reference)) > 1e-4


@pytest.mark.parametrize("delay", [0, 1, 5])
def test_command_buffer_holds_the_last_input_delay_commands(delay):
    controller = UDEBCancellation(_Scripted(), baseline_udeb(), delay)
    memory = controller.initial_memory()
    sent = []
    for _ in range(8):
        u, memory = controller.step(memory, np.zeros(3), np.zeros(2), np.zeros(2))
        sent.append(u)
        buffer = controller.command_buffer(memory)
        assert buffer.shape == (delay, 2)
        if delay:
            expected = np.array(([np.zeros(2)] * delay + sent)[-delay:])
            np.testing.assert_array_equal(buffer, expected)


def test_batched_steps_equal_single_steps(bases):
    rng = np.random.default_rng(20)
    for cid in BASELINES:
        controller = with_udeb(bases[cid])
        width = controller.initial_memory().shape[-1]
        memory = rng.normal(size=(4, width)) * 0.01
        y, ref_now, ref_next = (rng.normal(size=(4, k)) * 0.1 for k in (3, 2, 2))
        u, nxt = controller.step(memory, y, ref_now, ref_next)
        for i in range(4):
            u_i, nxt_i = controller.step(memory[i], y[i], ref_now[i], ref_next[i])
            np.testing.assert_allclose(u[i], u_i, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(nxt[i], nxt_i, rtol=1e-12, atol=1e-15)


def test_batched_simulation_equals_single_simulations(bases):
    plants = [truth_plant("thesis", params) for params in (MOD1, MOD3)]
    scenario = roll_doublet(duration=25.0, disturbances=True)
    controller = with_udeb(bases["integral-ff"])
    batched = simulate(PlantBatch.stack(plants), controller, scenario)
    for i, plant in enumerate(plants):
        np.testing.assert_allclose(batched.u[i], simulate(plant, controller, scenario).u, rtol=1e-10, atol=1e-14)


def test_state_dimension_counts_every_dynamic_state(bases):
    ff = with_udeb(bases["ff"])
    assert ff.state_dim == 5 + 5 + 2
    assert ff.state_description == ("5 model (delay, washout) + 5 UDEB (3 plant + 2 disturbance) + 2 low-pass "
                                    "(a 10-entry command buffer)")
    pid = with_udeb(bases["pid"])
    assert pid.state_dim == 2 + 5 + 2
    assert pid.state_description.startswith("1 roll-error integrator + 1 yaw washout + 5 UDEB")
    assert with_udeb(bases["ff"], input_delay=0).state_dim == 12
    assert ff.name == "ff+udeb"
    np.testing.assert_allclose(np.sort(ff.udeb.estimator_eigenvalues.real), np.sort(DEFAULT_UDEB_POLES), atol=1e-8)


def test_bad_inputs_raise_documented_errors(bases):
    base, udeb = bases["ff"], baseline_udeb()
    with pytest.raises(InvalidValueError, match=r"input_delay must be a whole number >= 0"):
        UDEBCancellation(base, udeb, -1)
    with pytest.raises(InvalidValueError, match=r"input_delay"):
        with_udeb(base, input_delay=2.5)
    with pytest.raises(InvalidValueError, match=r"lowpass_time_constant must be a finite positive number"):
        UDEBCancellation(base, udeb, 5, lowpass_time_constant=0.0)
    with pytest.raises(InvalidValueError, match=r"lowpass_time_constant"):
        with_udeb(base, lowpass_time_constant=-0.32)
    with pytest.raises(InvalidValueError, match=r"poles must hold n \+ m = 3 \+ 2 = 5"):
        with_udeb(base, poles=(0.5, 0.6, 0.7))
    with pytest.raises(InvalidValueError, match=r"poles must lie inside the unit circle"):
        with_udeb(base, poles=(0.5, 0.6, 0.7, 0.8, 1.2))
    with pytest.raises(InvalidValueError, match=r"dt = 0.02 differs"):
        UDEBCancellation(base, udeb, 5, dt=0.02)
    with pytest.raises(InvalidValueError, match=r"^base must be a controller"):
        UDEBCancellation(object(), udeb, 5)  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match=r"^udeb must be a UDEBDesign"):
        UDEBCancellation(base, None, 5)  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match=r"^input_limits must be"):
        with_udeb(base, input_limits=[0.1, 0.2, 0.3])
    with pytest.raises(InvalidValueError, match=r"^input_limits must be positive"):
        with_udeb(base, input_limits=[0.1, 0.0])
    controller = with_udeb(base)
    with pytest.raises(DimensionError, match=r"^memory must be"):
        controller.step(np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2))
    with pytest.raises(DimensionError, match=r"^measurement must be"):
        controller.step(controller.initial_memory(), np.zeros(2), np.zeros(2), np.zeros(2))
