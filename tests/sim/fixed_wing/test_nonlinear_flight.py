"""Closed-loop flights of the JSBSim Ultrastick (docs/theory/nonlinear-flight.md, checks;
thesis Fig. 2.3 doublet on plant ``nonlinear``).

The default plan is flown once per module (about 5 s of wall time) and reused; a second flight, in the
default wind, goes through the ``feedback = "estimate"`` hook.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from uavtrack.analysis.metrics import RollDoubletMetrics, roll_doublet_metrics
from uavtrack.conventions import DEG
from uavtrack.design.controller import Controller
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.flight import JSBSimAircraft
from uavtrack.models.ultrastick import INPUT_LIMITS
from uavtrack.sim.fixed_wing import PHASES, FlightRecord, default_plan, fly, fly_level, fly_roll_doublet


@pytest.fixture(scope="module")
def controller() -> Controller:
    return CONFIGS["lq-tracker"]().controller()


@pytest.fixture(scope="module")
def flight(controller: Controller) -> FlightRecord:
    return fly(JSBSimAircraft(seed=0), default_plan(), controller)


def test_default_plan_completes(flight: FlightRecord) -> None:
    plan, s = flight.plan, flight.summary
    assert s.status == "completed", s.reason
    assert s.lifted_off and s.landed and s.stopped and s.completed
    assert s.waypoints_passed == s.waypoints_total == len(plan.waypoints)
    assert 0.0 < s.max_sink_rate_mps < plan.sink_rate_limit_mps
    assert s.liftoff_s is not None and s.touchdown_s is not None and s.stop_s is not None
    assert plan.stand_s < s.liftoff_s < s.touchdown_s < s.stop_s
    assert flight.t[-1] - s.stop_s >= plan.final_stand_s - 0.1
    assert set(s.events) == {"liftoff", "touchdown", "stop"}
    assert s.realtime_factor > 1.0
    # every phase occurs, in the order of the plan
    firsts = [np.flatnonzero(flight.phase == i)[0] for i in range(len(PHASES)) if np.any(flight.phase == i)]
    assert len(firsts) == len(PHASES)
    order = [PHASES[int(flight.phase[k])] for k in sorted(firsts)]
    assert order == ["stand", "takeoff", "climb", "cruise", "doublet", "approach", "flare", "rollout",
                     "final-stand", "done"]


def test_record_layout_and_ground_phases(flight: FlightRecord) -> None:
    T = flight.t.size
    assert flight.dt == pytest.approx(1 / 200)
    for name, width in (("pos_ned", 3), ("vel_ned", 3), ("q_wxyz", 4), ("euler", 3), ("omega_body", 3),
                        ("specific_force_body", 3), ("wheels_on_ground", 3), ("surfaces", 3), ("wind_ned", 3),
                        ("commands", 5), ("lateral_command", 2), ("lateral_saturated", 2)):
        assert getattr(flight, name).shape == (T, width), name
    for name in ("airspeed", "alpha", "beta", "throttle", "airframe_contact", "phase", "waypoint", "phi_ref"):
        assert getattr(flight, name).shape == (T,), name
    assert not flight.pos_ned.flags.writeable
    stand = flight.t < flight.plan.stand_s
    assert np.all(np.hypot(flight.vel_ned[stand, 0], flight.vel_ned[stand, 1]) < 0.05)
    assert np.all(flight.command("brake")[stand] == 1.0) and np.all(flight.command("throttle")[stand] == 0.0)
    # the take-off roll holds the runway centre line and heading
    roll = flight.phase_mask("takeoff")
    dn, de = flight.plan.runway_direction
    cross = -flight.pos_ned[roll, 0] * de + flight.pos_ned[roll, 1] * dn
    heading_error = np.angle(np.exp(1j * (flight.euler[roll, 2] - math.radians(flight.plan.runway_heading_deg))))
    assert np.max(np.abs(cross)) < 1.0
    assert np.max(np.abs(heading_error)) < 3 * DEG
    # the roll controller's commands stay inside the limits and the airframe never touches
    assert np.all(np.abs(flight.lateral_command) <= INPUT_LIMITS + 1e-12)
    assert not np.any(flight.airframe_contact)
    summary = flight.summary.to_json()
    for key in ("lifted_off", "landed", "stopped", "max_sink_rate_mps", "waypoints_passed", "waypoints_total",
                "realtime_factor", "events"):
        assert key in summary


def test_default_plan_completes_in_wind_with_the_estimate_hook(controller: Controller) -> None:
    """6 m/s from 277 deg (the Thor flight's wind, docs/theory/nonlinear-flight.md), roll angle through the hook."""
    calls: list[float] = []

    def truth_phi(state: object) -> float:
        calls.append(float(state.t))  # type: ignore[attr-defined]
        return float(state.euler[0])  # type: ignore[attr-defined]

    source = math.radians(277.0)
    wind = (-6.0 * math.cos(source), -6.0 * math.sin(source), 0.0)
    record = fly(JSBSimAircraft(seed=0, wind_ned=wind), replace(default_plan(), feedback="estimate"), controller,
                 phi_feedback=truth_phi)
    s = record.summary
    assert s.completed and s.max_sink_rate_mps < record.plan.sink_rate_limit_mps, s
    assert len(calls) == pytest.approx(record.t.size / 8, abs=2)
    assert np.allclose(record.wind_ned, wind)


def test_nonlinear_runs_are_deterministic(controller: Controller) -> None:
    first, second = (fly_roll_doublet(JSBSimAircraft(seed=3), controller) for _ in range(2))
    for name in ("x", "y", "u", "saturated"):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name


def test_trimmed_level_flight_holds_altitude_and_heading(controller: Controller) -> None:
    result = fly_level(JSBSimAircraft(), controller, duration_s=60.0)
    assert result.t[-1] == pytest.approx(60.0)
    assert result.max_altitude_error < 1.0
    assert result.max_heading_error < 1.0 * DEG
    assert result.max_airspeed_error < 0.5
    assert result.integrator_usage < 0.5  # no integrator near its bound


def test_lq_tracker_flies_the_nonlinear_doublet(controller: Controller) -> None:
    result = fly_roll_doublet(JSBSimAircraft(), controller)
    assert result.ok and result.output_names == ("p", "r", "phi")
    assert result.y.shape == (1250, 3) and result.u.shape == (1250, 2)
    metrics = roll_doublet_metrics(result)
    assert isinstance(metrics, RollDoubletMetrics)
    for field in fields(metrics):
        value = getattr(metrics, field.name)
        assert isinstance(value, bool) or not math.isnan(value), field.name
    assert not metrics.saturated
    assert metrics.peak_da_deg < 25.0 and metrics.peak_dr_deg < 10.0
    # the roll angle follows both steps (the LQ tracker keeps a small steady error in the turns)
    assert abs(metrics.e_phi_31s_deg) < 2.5 and abs(metrics.e_phi_end_deg) < 2.5
    assert math.isfinite(metrics.Ts2_s)
    altitude = result.x[:, 7]
    assert np.max(np.abs(altitude - altitude[0])) < 2.0
