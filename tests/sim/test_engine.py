"""The closed-loop engine: delays, saturation, divergence, batching, and python-control agreement."""

from __future__ import annotations

import control
import numpy as np

from uavtrack.models import LinearSystem
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import NOMINAL, truth_plant
from uavtrack.sim import DIVERGENCE_BOUND, PlantBatch, Scenario, roll_doublet, simulate


class StaticGain:
    """u = -K y + k_r * ref_next: a minimal controller on the protocol."""

    name = "static"
    state_dim = 0

    def __init__(self, K, k_r):
        self.K, self.k_r = np.asarray(K), np.asarray(k_r)

    def initial_memory(self, batch_shape=()):
        return np.zeros((*batch_shape, 0))

    def step(self, memory, measurement, ref_now, ref_next):
        return -measurement @ self.K.T + ref_next @ self.k_r.T, memory


def _scalar_plant(a: float, b: float, delay: int, limit: float = 1e9) -> SampledPlant:
    system = LinearSystem(A=[[a]], B=[[b]], C=[[1.0]], G=[[1.0]], dt=0.1)
    return SampledPlant(system, delay, [limit], "scalar")


def _scenario(values, disturbance=None) -> Scenario:
    ref = np.asarray(values, dtype=float).reshape(-1, 1)
    d = np.zeros_like(ref) if disturbance is None else np.asarray(disturbance, dtype=float).reshape(-1, 1)
    return Scenario(0.1, ref, d, ("y",), "test")


def test_input_delay_shifts_the_response():
    steps = 20
    ref = np.zeros(steps)
    ref[1:] = 1.0  # the controller sees ref_next = 1 from k = 0
    plain = simulate(_scalar_plant(0.5, 1.0, 0), StaticGain([[0.0]], [[1.0]]), _scenario(ref))
    delayed = simulate(_scalar_plant(0.5, 1.0, 3), StaticGain([[0.0]], [[1.0]]), _scenario(ref))
    np.testing.assert_allclose(delayed.x[3:, 0], plain.x[:-3, 0], atol=1e-15)
    np.testing.assert_array_equal(delayed.x[:4, 0], 0.0)


def test_open_loop_matches_python_control_forced_response(rng):
    A = np.array([[0.9, 0.1], [0.0, 0.7]])
    B = np.array([[0.0], [1.0]])
    G = np.array([[1.0], [0.5]])
    system = LinearSystem(A=A, B=B, C=np.eye(2), G=G, dt=0.1)
    plant = SampledPlant(system, 0, [1e9], "open")
    steps = 50
    d = rng.normal(size=steps)
    K = np.array([[0.2, 0.3]])
    scenario = Scenario(0.1, np.zeros((steps, 1)), d.reshape(-1, 1), ("y",), "noise")
    result = simulate(plant, StaticGain(K, [[0.0]]), scenario)
    closed = control.ss(A - B @ K, G, np.eye(2), np.zeros((2, 1)), 0.1)
    response = control.forced_response(closed, T=np.arange(steps) * 0.1, U=d)
    np.testing.assert_allclose(result.x, response.states.T, rtol=1e-12, atol=1e-14)


def test_saturation_is_applied_and_flagged():
    ref = np.full(10, 5.0)
    result = simulate(_scalar_plant(0.5, 1.0, 0, limit=0.3), StaticGain([[0.0]], [[1.0]]), _scenario(ref))
    np.testing.assert_allclose(result.u[:, 0], 0.3)
    assert result.saturated.all()


def test_divergence_is_reported_not_hidden():
    result = simulate(_scalar_plant(3.0, 1.0, 0), StaticGain([[0.0]], [[0.0]]),
                      Scenario(0.1, np.zeros((60, 1)), np.ones((60, 1)), ("y",), "unstable"))
    assert result.status == "diverged"
    assert "t = " in result.reason
    assert np.isnan(result.x[-1, 0])
    finite = result.x[np.isfinite(result.x[:, 0]), 0]
    assert np.all(np.abs(finite) <= DIVERGENCE_BOUND)


def test_batched_equals_looped(tracker):
    controller = tracker.controller(measured=(0, 1, 2), input_limits=np.deg2rad([25.0, 10.0]))
    scenario = roll_doublet(disturbances=True)
    plants = [truth_plant("thesis", NOMINAL.scaled(Lp=f, Lda=1.0 / f, Nr=f)) for f in (0.7, 0.85, 1.0, 1.2, 1.4)]
    batch = simulate(PlantBatch.stack(plants), controller, scenario)
    assert batch.x.shape == (5, scenario.steps, plants[0].system.n)
    for i, plant in enumerate(plants):
        single = simulate(plant, controller, scenario)
        np.testing.assert_allclose(batch.x[i], single.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.u[i], single.u, rtol=0, atol=1e-12)
        assert batch.status[i] == single.status
    # the members really differ
    assert np.max(np.abs(batch.x[0] - batch.x[-1])) > 1e-3


def test_batch_with_a_diverging_member_keeps_the_others(tracker):
    stable = truth_plant("thesis")
    system = stable.system
    A = np.array(system.A)
    A[0, 0] = 1.5  # an unstable roll mode the controller cannot hold
    unstable = SampledPlant(LinearSystem(A=A, B=system.B, C=system.C, G=system.G, dt=system.dt,
                                         state_names=system.state_names), stable.input_delay,
                            stable.input_limits, "unstable")
    controller = tracker.controller(measured=(0, 1, 2), input_limits=stable.input_limits)
    scenario = roll_doublet()
    batch = simulate(PlantBatch.stack([stable, unstable]), controller, scenario)
    assert list(batch.status) == ["ok", "diverged"]
    np.testing.assert_allclose(batch.x[0], simulate(stable, controller, scenario).x, atol=1e-12)


def test_roll_doublet_scenario():
    scenario = roll_doublet(disturbances=True)
    assert scenario.steps == 1250 and scenario.dt == 0.04
    phi = np.rad2deg(scenario.reference[:, 0])
    assert phi[124] == 0.0 and phi[125] == 20.0 and phi[799] == 20.0 and phi[800] == -20.0
    np.testing.assert_array_equal(scenario.reference[:, 1], 0.0)
    np.testing.assert_allclose(scenario.disturbance[499], [0.0, 0.0])
    np.testing.assert_allclose(scenario.disturbance[500], [0.05, 0.01])
    np.testing.assert_allclose(scenario.disturbance[800], [0.07, 0.03])
    np.testing.assert_allclose(scenario.disturbance[-1], [-0.03, -0.06])
    assert not roll_doublet().disturbance.any()
