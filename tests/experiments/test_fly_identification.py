"""The identification flight of `uavtrack fly --plan identification` and the sideslip vane of its log
(docs/theory/nonlinear-flight.md, identification manoeuvre; sensors).

The plan keys validate with one-line errors naming the key; the schedule is the documented 3-2-1-1 (or
doublet) sequence; the packaged plan flies to completion with the injected pulses in the logged surface
commands (the command less the injected part is the autopilot's own: trim plus its delayed roll-channel
command); the vane reads the true sideslip plus the configured bias and noise, from a stream of its own, so
that every other channel of the log is the one of a log without it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.logs import read_log
from uavtrack.experiments.fly.flights import (
    IDENTIFICATION_CHANNELS,
    FlightSetup,
    case_log,
    fly_wind_setting,
    truth_record,
)
from uavtrack.experiments.fly.plan_file import PACKAGED_PLANS, load_plan, parse_plan
from uavtrack.experiments.fly.runner import fly_config
from uavtrack.models.flight.sensors import SensorConfig
from uavtrack.models.ultrastick import INPUT_DELAY_STEPS, SAMPLE_TIME
from uavtrack.sim.fixed_wing.autopilot import identification_input
from uavtrack.sim.fixed_wing.plan import default_plan, plan_from_mapping
from uavtrack.sim.logs.flight_log import sensor_log

DEG = math.pi / 180.0
STEPS = 8  # record (200 Hz) steps per control sample (25 Hz)

# ------------------------------------------------------------------------------------------- plan keys


@pytest.mark.parametrize(("text", "key"), [
    ("identification_aileron_deg = 20.0", "identification_aileron_deg"),
    ("identification_rudder_deg = -1.0", "identification_rudder_deg"),
    ("identification_pulse_s = 0.0", "identification_pulse_s"),
    ("identification_pulse_s = 'long'", "identification_pulse_s"),
    ("identification_lead_s = -1.0", "identification_lead_s"),
    ("identification_gap_s = inf", "identification_gap_s"),
    ("identification_count = -1", "identification_count"),
    ("identification_count = 1.5", "identification_count"),
    ("identification_shape = 'sine'", "identification_shape"),
    ("[[waypoints]]\nnorth_m = 0.0\neast_m = -450.0\nidentification = 'yes'", "waypoints[0].identification"),
    ("[[waypoints]]\nnorth_m = 0.0\neast_m = -450.0\nidentification = true\ndoublets = true",
     "waypoints[0].identification"),
])
def test_bad_identification_keys_give_a_one_line_error_naming_the_key(text: str, key: str) -> None:
    with pytest.raises(InvalidValueError) as caught:
        parse_plan(text, source="bad.toml")
    message = str(caught.value)
    assert f"'{key}'" in message and message.startswith("plan file bad.toml:") and "\n" not in message


def test_the_identification_keys_default_off_and_round_trip() -> None:
    plan = default_plan()
    assert not plan.identifies and not any(w.identification for w in plan.waypoints)
    assert plan_from_mapping(plan.to_mapping()) == plan
    packaged = load_plan("identification")
    assert packaged.identifies and plan_from_mapping(packaged.to_mapping()) == packaged
    assert set(PACKAGED_PLANS) == {"default", "identification"}
    assert load_plan("default") == load_plan()


# -------------------------------------------------------------------------------------------- schedule


@pytest.mark.parametrize(("shape", "pulses"), [("3211", (3, -2, 1, -1)), ("doublet", (1, -1))])
def test_the_schedule_is_aileron_then_rudder_sequences_with_gaps(shape: str, pulses: tuple[int, ...]) -> None:
    plan = dataclasses.replace(default_plan(), identification_shape=shape, identification_pulse_s=0.4,
                               identification_aileron_deg=4.0, identification_rudder_deg=3.0,
                               identification_lead_s=2.0, identification_gap_s=3.0, identification_count=2)
    pulse, sequence = 0.4, 0.4 * sum(abs(n) for n in pulses)
    assert plan.identification_pulses == pulses and plan.identification_sequence_s == pytest.approx(sequence)
    assert plan.identification_duration_s == pytest.approx(2 * 2 * (sequence + 3.0))
    assert identification_input(1.99, plan) is None
    assert identification_input(2.0 + plan.identification_duration_s + 0.01, plan) is None
    for repeat in range(2):
        block = 2.0 + repeat * 2 * (sequence + 3.0)
        for surface, amplitude in ((0, 4.0), (1, 3.0)):
            start = block + surface * (sequence + 3.0)
            edge = 0.0
            for n in pulses:  # the middle of each pulse: that surface at +-A, the other at 0
                value = identification_input(start + edge + abs(n) * pulse / 2, plan)
                assert value is not None
                assert value[surface] == pytest.approx(math.copysign(amplitude, n) * DEG)
                assert value[1 - surface] == 0.0
                edge += abs(n) * pulse
            assert identification_input(start + sequence + 1.5, plan) == (0.0, 0.0)  # the quiet gap


# ------------------------------------------------------------------------------------------ the flight


@pytest.fixture(scope="module")
def flight():
    pytest.importorskip("jsbsim", reason="the nonlinear flight needs jsbsim (the [sim] extra)")
    plan = load_plan("identification")
    return fly_wind_setting(FlightSetup(plan=plan, seed=3), windy=False)


def _runs(values: np.ndarray) -> list[tuple[float, int]]:
    """``(value, length)`` of the runs of equal consecutive values."""
    edges = np.flatnonzero(np.diff(values) != 0.0) + 1
    bounds = [0, *edges.tolist(), values.size]
    return [(float(values[a]), b - a) for a, b in itertools.pairwise(bounds)]


def test_the_identification_plan_flies_to_completion_with_one_manoeuvre_per_leg(flight) -> None:
    plan = flight.plan
    assert flight.summary.completed, flight.summary.reason
    windows = flight.identification_windows()
    legs = [i for i, w in enumerate(plan.waypoints) if w.identification]
    assert len(windows) == len(legs) == 2
    for (start, end), leg in zip(windows, legs, strict=True):
        assert end - start == pytest.approx(plan.identification_duration_s, abs=SAMPLE_TIME + 1e-9)
        inside = (flight.t >= start) & (flight.t < end)
        assert np.all(flight.waypoint[inside] == leg) and np.all(flight.phase[inside] == flight.phase_names.index(
            "cruise"))
        # the aircraft stays in safe, near-linear flight: altitude within a few metres, bank and sideslip bounded
        height = -flight.pos_ned[inside, 2]
        assert np.ptp(height) < 6.0 and np.all(np.abs(flight.euler[inside, 0]) < 25 * DEG)
        assert np.all(np.abs(flight.beta[inside]) < 10 * DEG)
    assert np.all(flight.identification_input[~flight.identifying] == 0.0)
    events = flight.identification_events()
    assert list(events) == ["identification_start_1", "identification_end_1", "identification_start_2",
                            "identification_end_2"]


def test_the_logged_commands_hold_the_programmed_pulses_on_top_of_the_autopilot(flight) -> None:
    plan = flight.plan
    injected = flight.identification_input
    for j, (name, amplitude) in enumerate((("aileron", plan.identification_aileron_deg),
                                           ("rudder", plan.identification_rudder_deg))):
        values = injected[:, j]
        assert set(np.unique(np.round(values / DEG, 9))) == {-amplitude, 0.0, amplitude}
        # the sequence: per manoeuvre and repetition, pulses of +3T, -2T, +T, -T (T = 8 control samples)
        pulses = [(np.sign(v), n) for v, n in _runs(values) if v != 0.0]
        expected = [(math.copysign(1.0, k), abs(k) * round(plan.identification_pulse_s / SAMPLE_TIME) * STEPS)
                    for k in plan.identification_pulses] * (plan.identification_count * 2)
        assert [s for s, _ in pulses] == [s for s, _ in expected]
        assert all(abs(n - m) <= STEPS for (_, n), (_, m) in zip(pulses, expected, strict=True))
        # the command less the injected part is the autopilot's own: the trim plus the roll channel's
        # command of 5 control samples before
        command = flight.command(name)
        own = command - values
        delay = INPUT_DELAY_STEPS * STEPS
        airborne = np.flatnonzero(flight.phase == flight.phase_names.index("cruise"))
        airborne = airborne[airborne >= delay]
        trim = own[airborne] - flight.lateral_command[airborne - delay, j]
        np.testing.assert_allclose(trim, trim[0], atol=1e-12)
        assert np.max(np.abs(command[flight.identifying] - own[flight.identifying])) == pytest.approx(amplitude * DEG)


# ------------------------------------------------------------------------------------------------ vane


def test_the_vane_reads_the_true_sideslip_with_its_bias_and_noise(flight) -> None:
    config = SensorConfig(vane=True, vane_noise_deg=0.5, vane_bias_deg=0.5)
    log = case_log(flight, "N/B/NW", seed=4, sensors=config)
    assert log.air is not None and log.air.aos is not None and log.air.aos.shape == log.air.t.shape
    rows = np.searchsorted(flight.t, log.air.t)
    np.testing.assert_array_equal(flight.t[rows], log.air.t)
    airborne = ~flight.on_ground[rows]
    error = (log.air.aos - flight.beta[rows])[airborne]
    n = error.size
    sigma, bias = 0.5 * DEG, 0.5 * DEG
    assert n > 5000
    assert abs(error.mean() - bias) < 5 * sigma / math.sqrt(n)
    assert abs(error.std(ddof=1) / sigma - 1.0) < 5 / math.sqrt(2 * n)
    assert log.meta["vane"]["sigma_rad"] == pytest.approx(sigma) and log.meta["vane"]["bias_rad"] == pytest.approx(bias)
    assert log.meta["noise_streams"][-1] == "vane"
    # no bias in an NB case, and neither bias nor noise in NN
    unbiased = case_log(flight, "N/NB/NW", seed=4, sensors=config)
    assert abs(np.mean((unbiased.air.aos - flight.beta[rows])[airborne])) < 5 * sigma / math.sqrt(n)
    exact = case_log(flight, "NN/NB/NW", seed=4, sensors=config)
    np.testing.assert_array_equal(exact.air.aos, flight.beta[rows])


def _channels(log) -> dict[str, np.ndarray]:
    out = {"imu.gyro": log.imu.gyro, "imu.accel": log.imu.accel, "mag": log.mag.field, "gps.lat": log.gps.lat_deg,
           "gps.lon": log.gps.lon_deg, "gps.alt": log.gps.alt_m, "gps.vel": log.gps.vel_ned, "air.speed": log.air.speed,
           "throttle": log.throttle.value, "truth.q": log.truth.q_wxyz}
    out |= {f"extras.{name}": channel.value for name, channel in log.extras.items()}
    return out


@pytest.mark.parametrize("case", ["N/B/NW", "N/NB/NW"])
def test_the_vane_leaves_every_other_channel_bit_for_bit(flight, case: str) -> None:
    without = case_log(flight, case, seed=4, sensors=SensorConfig())
    with_vane = case_log(flight, case, seed=4, sensors=SensorConfig(vane=True))
    assert without.air.aos is None and "vane" not in without.meta and "vane" not in without.meta["sensor_config"]
    before, after = _channels(without), _channels(with_vane)
    assert set(before) == set(after)
    for name, values in before.items():
        np.testing.assert_array_equal(after[name], values, err_msg=name)
    assert without.events == with_vane.events and without.meta["applied_sigmas"] == with_vane.meta["applied_sigmas"]


def test_the_log_marks_the_manoeuvre_and_carries_the_injected_inputs(flight) -> None:
    log = case_log(flight, "N/B/NW", seed=0, sensors=SensorConfig(vane=True))
    for name, value in flight.identification_events().items():
        assert log.events[name] == value
    for j, name in enumerate(IDENTIFICATION_CHANNELS):
        np.testing.assert_array_equal(log.extras[name].value, flight.identification_input[:, j])
    np.testing.assert_array_equal(log.extras["command_aileron"].value, flight.command("aileron"))
    np.testing.assert_array_equal(log.extras["command_rudder"].value, flight.command("rudder"))
    assert "identification_aileron_rad" in log.meta["notes"] and "air.aos" in log.meta["notes"]


def test_a_plan_with_identification_turns_the_vane_on_and_the_default_does_not() -> None:
    assert fly_config(plan="identification").setup().sensors.vane
    assert not fly_config().setup().sensors.vane


def test_fly_plan_identification_writes_the_vane_and_the_events(tmp_path) -> None:
    pytest.importorskip("jsbsim", reason="the nonlinear flight needs jsbsim (the [sim] extra)")
    result = CliRunner().invoke(app, ["fly", "--plan", "identification", "--case", "N/B/NW", "--no-figures",
                                      "--quiet", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    log = read_log(tmp_path / "log_N-B-NW.npz")
    assert log.air.aos is not None and np.all(np.isfinite(log.air.aos))
    assert {"identification_start_1", "identification_end_2"} <= set(log.events)
    assert set(IDENTIFICATION_CHANNELS) <= set(log.extras)


@pytest.mark.parametrize(("changes", "message"), [
    ({"vane": 1}, "SensorConfig.vane must be a bool"),
    ({"vane_noise_deg": -0.1}, "SensorConfig.vane_noise_deg must be a standard deviation >= 0"),
    ({"vane_bias_deg": 20.0}, "SensorConfig.vane_bias_deg must lie within [-10, 10] deg"),
    ({"vane_bias_deg": math.nan}, "SensorConfig.vane_bias_deg"),
])
def test_bad_vane_settings_name_themselves(changes, message) -> None:
    with pytest.raises(InvalidValueError) as caught:
        SensorConfig(**changes)
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_the_vane_needs_the_true_sideslip_and_round_trips_its_config(flight) -> None:
    with pytest.raises(InvalidValueError, match=r"FlightTruthRecord\.beta"):
        sensor_log(truth_record(flight), noise=True, bias=True, wind=False, seed=0, config=SensorConfig(vane=True))
    config = SensorConfig(vane=True, vane_noise_deg=0.3, vane_bias_deg=-0.2)
    assert SensorConfig(**config.to_json()) == config
    assert set(SensorConfig().to_json()) == set(config.to_json()) - {"vane", "vane_noise_deg", "vane_bias_deg"}
