"""Roll-doublet metrics and on-board estimator errors of a flight record, on hand-made records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavtrack.analysis.flight_metrics import flight_doublets, onboard_errors
from uavtrack.sim.fixed_wing.autopilot import PHASES
from uavtrack.sim.fixed_wing.onboard import OnboardTrack
from uavtrack.sim.fixed_wing.plan import default_plan
from uavtrack.sim.fixed_wing.record import FlightRecord, summarize

DT = 0.005
TAU = 0.3
A = math.radians(20.0)


def _record(phi: np.ndarray, phi_ref: np.ndarray, phase: np.ndarray, **changes) -> FlightRecord:
    n = phi.size
    t = np.arange(n) * DT
    zeros3 = np.zeros((n, 3))
    euler = np.column_stack([phi, np.zeros(n), np.zeros(n)])
    ground = np.zeros((n, 3), dtype=bool)
    fields = {
        "t": t, "pos_ned": zeros3, "vel_ned": zeros3, "q_wxyz": np.tile([1.0, 0, 0, 0], (n, 1)), "euler": euler,
        "omega_body": zeros3, "specific_force_body": zeros3, "airspeed": np.full(n, 17.0), "alpha": np.zeros(n),
        "beta": np.zeros(n), "wheels_on_ground": ground, "airframe_contact": np.zeros(n, bool),
        "surfaces": zeros3, "throttle": np.zeros(n), "wind_ned": zeros3, "commands": np.zeros((n, 5)),
        "phase": phase, "phase_names": PHASES, "waypoint": np.zeros(n, int), "phi_ref": phi_ref,
        "lateral_command": np.zeros((n, 2)), "lateral_saturated": np.zeros((n, 2), bool),
        "summary": summarize(t, zeros3, ground, np.zeros(n, bool), waypoints_passed=0, waypoints_total=0,
                             wall_s=1.0),
        "plan": default_plan(), "controller": "test"}
    return FlightRecord(**(fields | changes))


def _first_order_doublet(lead_s: float = 2.0, hold_s: float = 3.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Level flight, then +A and -A for hold_s each, the roll angle a first-order lag of time constant TAU."""
    n = int(round((lead_s + 2 * hold_s + 2.0) / DT))
    t = np.arange(n) * DT
    up, down, end = lead_s, lead_s + hold_s, lead_s + 2 * hold_s
    ref = np.where((t >= up) & (t < down), A, np.where((t >= down) & (t < end), -A, 0.0))
    phi = np.zeros(n)
    for k in range(1, n):  # exact discretisation of phi' = (ref - phi) / TAU with the reference held
        phi[k] = ref[k - 1] + (phi[k - 1] - ref[k - 1]) * math.exp(-DT / TAU)
    phase = np.full(n, PHASES.index("doublet"))
    return phi, ref, phase


def test_doublet_settling_times_of_a_first_order_lag() -> None:
    phi, ref, phase = _first_order_doublet()
    (doublet,) = flight_doublets(_record(phi, ref, phase))
    # 5 % band: from 0 to A it takes TAU ln 20, from +A to -A (an error of 2A) TAU ln 40; one step of lag
    assert doublet.start_s == pytest.approx(2.0)
    assert doublet.Ts1_s == pytest.approx(TAU * math.log(20.0), abs=2 * DT)
    assert doublet.Ts2_s == pytest.approx(TAU * math.log(40.0), abs=2 * DT)
    # the mean |error| over each half's last second: A and 2A times TAU (e^(-2/TAU) - e^(-3/TAU)), averaged
    steady = 1.5 * 20.0 * TAU * (math.exp(-2.0 / TAU) - math.exp(-3.0 / TAU))
    assert doublet.steady_error_deg == pytest.approx(steady, rel=0.02)
    assert doublet.amplitude_deg == pytest.approx(20.0)


def test_a_doublet_that_never_settles_reports_infinity_and_json_none() -> None:
    phi, ref, phase = _first_order_doublet()
    offset = np.where(ref > 0, -0.06 * A, 0.0)  # 6 % short of +A: outside the 5 % band for good
    (clean,) = flight_doublets(_record(phi, ref, phase))
    (doublet,) = flight_doublets(_record(phi + offset, ref, phase))
    assert doublet.Ts1_s == math.inf and doublet.to_json()["Ts1_s"] is None
    assert doublet.Ts2_s == clean.Ts2_s
    # the first half's error grows by 1.2 deg (phi stays below A), the second's not: the mean by 0.6 deg
    assert doublet.steady_error_deg == pytest.approx(clean.steady_error_deg + 0.6, abs=1e-9)


def test_a_doublet_cut_by_the_end_of_the_phase_is_left_out() -> None:
    phi, ref, phase = _first_order_doublet()
    phase = phase.copy()
    phase[int(round(3.0 / DT)):] = PHASES.index("cruise")  # the phase leaves inside the first half
    assert flight_doublets(_record(phi, ref, phase)) == ()


def test_onboard_errors_airborne_against_the_truth() -> None:
    n = 2001
    phi = np.full(n, 0.1)
    ref = np.zeros(n)
    phase = np.full(n, PHASES.index("cruise"))
    rows = np.arange(0, n, 4)
    estimate = np.column_stack([np.full(rows.size, 0.1 + math.radians(0.5)), np.full(rows.size, math.radians(-1.0)),
                                np.full(rows.size, math.radians(359.0))])  # yaw error wraps to -1 deg
    valid = np.ones(rows.size, bool)
    valid[:10] = False
    estimate[~valid] = np.nan
    track = OnboardTrack(t=rows * DT, euler=estimate, bias=np.zeros((rows.size, 3)), valid=valid,
                         mode=np.full(rows.size, 3), flags=np.zeros(rows.size, int))
    held = np.zeros(n, bool)
    held[:40] = True
    errors = onboard_errors(_record(phi, ref, phase, onboard=track, estimate_held=held))
    np.testing.assert_allclose(errors.rms_deg, [0.5, 1.0, 1.0], rtol=1e-9)
    np.testing.assert_allclose(errors.max_deg, [0.5, 1.0, 1.0], rtol=1e-9)
    assert errors.samples == rows.size - 10
    assert errors.held_s == pytest.approx(40 * DT) and errors.held_airborne_s == pytest.approx(40 * DT)
    assert onboard_errors(_record(phi, ref, phase)) is None
