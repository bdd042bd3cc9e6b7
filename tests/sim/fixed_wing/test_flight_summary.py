"""The flight summary of flight.json from hand-made arrays, and fly's argument checks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from uavtrack.errors import InvalidValueError
from uavtrack.sim.fixed_wing import default_plan, fly, summarize


def _arrays(airborne: tuple[float, float], *, contact_at: float | None = None, end_speed: float = 0.0):  # type: ignore[no-untyped-def]
    t = np.arange(0.0, 30.0, 0.005)
    wheels = np.ones((t.size, 3), dtype=bool)
    up = (t >= airborne[0]) & (t < airborne[1])
    wheels[up] = False
    vel = np.zeros((t.size, 3))
    vel[:, 0] = np.where(t < airborne[1] + 5.0, 10.0, end_speed)
    vel[up, 2] = -1.0
    vel[(t >= airborne[1] - 1.0) & up, 2] = 0.8  # descending in the last second before touchdown
    contact = np.zeros(t.size, dtype=bool)
    if contact_at is not None:
        contact[t >= contact_at] = True
    return t, vel, wheels, contact


def test_summary_of_a_complete_flight() -> None:
    t, vel, wheels, contact = _arrays((5.0, 15.0))
    s = summarize(t, vel, wheels, contact, waypoints_passed=3, waypoints_total=3, wall_s=0.5)
    assert s.lifted_off and s.landed and s.stopped and s.completed
    assert s.liftoff_s == pytest.approx(5.0) and s.touchdown_s == pytest.approx(15.0)
    assert s.stop_s == pytest.approx(20.0) and s.max_sink_rate_mps == pytest.approx(0.8)
    assert s.realtime_factor == pytest.approx(t[-1] / 0.5)
    assert s.to_json()["events"] == {"liftoff": 5.0, "touchdown": pytest.approx(15.0), "stop": pytest.approx(20.0)}


def test_summary_short_hop_crash_and_rolling_end() -> None:
    t, vel, wheels, contact = _arrays((5.0, 5.5))  # airborne only 0.5 s: no lift-off
    s = summarize(t, vel, wheels, contact, waypoints_passed=0, waypoints_total=3, wall_s=1.0)
    assert not s.lifted_off and not s.landed and s.touchdown_s is None and np.isnan(s.max_sink_rate_mps)
    assert s.to_json()["max_sink_rate_mps"] is None
    t, vel, wheels, contact = _arrays((5.0, 15.0), contact_at=15.0)  # wing tip touches at touchdown
    assert not summarize(t, vel, wheels, contact, waypoints_passed=3, waypoints_total=3, wall_s=1.0).landed
    t, vel, wheels, contact = _arrays((5.0, 15.0), end_speed=0.5)  # still rolling at the end
    s = summarize(t, vel, wheels, contact, waypoints_passed=2, waypoints_total=3, wall_s=1.0)
    assert s.landed and not s.stopped and s.stop_s is None and not s.completed


def test_fly_needs_a_hook_for_estimate_feedback() -> None:
    plan = replace(default_plan(), feedback="estimate")
    with pytest.raises(InvalidValueError, match="needs an onboard estimator or a phi_feedback callable"):
        fly(object(), plan, object())  # type: ignore[arg-type]
