"""Comparison metrics: settling time, the washout filter, the table row."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from uavtrack.analysis import roll_doublet_metrics, settling_time, washout
from uavtrack.models.ultrastick import truth_plant
from uavtrack.sim import roll_doublet, simulate


def test_settling_time_first_order_step():
    # y = 1 - exp(-t/tau): enters the 5 % band for good at t = tau ln 20
    dt, tau = 0.001, 0.5
    t = np.arange(0, 5, dt)
    y = 1 - np.exp(-t / tau)
    assert settling_time(t, y, 1.0, 0, len(t)) == pytest.approx(tau * math.log(20), abs=2 * dt)


def test_settling_time_counts_the_last_exit_and_never_settling():
    t = np.arange(10) * 0.1
    y = np.array([0, 1, 1, 0.5, 1, 1, 1, 1, 1, 1.0])
    assert settling_time(t, y, 1.0, 0, 10) == pytest.approx(0.4)
    assert settling_time(t, np.zeros(10), 1.0, 0, 10) == math.inf
    # negative target: band between -19 and -21
    assert settling_time(t, np.full(10, -19.5), -20.0, 0, 10) == 0.0
    assert settling_time(t, np.full(10, -18.9), -20.0, 0, 10) == math.inf


def test_washout_matches_python_control():
    dt = 0.04
    r = np.sin(np.arange(300) * dt * 2.0) + 0.3
    filt = control.c2d(control.tf([1.0, 0.0], [1.0, 15.0]), dt, method="zoh")
    expected = control.forced_response(filt, T=np.arange(300) * dt, U=r).outputs
    np.testing.assert_allclose(washout(r, dt), expected, rtol=1e-10, atol=1e-12)


def test_metrics_of_a_run(tracker):
    plant = truth_plant("thesis")
    result = simulate(plant, tracker.controller(measured=(0, 1, 2), input_limits=plant.input_limits), roll_doublet())
    metrics = roll_doublet_metrics(result)
    phi_deg = np.rad2deg(result.output("phi"))
    ref_deg = np.rad2deg(result.ref[:, 0])
    assert metrics.mean_abs_e_phi_deg == pytest.approx(np.mean(np.abs(phi_deg - ref_deg)))
    assert metrics.norm_da_deg == pytest.approx(np.linalg.norm(np.rad2deg(result.u[:, 0])))
    assert metrics.rms_da_deg == pytest.approx(metrics.norm_da_deg / np.sqrt(len(result.t)))
    assert metrics.peak_dr_deg == pytest.approx(np.max(np.abs(np.rad2deg(result.u[:, 1]))))
    assert metrics.e_phi_31s_deg == pytest.approx(phi_deg[775] - ref_deg[775])
    assert metrics.e_phi_end_deg == pytest.approx(phi_deg[-1] - ref_deg[-1])
