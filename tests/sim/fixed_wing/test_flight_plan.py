"""Flight plan: defaults, validation errors naming the key, the packaged TOML
(docs/theory/nonlinear-flight.md, flight plan)."""

from __future__ import annotations

import math

import pytest

from uavtrack.errors import InvalidValueError
from uavtrack.experiments.fly.plan_file import default_plan_text, load_plan, parse_plan
from uavtrack.sim.fixed_wing.plan import (
    MIN_FINAL_STAND_S,
    MIN_STAND_S,
    FlightPlan,
    Waypoint,
    default_plan,
    figure_eight,
    plan_from_mapping,
)


def test_default_plan_follows_the_spec_path() -> None:
    plan = default_plan()
    assert plan.stand_s >= MIN_STAND_S and plan.final_stand_s >= MIN_FINAL_STAND_S
    assert plan.cruise_speed_mps == 17.0 and plan.sink_rate_limit_mps == 1.5 and plan.feedback == "truth"
    assert abs(plan.cruise_altitude_m - 70.0) < 10.0
    assert sum(w.doublets for w in plan.waypoints) == 2
    # the second waypoint lies to the right of the runway heading (a right turn after the climb-out)
    first, second = plan.waypoints[0], plan.waypoints[1]
    heading = math.radians(plan.runway_heading_deg)
    right = -(second.north_m - first.north_m) * math.sin(heading) + (second.east_m - first.east_m) * math.cos(heading)
    assert right > 0
    assert 2.0 < plan.glide_slope_deg < 6.0


def test_default_toml_equals_default_plan() -> None:
    assert load_plan() == default_plan()
    assert parse_plan(default_plan_text()) == default_plan()


def test_mapping_round_trip_and_partial_override() -> None:
    plan = default_plan()
    assert plan_from_mapping(plan.to_mapping()) == plan
    changed = plan_from_mapping({"cruise_speed_mps": 18.0})
    assert changed.cruise_speed_mps == 18.0 and changed.waypoints == plan.waypoints


def test_waypoint_altitude_defaults_to_cruise() -> None:
    plan = plan_from_mapping({"cruise_altitude_m": 60.0, "waypoints": [{"north_m": 300.0, "east_m": 0.0}]})
    assert plan.waypoints == (Waypoint(300.0, 0.0, 60.0),)


@pytest.mark.parametrize(
    ("mapping", "message"),
    [
        ({"stand_s": 5.0}, "plan key 'stand_s' must be >= 15; got 5"),
        ({"final_stand_s": 2}, "plan key 'final_stand_s' must be >= 10; got 2"),
        ({"cruise_speed_mps": "fast"}, "plan key 'cruise_speed_mps' must be a number; got 'fast'"),
        ({"max_bank_deg": 0.0}, "plan key 'max_bank_deg' must be > 0; got 0"),
        ({"takeoff_throttle": 1.5}, "plan key 'takeoff_throttle' must be <= 1; got 1.5"),
        ({"feedback": "ekf"}, "plan key 'feedback' must be one of ('truth', 'estimate'); got 'ekf'"),
        ({"doublet_count": 1.5}, "plan key 'doublet_count' must be a whole number >= 0; got 1.5"),
        ({"sink_rate_limit_mps": math.nan}, "plan key 'sink_rate_limit_mps' must be finite; got nan"),
        ({"cruise_speed": 17.0}, "unknown plan key 'cruise_speed'"),
        ({"waypoints": []}, "plan key 'waypoints' must be a non-empty list of tables"),
        ({"waypoints": [{"north_m": 1.0}]}, "plan key 'waypoints[0].east_m' is missing"),
        ({"waypoints": [{"north_m": 1.0, "east_m": 2.0, "radius": 3.0}]}, "unknown plan key 'waypoints[0].radius'"),
        ({"waypoints": [{"north_m": 1.0, "east_m": 2.0}, {"north_m": 1.0, "east_m": 2.0, "radius_m": -1.0}]},
         "plan key 'waypoints[1].radius_m' must be > 0; got -1"),
        ({"waypoints": [{"north_m": 1.0, "east_m": 2.0, "doublets": "yes"}]},
         "plan key 'waypoints[0].doublets' must be true or false"),
        ({"rotation_speed_mps": 20.0}, "plan key 'rotation_speed_mps' must not exceed cruise_speed_mps"),
    ],
)
def test_bad_plan_keys_are_named(mapping: dict[str, object], message: str) -> None:
    with pytest.raises(InvalidValueError) as info:
        plan_from_mapping(mapping)
    assert message in str(info.value)


def test_plan_file_errors_name_file_and_key(tmp_path) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "bad.toml"
    bad.write_text("stand_s = 3.0\n")
    with pytest.raises(InvalidValueError, match=r"plan file .*bad\.toml: plan key 'stand_s' must be >= 15"):
        load_plan(bad)
    broken = tmp_path / "broken.toml"
    broken.write_text("stand_s = = 3\n")
    with pytest.raises(InvalidValueError, match=r"plan file .*broken\.toml is not valid TOML"):
        load_plan(broken)
    with pytest.raises(InvalidValueError, match=r"plan file .*missing\.toml does not exist"):
        load_plan(tmp_path / "missing.toml")


def test_direct_construction_is_validated() -> None:
    with pytest.raises(InvalidValueError, match="plan key 'waypoints' must be a non-empty list"):
        FlightPlan(waypoints=())
    with pytest.raises(InvalidValueError, match=r"plan key 'waypoints.altitude_m' must be >= 10; got 2"):
        Waypoint(0.0, 0.0, 2.0)


def test_figure_eight_crosses_itself_and_bounds_the_curvature() -> None:
    points = figure_eight((0.0, 0.0), 240.0, 90.0, 70.0, points=12)
    assert len(points) == 11
    east = [p.east_m for p in points]
    assert max(east) == pytest.approx(240.0, abs=1.0) and min(east) == pytest.approx(-240.0, abs=1.0)
    assert any(abs(p.north_m) < 1e-6 and abs(p.east_m) < 1e-6 for p in points)  # the middle crossing
