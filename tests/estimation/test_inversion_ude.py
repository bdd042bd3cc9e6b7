"""The inversion-form UDE (thesis eq. 3.3 special case)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from uavtrack.errors import InvalidValueError
from uavtrack.estimation.inversion_ude import design_inversion_ude
from uavtrack.models import LinearSystem
from uavtrack.models.ultrastick import lateral_model


@pytest.fixture(scope="module")
def aircraft():
    return lateral_model().discretize(0.04)


def test_recovers_a_constant_disturbance_through_the_delay(aircraft, rng):
    delay = 5
    estimator = design_inversion_ude(aircraft, measured=(0, 1), input_delay=delay)
    d_true = np.array([0.05, -0.02])
    commands = rng.normal(scale=0.05, size=(400, 2))
    x = np.zeros(3)
    memory = estimator.initial_memory()
    for k in range(400):
        memory = estimator.update(memory, x[:2])
        memory = estimator.push(memory, commands[k])
        reached = commands[k - delay] if k >= delay else np.zeros(2)
        x = aircraft.A @ x + aircraft.B @ reached + aircraft.G @ d_true
    np.testing.assert_allclose(estimator.estimate(memory), d_true, rtol=1e-9)


def test_lowpass_is_the_zoh_of_the_first_order_filter(aircraft):
    estimator = design_inversion_ude(aircraft, lowpass_time_constant=0.32)
    discrete = control.c2d(control.tf([1.0], [0.32, 1.0]), 0.04, method="zoh")
    assert estimator.lowpass_pole == pytest.approx(-discrete.den[0][0][1], rel=1e-12)


def test_batch_equals_single(aircraft, rng):
    estimator = design_inversion_ude(aircraft, input_delay=2)
    memory = rng.normal(size=(3, estimator.memory_size))
    y, u = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    batch = estimator.push(estimator.update(memory, y), u)
    for i in range(3):
        np.testing.assert_allclose(batch[i], estimator.push(estimator.update(memory[i], y[i]), u[i]), atol=1e-15)


def test_bad_input(aircraft):
    with pytest.raises(InvalidValueError, match="must be discrete"):
        design_inversion_ude(lateral_model())
    with pytest.raises(InvalidValueError, match="must not depend on the other states"):
        design_inversion_ude(aircraft, measured=(0, 2))
    with pytest.raises(InvalidValueError, match=r"rank\(C G\) = q"):
        design_inversion_ude(LinearSystem(A=np.diag([0.5, 0.6]), B=np.eye(2), C=np.eye(2), G=np.ones((2, 2)), dt=0.1))
    with pytest.raises(InvalidValueError, match="input_delay must be a whole number"):
        design_inversion_ude(aircraft, input_delay=-1)
    with pytest.raises(InvalidValueError, match="lowpass_time_constant must be a finite positive"):
        design_inversion_ude(aircraft, lowpass_time_constant=0.0)
