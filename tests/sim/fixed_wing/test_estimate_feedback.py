"""The roll channel flown on the on-board attitude filter (docs/theory/nonlinear-flight.md, the estimator in the loop).

The filter runs on the in-flight sensors; the case log written after the flight holds the same readings, so
the whole-log filter on it equals the in-flight one. The default plan completes in calm air and in the 6 m/s
wind with the estimate fed back; while the filter reports no attitude the wings are held level.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from uavtrack.analysis.flight_metrics import flight_doublets, onboard_errors
from uavtrack.estimation.attitude import run_attitude_ekf
from uavtrack.experiments.config import CONFIGS
from uavtrack.experiments.fly.flights import truth_record
from uavtrack.models.flight import JSBSimAircraft
from uavtrack.models.flight.wind import steady_wind_ned
from uavtrack.sim.fixed_wing import default_plan, fly
from uavtrack.sim.fixed_wing.autopilot import NavInput
from uavtrack.sim.fixed_wing.onboard import OnboardEstimator, RollFeedback
from uavtrack.sim.fixed_wing.record import FlightRecord
from uavtrack.sim.logs.flight_log import sensor_log

ESTIMATE_PLAN = replace(default_plan(), feedback="estimate")


def _wind(windy: bool) -> np.ndarray:
    return steady_wind_ned(6.0 if windy else 0.0, 277.0)


def _fly(windy: bool, *, plan=ESTIMATE_PLAN, onboard_class=OnboardEstimator, seed: int = 0, bias: bool = False
         ) -> FlightRecord:
    aircraft = JSBSimAircraft(seed=0, wind_ned=_wind(windy))
    onboard = onboard_class(aircraft.dt, noise=True, bias=bias, wind=windy, seed=seed, backend="numpy")
    return fly(aircraft, plan, CONFIGS["lq-tracker"]().controller(), onboard=onboard)


@cache
def flight(windy: bool) -> FlightRecord:
    return _fly(windy)


@cache
def truth_flight(windy: bool) -> FlightRecord:
    return fly(JSBSimAircraft(seed=0, wind_ned=_wind(windy)), default_plan(), CONFIGS["lq-tracker"]().controller())


def test_the_in_flight_filter_equals_the_whole_log_run_on_the_case_log() -> None:
    record = _fly(True, plan=replace(ESTIMATE_PLAN, max_duration_s=45.0), seed=4, bias=True)
    assert record.summary.lifted_off  # 45 s: standing, the take-off roll and the climb
    # the filter saw the throttle held over each step: the command of the previous integration step
    throttle = np.concatenate([[0.0], record.command("throttle")[:-1]])
    log = sensor_log(truth_record(record), noise=True, bias=True, wind=True, seed=4, throttle=throttle)
    whole = run_attitude_ekf(log, backend="numpy")
    track = record.onboard
    assert track is not None
    np.testing.assert_array_equal(track.t, whole.t)
    valid = track.valid
    assert valid.sum() > 1000 and not valid[: int(9.9 * 50)].any()  # mode 1 averages the first 10 s
    np.testing.assert_allclose(track.euler[valid], whole.euler[valid], rtol=0, atol=1e-12)
    np.testing.assert_allclose(track.bias[valid], whole.bias[valid], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(track.mode, whole.mode)


@pytest.mark.parametrize("windy", [False, True], ids=["calm", "wind"])
def test_the_default_plan_completes_on_the_estimate(windy: bool) -> None:
    record = flight(windy)
    s = record.summary
    assert s.completed and s.max_sink_rate_mps < record.plan.sink_rate_limit_mps, (s.status, s.reason)
    # the wings were held exactly while the filter reported no attitude: its first 10 s, standing
    track = record.onboard
    rows = np.rint(track.t / record.dt).astype(int)
    control = rows % 8 == 0
    np.testing.assert_array_equal(record.estimate_held[rows[control]], ~track.valid[control])
    errors = onboard_errors(record)
    assert errors.held_airborne_s == 0.0 and errors.held_s == pytest.approx(10.0, abs=0.05)
    # the estimate follows the truth in the air (the filter's own accuracy, thesis Table 4.3 scale)
    assert max(errors.rms_deg[:2]) < 1.0 and errors.rms_deg[2] < 3.0, errors
    # the estimate is what was flown: the commands differ from the flight on the truth
    truth = truth_flight(windy)
    n = min(truth.t.size, record.t.size)
    assert not np.allclose(truth.lateral_command[:n], record.lateral_command[:n])
    # the plan's four doublets are flown on the estimate too; the second step settles and the roll angle
    # stays within 2 deg of the reference at the end of each half
    doublets = flight_doublets(record)
    assert len(doublets) == len(flight_doublets(truth)) == 4
    assert all(math.isfinite(d.Ts2_s) and d.steady_error_deg < 2.0 for d in doublets), doublets


class _OutageOnboard(OnboardEstimator):
    """The real filter, but no attitude reported between 150 and 152 s (as after a numeric fault)."""

    def feedback(self) -> RollFeedback | None:
        fed = super().feedback()
        t = self._rows[-1][0] if self._rows else 0.0
        return None if 150.0 <= t < 152.0 else fed


def test_an_estimate_outage_holds_the_wings_level_and_is_recorded() -> None:
    record = _fly(False, onboard_class=_OutageOnboard)
    assert record.summary.completed, record.summary.reason
    window = (record.t >= 150.04) & (record.t < 151.96)
    assert not record.on_ground[window].any()
    assert record.estimate_held[window].all()
    assert not record.estimate_held[(record.t > 152.1) & ~record.on_ground].any()
    assert np.all(record.phi_ref[window] == 0.0)
    assert onboard_errors(record).held_airborne_s == pytest.approx(2.0, abs=0.05)


def test_hold_level_feeds_the_roll_channel_a_level_still_attitude() -> None:
    from uavtrack.sim.fixed_wing.autopilot import Autopilot

    nav = NavInput(t=1.0, position=(0.0, 0.0, 0.0), velocity=(17.0, 0.0, 0.0), euler=(0.3, 0.0, 0.0),
                   omega=(0.2, 0.0, -0.1), airspeed=17.0, wheels_on_ground=(False, False, False),
                   phi_feedback=0.25, rate_feedback=(0.1, 0.05), hold_level=True)
    assert Autopilot._phi_measured(nav) == 0.0 and Autopilot._rates_measured(nav) == (0.0, 0.0)
    fed = nav._replace(hold_level=False)
    assert Autopilot._phi_measured(fed) == 0.25 and Autopilot._rates_measured(fed) == (0.1, 0.05)
    truth = fed._replace(phi_feedback=None, rate_feedback=None)
    assert Autopilot._phi_measured(truth) == 0.3 and Autopilot._rates_measured(truth) == (0.2, -0.1)


def test_sample_steps_are_the_steps_the_estimator_wants() -> None:
    """The flight loop tests ``k`` against ``sample_steps`` instead of calling ``wants`` at every step."""
    onboard = OnboardEstimator(0.005, noise=False, bias=False, wind=False, seed=0, backend="numpy")
    imu_every, gps_every = onboard.sample_steps
    assert (imu_every, gps_every) == (4, 50)  # 50 Hz IMU, 4 Hz GPS at 200 Hz
    assert [k for k in range(400) if k % imu_every == 0 or k % gps_every == 0] == [
        k for k in range(400) if onboard.wants(k)]
