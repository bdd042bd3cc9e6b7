"""Guidance geometry, the longitudinal loops and the roll channel's delay on simple cases."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from uavtrack.conventions import DEG, STANDARD_GRAVITY
from uavtrack.errors import InvalidValueError
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.ultrastick import INPUT_LIMITS
from uavtrack.sim.fixed_wing.autopilot import doublet_reference
from uavtrack.sim.fixed_wing.guidance import l1_roll_command, leg_geometry, wrap_angle
from uavtrack.sim.fixed_wing.lateral import LateralChannel
from uavtrack.sim.fixed_wing.loops import (
    LongitudinalGains,
    LongitudinalMemory,
    LongitudinalTrim,
    longitudinal_step,
    pi_step,
)
from uavtrack.sim.fixed_wing.plan import default_plan

MAX_BANK = 30.0 * DEG


def roll(position, velocity, start, end, heading=0.0):  # type: ignore[no-untyped-def]
    return l1_roll_command(position, velocity, heading, start, end, l1_distance=45.0, max_bank=MAX_BANK)


def test_leg_geometry_signs() -> None:
    leg = leg_geometry((10.0, 5.0), (0.0, 0.0), (100.0, 0.0))
    assert leg.along_m == pytest.approx(10.0) and leg.cross_m == pytest.approx(5.0)  # east of a northbound leg: right
    assert leg.length_m == pytest.approx(100.0)
    with pytest.raises(InvalidValueError, match="distinct start and end"):
        leg_geometry((0.0, 0.0), (1.0, 1.0), (1.0, 1.0))


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_roll_command_turns_towards_the_leg(side: float) -> None:
    # flying north, leg parallel 60 m to the east (side = 1) or west: bank towards it
    phi = roll((0.0, 0.0), (17.0, 0.0), (0.0, 60.0 * side), (500.0, 60.0 * side))
    assert np.sign(phi) == side and abs(phi) > 5 * DEG


@pytest.mark.parametrize("bearing_deg", [20.0, 60.0, 120.0, 179.0, -30.0, -90.0, -170.0])
def test_roll_command_sign_towards_a_waypoint_and_bounded(bearing_deg: float) -> None:
    bearing = math.radians(bearing_deg)
    target = (300.0 * math.cos(bearing), 300.0 * math.sin(bearing))
    phi = roll((0.0, 0.0), (17.0, 0.0), (0.0, 0.0), target)
    assert np.sign(phi) == np.sign(bearing_deg)
    assert abs(phi) <= MAX_BANK + 1e-12


def test_roll_command_zero_on_the_leg_and_low_speed_uses_heading() -> None:
    assert roll((50.0, 0.0), (17.0, 0.0), (0.0, 0.0), (500.0, 0.0)) == pytest.approx(0.0, abs=1e-12)
    # at rest, heading east, leg to the north: turn left
    assert roll((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (500.0, 0.0), heading=math.pi / 2) < 0


def test_l1_guidance_captures_a_line_on_a_kinematic_aircraft() -> None:
    position, heading, phi, dt, speed = np.array([0.0, 80.0]), 0.3, 0.0, 0.04, 17.0
    for _ in range(int(60 / dt)):
        velocity = (speed * math.cos(heading), speed * math.sin(heading))
        ref = roll(tuple(position), velocity, (0.0, 0.0), (5000.0, 0.0), heading)
        phi += (ref - phi) * dt / 0.4
        heading += STANDARD_GRAVITY * math.tan(phi) / speed * dt
        position = position + np.array(velocity) * dt
    assert abs(position[1]) < 1.0 and abs(wrap_angle(heading)) < 2 * DEG


def test_kinematic_default_route_passes_every_waypoint() -> None:
    plan = default_plan()
    position, heading, phi, dt, speed = np.zeros(2), 0.0, 0.0, 0.04, plan.cruise_speed_mps
    start, passed = (0.0, 0.0), 0
    for waypoint in plan.waypoints:
        for _ in range(int(200 / dt)):
            velocity = (speed * math.cos(heading), speed * math.sin(heading))
            ref = roll(tuple(position), velocity, start, waypoint.position, heading)
            phi += (ref - phi) * dt / 0.5
            heading += STANDARD_GRAVITY * math.tan(phi) / speed * dt
            position = position + np.array(velocity) * dt
            if math.dist(position, waypoint.position) <= waypoint.radius_m:
                passed += 1
                break
        start = waypoint.position
    assert passed == len(plan.waypoints)


def test_doublet_schedule() -> None:
    plan = default_plan()
    A, hold, gap, lead = (plan.doublet_amplitude_deg * DEG, plan.doublet_hold_s, plan.doublet_gap_s,
                          plan.doublet_lead_s)
    assert doublet_reference(0.5 * lead, plan) is None
    assert doublet_reference(lead + 0.5 * hold, plan) == pytest.approx(A)
    assert doublet_reference(lead + 1.5 * hold, plan) == pytest.approx(-A)
    assert doublet_reference(lead + 2.0 * hold + 0.5 * gap, plan) is None
    assert doublet_reference(lead + gap + 2 * hold + 0.5 * hold, plan) == pytest.approx(A)
    assert doublet_reference(lead + gap + 4 * hold + 1.0, plan) is None


def test_pi_step_conditional_integration() -> None:
    kwargs = {"kp": 1.0, "ki": 1.0, "dt": 0.1, "offset": 0.0, "low": -1.0, "high": 1.0, "integral_limit": 0.5}
    out, integral, saturated = pi_step(0.2, 2.0, **kwargs)  # type: ignore[arg-type]
    assert out == 1.0 and saturated and integral == 0.2  # no integration further into the limit
    out, integral, saturated = pi_step(0.2, -0.1, **kwargs)  # type: ignore[arg-type]
    assert not saturated and integral == pytest.approx(0.19)
    _, integral, _ = pi_step(0.49, 0.5, **{**kwargs, "low": -10.0, "high": 10.0})  # type: ignore[arg-type]
    assert integral == 0.5  # bounded


def test_longitudinal_loops_hold_altitude_and_speed_on_a_simple_model() -> None:
    """Pitch short period (10 rad/s), flight path and speed of a point mass about a trim point."""
    gains, trim, dt = LongitudinalGains(), LongitudinalTrim(theta=0.05, elevator=-0.1, throttle=0.55), 0.04
    memory = LongitudinalMemory()
    theta, q, h, speed, dist = trim.theta, 0.0, 60.0, 15.0, 0.02  # start low, slow, with a pitch-moment offset
    substeps = 8
    history = []
    for _step in range(int(80 / dt)):
        command, memory = longitudinal_step(
            gains, trim, memory, dt=dt, altitude=h, climb_rate=speed * (theta - trim.theta), theta=theta, q=q,
            airspeed=speed, altitude_ref=70.0, speed_ref=17.0, max_climb=2.5, max_sink=1.5)
        for _ in range(substeps):
            h_dt = dt / substeps
            # elevator trailing edge down (> 0) pitches the nose down
            q_dot = -100.0 * (theta - trim.theta) - 14.0 * q - 120.0 * (command.elevator - trim.elevator) + dist
            theta, q = theta + q * h_dt, q + q_dot * h_dt
            gamma = theta - trim.theta
            speed += (3.0 * (command.throttle - trim.throttle) - STANDARD_GRAVITY * gamma
                      - 0.08 * (speed - 17.0)) * h_dt
            h += speed * gamma * h_dt
        history.append((h, speed, command.hdot_ref, memory.climb_integral, memory.speed_integral))
    hist = np.array(history)
    assert abs(hist[-1, 0] - 70.0) < 0.2 and abs(hist[-1, 1] - 17.0) < 0.2
    assert np.max(hist[:, 2]) <= 2.5 + 1e-12  # climb rate bounded
    limit_theta = gains.integrator_limit_fraction * 0.5 * (gains.theta_max - gains.theta_min)
    assert np.max(np.abs(hist[-250:, 3])) < limit_theta and np.max(np.abs(hist[-250:, 4])) < 0.5 * 0.6


class _Ramp:
    """A stand-in lateral controller: demands ``(k, -2k)`` degrees at sample ``k``."""

    name = "ramp"
    state_dim = 1

    def initial_memory(self, batch_shape=()):  # type: ignore[no-untyped-def]
        return np.zeros((*batch_shape, 1))

    def step(self, memory, measurement, ref_now, ref_next):  # type: ignore[no-untyped-def]
        k = memory[..., 0]
        return np.stack([k * DEG, -2 * k * DEG], axis=-1), memory + 1.0


def test_lateral_channel_delays_and_saturates() -> None:
    channel = LateralChannel(_Ramp())
    memory = channel.initial_memory((0.5, -0.5))
    applied, commands, flags = [], [], []
    for _ in range(12):
        out, memory = channel.step(memory, 0.0, 0.0, 0.0, 0.0, 0.0)
        applied.append(out.applied)
        commands.append(out.command)
        flags.append(out.saturated)
    applied_a, commands_a = np.array(applied), np.array(commands)
    assert np.allclose(applied_a[:5], [0.5, -0.5])  # the buffer starts with the surfaces' commands
    assert np.allclose(applied_a[5:], commands_a[:-5])  # five samples (0.2 s) late
    assert np.all(np.abs(commands_a) <= INPUT_LIMITS + 1e-15)
    assert np.array(flags)[6, 1] and not np.array(flags)[4, 1]  # rudder demand -12 deg > 10 deg limit at k = 6
    with pytest.raises(InvalidValueError, match="Controller protocol"):
        LateralChannel(object())  # type: ignore[arg-type]


class _ArrayOnly:
    """The LQ tracker seen only through the array protocol (no ``affine_step``)."""

    def __init__(self, controller: Any) -> None:
        self._controller = controller
        self.name = controller.name
        self.state_dim = controller.state_dim

    def initial_memory(self, batch_shape=()):  # type: ignore[no-untyped-def]
        return self._controller.initial_memory(batch_shape)

    def step(self, memory, measurement, ref_now, ref_next):  # type: ignore[no-untyped-def]
        return self._controller.step(memory, measurement, ref_now, ref_next)


def test_lateral_channel_float_path_flies_as_the_array_path() -> None:
    """The LQ tracker stepped on floats (``affine_step``) and through its array ``step``: the same samples."""
    controller = CONFIGS["lq-tracker"]().controller()
    fast, reference = LateralChannel(controller, trim=(0.01, -0.02)), LateralChannel(_ArrayOnly(controller),
                                                                                      trim=(0.01, -0.02))
    assert fast._affine is not None and reference._affine is None
    rng = np.random.default_rng(5)
    memory_fast = memory_reference = fast.initial_memory((0.03, 0.0))
    saturated = False
    for k in range(300):
        phi_ref = 30.0 * DEG if (k // 50) % 2 == 0 else -30.0 * DEG  # doublets that saturate the surfaces
        p, r, phi = rng.normal(scale=(0.3, 0.2, 0.3)).tolist()
        out_fast, memory_fast = fast.step(memory_reference, p, r, phi, phi_ref, phi_ref)
        out_reference, memory_reference = reference.step(memory_reference, p, r, phi, phi_ref, phi_ref)
        assert np.allclose(out_fast.applied, out_reference.applied, rtol=0.0, atol=1e-12)
        assert np.allclose(out_fast.command, out_reference.command, rtol=0.0, atol=1e-12)
        assert out_fast.saturated == out_reference.saturated
        assert np.allclose(memory_fast.controller, memory_reference.controller, rtol=0.0, atol=1e-11)
        assert memory_fast.buffer[:-1] == memory_reference.buffer[:-1]
        saturated = saturated or any(out_fast.saturated)
    assert saturated


def test_lateral_channel_refuses_bad_limits_and_commands() -> None:
    with pytest.raises(InvalidValueError, match=r"limits must be two positive bounds .* got \[0.1, 0.0\]"):
        LateralChannel(_Ramp(), limits=[0.1, 0.0])  # type: ignore[arg-type]

    class _Three(_Ramp):
        def step(self, memory, measurement, ref_now, ref_next):  # type: ignore[no-untyped-def]
            return np.zeros(3), memory

    channel = LateralChannel(_Three())
    with pytest.raises(InvalidValueError, match=r"must return 2 commands .* got 3"):
        channel.step(channel.initial_memory(), 0.0, 0.0, 0.0, 0.0, 0.0)
