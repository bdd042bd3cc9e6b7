"""FF, integral FF, Simple LQ, LQ servo and PID baselines (thesis Section 2.5; docs/theory/baseline-controllers.md)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from uavtrack.design import PolePlacement
from uavtrack.design.baselines.ff import design_ff, design_integral_ff, reference_gains
from uavtrack.design.baselines.lq_baselines import design_lq_servo, design_simple_lq
from uavtrack.design.baselines.pid import design_pid
from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.experiments.config import FF_PRESTABILIZING_POLES as NOMINAL_PRESTABILIZING_POLES
from uavtrack.models.ultrastick import INPUT_LIMITS, truth_plant
from uavtrack.sim import Scenario, simulate

DEG = np.pi / 180
PRE = PolePlacement(poles=NOMINAL_PRESTABILIZING_POLES)
FF_POLES = (0.85, 0.8, 0.75, 0.7, 0.6, 0.5, 0.4, 0.3)
IFF_POLES = (0.9, 0.85, 0.8, 0.75, 0.7, 0.6, 0.5, 0.4, 0.3)


def _constant_reference_run(controller, steps: int = 1500, phi_deg: float = 10.0):
    reference = np.tile([phi_deg * DEG, 0.0], (steps, 1))
    scenario = Scenario(0.04, reference, np.zeros((steps, 2)), ("phi", "r_bar"), "constant")
    return simulate(truth_plant("design"), controller, scenario)


def test_ff_reference_gains_solve_the_block_system(model):
    Phi = model.A - model.B @ design_ff(model, prestabilize=PRE, poles=FF_POLES).extras["K_x1"]
    N_x, N_u = reference_gains(Phi, model)
    np.testing.assert_allclose((Phi - np.eye(8)) @ N_x + model.B[:, 0] * N_u, 0.0, atol=1e-12)
    assert model.C[0] @ N_x == pytest.approx(1.0)


def test_ff_places_its_poles_and_has_zero_steady_error(model):
    design = design_ff(model, prestabilize=PRE, poles=FF_POLES)
    np.testing.assert_allclose(np.sort(design.closed_loop_eigenvalues.real), np.sort(FF_POLES), atol=1e-7)
    result = _constant_reference_run(design.controller((0, 1, 2), INPUT_LIMITS))
    assert abs(result.output("phi")[-1] - 10 * DEG) < 1e-9 * 10 * DEG


def test_integral_ff_places_the_augmented_poles_and_removes_the_error(model):
    design = design_integral_ff(model, prestabilize=PRE, poles=IFF_POLES)
    np.testing.assert_allclose(np.sort(design.closed_loop_eigenvalues.real), np.sort(IFF_POLES), atol=1e-7)
    controller = design.controller((0, 1, 2), INPUT_LIMITS)
    assert controller.state_dim == 6
    result = _constant_reference_run(controller)
    assert abs(result.output("phi")[-1] - 10 * DEG) < 1e-9 * 10 * DEG


def test_simple_lq_is_the_python_control_lqr(model):
    R = np.diag([500.0, 30.0])
    design = design_simple_lq(model, w_p=1.0, w_phi=30.0, w_rbar=300.0, R=R)
    Q = design.extras["Q"]
    K, _, _ = control.dlqr(model.A, model.B, Q, R)
    np.testing.assert_allclose(design.K, K, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(design.K_ref[:, 0], design.K[:, 2])
    result = _constant_reference_run(design.controller((0, 1, 2), INPUT_LIMITS))
    assert abs(result.output("phi")[-1] - 10 * DEG) < 1e-9 * 10 * DEG


def test_lq_servo_is_the_augmented_lqr_and_integrates_out_a_disturbance(model):
    R = np.diag([500.0, 100.0])
    design = design_lq_servo(model, w_p=1.0, w_rbar=300.0, w_integral=100.0, R=R)
    A_a = np.block([[model.A, np.zeros((8, 1))], [0.04 * model.C[:1], np.ones((1, 1))]])
    B_a = np.vstack([model.B, np.zeros((1, 2))])
    K, _, _ = control.dlqr(A_a, B_a, design.extras["Q"], R)
    np.testing.assert_allclose(np.hstack([design.K, design.K_I]), K, rtol=1e-7, atol=1e-10)
    # a constant roll-torque disturbance is integrated out (zero steady roll error)
    steps = 3000
    reference = np.tile([5 * DEG, 0.0], (steps, 1))
    disturbance = np.tile([0.03, 0.0], (steps, 1))
    scenario = Scenario(0.04, reference, disturbance, ("phi", "r_bar"), "disturbed")
    result = simulate(truth_plant("design"), design.controller((0, 1, 2), INPUT_LIMITS), scenario)
    assert abs(result.output("phi")[-1] - 5 * DEG) < 1e-8


def test_integrator_freezes_under_saturation(model):
    design = design_lq_servo(model, w_p=1.0, w_rbar=300.0, w_integral=100.0, R=np.diag([500.0, 100.0]))
    controller = design.controller((0, 1, 2), input_limits=INPUT_LIMITS)
    wound = controller.initial_memory()
    wound[-1] = 50.0  # an integral far beyond what the surfaces can answer
    u, memory_next = controller.step(wound, np.zeros(3), np.array([DEG, 0.0]), np.array([DEG, 0.0]))
    assert np.any(np.abs(u) == INPUT_LIMITS)
    assert memory_next[-1] == wound[-1]  # frozen
    small = np.array([0.1 * DEG, 0.0])
    _, memory_free = controller.step(controller.initial_memory(), np.zeros(3), small, small)
    assert memory_free[-1] == pytest.approx(-0.04 * 0.1 * DEG)


def test_pid_anti_windup_freezes_the_integrator():
    design = design_pid()
    controller = design.controller(input_limits=INPUT_LIMITS)
    memory = controller.initial_memory()
    # a 60 deg roll error saturates the aileron: the integrator must not move
    u, memory = controller.step(memory, np.zeros(3), np.array([60 * DEG, 0.0]), np.array([60 * DEG, 0.0]))
    assert u[0] == pytest.approx(INPUT_LIMITS[0])
    assert memory[0] == 0.0
    # a small error integrates
    _, memory = controller.step(memory, np.zeros(3), np.array([1 * DEG, 0.0]), np.array([1 * DEG, 0.0]))
    assert memory[0] == pytest.approx(1 * DEG * 0.04)
    # the integral term is capped at windup_fraction * limit
    capped = np.array([0.0, 0.0, 0.0])
    capped[0] = 0.2 * INPUT_LIMITS[0] / design.K_i  # at the cap
    _, after = controller.step(capped, np.zeros(3), np.array([1 * DEG, 0.0]), np.array([1 * DEG, 0.0]))
    assert after[0] == capped[0]


def test_pid_yaw_damper_is_the_discrete_washout():
    design = design_pid(yaw_gain=0.065, yaw_corner=2.0, dt=0.04)
    controller = design.controller()
    memory = controller.initial_memory()
    r = np.sin(0.3 * np.arange(200))
    outputs = []
    for value in r:
        u, memory = controller.step(memory, np.array([0.0, value, 0.0]), np.zeros(2), np.zeros(2))
        outputs.append(u[1])
    z = np.exp(-2.0 * 0.04)
    washout = control.tf([0.065, -0.065], [1.0, -z], 0.04)
    expected = control.forced_response(washout, T=np.arange(200) * 0.04, U=r).outputs
    np.testing.assert_allclose(outputs, expected, atol=1e-12)


@pytest.mark.parametrize("kwargs", [{"K_p": -1.0}, {"K_i": float("nan")}, {"yaw_corner": 0.0}, {"dt": -0.1}])
def test_pid_rejects_bad_gains(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(InvalidValueError, match=name):
        design_pid(**kwargs)


def test_ff_rejects_bad_poles(model):
    with pytest.raises(InvalidValueError, match=r"ff\.poles must hold n = 8"):
        design_ff(model, prestabilize=PRE, poles=(0.5, 0.4))
    with pytest.raises(InvalidValueError, match="inside the unit circle"):
        design_integral_ff(model, prestabilize=PRE, poles=(1.2, *IFF_POLES[1:]))


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"w_p": -1.0}, InvalidValueError, "w_p must be a finite weight"),
    ({"w_phi": 0.0}, InvalidValueError, "w_phi must be a finite positive"),
    ({"R": np.eye(3)}, DimensionError, r"R must be \(m, m\) = \(2, 2\)"),
    ({"R": -np.eye(2)}, InvalidValueError, "R must be positive definite"),
])
def test_simple_lq_rejects_bad_weights(model, kwargs, error, match):
    arguments = {"w_p": 1.0, "w_phi": 30.0, "w_rbar": 300.0, "R": np.eye(2), **kwargs}
    with pytest.raises(error, match=match):
        design_simple_lq(model, **arguments)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"w_integral": 0.0}, "w_integral must be a finite positive"),
    ({"w_rbar": float("inf")}, "w_rbar must be a finite weight"),
])
def test_lq_servo_rejects_bad_weights(model, kwargs, match):
    arguments = {"w_p": 1.0, "w_rbar": 300.0, "w_integral": 100.0, "R": np.eye(2), **kwargs}
    with pytest.raises(InvalidValueError, match=match):
        design_lq_servo(model, **arguments)


def test_continuous_model_is_rejected():
    from uavtrack.models.ultrastick import lateral_model

    with pytest.raises(InvalidValueError, match="simple-lq: system must be discrete"):
        design_simple_lq(lateral_model(), w_p=1.0, w_phi=1.0, w_rbar=1.0, R=np.eye(2))
