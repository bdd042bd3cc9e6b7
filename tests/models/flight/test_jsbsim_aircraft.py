"""The JSBSim Ultrastick 25e: ground handling, trim, wind, determinism and bad input.

Checks from docs/theory/nonlinear-flight.md (aircraft definition, sensors and environment) with bounds from
physics: the accelerometer of an aircraft at rest reads -g in body axes, a full-throttle roll must
exceed the 0.32 g take-off threshold, a trimmed aircraft keeps its altitude.
"""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from uavtrack.conventions import DEG, STANDARD_GRAVITY
from uavtrack.errors import DimensionError, InvalidValueError, TrimError

pytest.importorskip("jsbsim")

from uavtrack.models.flight import (
    ACTUATOR_DAMPING,
    ACTUATOR_NATURAL_FREQUENCY,
    SURFACE_LIMITS_RAD,
    JSBSimAircraft,
    SurfaceActuators,
    Turbulence,
    aircraft_paths,
)

TAKE_OFF_THRESHOLD = 0.32 * STANDARD_GRAVITY
"""Specific force f_x of the take-off roll detection (thesis Table 4.1; docs/theory/attitude-filters.md)."""


def _raises(error: type[Exception], message: str):
    return pytest.raises(error, match=re.escape(message))


def _heading(state) -> float:
    return float((state.euler[2] + np.pi) % (2.0 * np.pi) - np.pi)


@pytest.fixture(scope="module")
def standing():
    return JSBSimAircraft().state()


@pytest.fixture(scope="module")
def trimmed():
    aircraft = JSBSimAircraft()
    trim = aircraft.reset_trimmed(airspeed_mps=17.0, altitude_m=100.0)
    return aircraft, trim


def test_packaged_definition_is_found():
    root, aircraft, engine = aircraft_paths()
    assert (aircraft / "ultrastick25e" / "ultrastick25e.xml").is_file()
    assert sorted(p.name for p in engine.glob("*.xml")) == ["ultrastick25e_motor.xml", "ultrastick25e_prop.xml"]
    assert aircraft.relative_to(root) and engine.relative_to(root)


def test_import_without_jsbsim_and_clear_error():
    code = (
        "import sys; sys.modules['jsbsim'] = None\n"
        "import uavtrack.models.flight as f\n"
        "try:\n    f.JSBSimAircraft()\nexcept ImportError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert "install uavtrack[sim]" in out


def test_construction_is_silent(capfd):
    JSBSimAircraft().reset_trimmed()
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == ""


def test_stands_nose_up_at_rest_on_three_wheels(standing):
    assert 8.0 * DEG <= standing.euler[1] <= 11.0 * DEG
    assert abs(standing.euler[0]) < 0.1 * DEG
    assert standing.wheels_on_ground == (True, True, True)
    assert not standing.airframe_contact
    assert np.linalg.norm(standing.vel_ned) < 1e-3
    assert np.linalg.norm(standing.omega_body) < 1e-4
    assert standing.t == 0.0
    assert np.allclose(standing.pos_ned[:2], 0.0, atol=0.01)


def test_standing_accelerometer_reads_minus_gravity(standing):
    theta = standing.euler[1]
    expected = STANDARD_GRAVITY * np.array([np.sin(theta), 0.0, -np.cos(theta)])
    assert np.allclose(standing.specific_force_body, expected, atol=0.02 * STANDARD_GRAVITY)


def test_quaternion_matches_euler(standing):
    from uavtrack.conventions import quaternion_to_euler

    assert np.allclose(np.unwrap(quaternion_to_euler(standing.q_wxyz)), np.unwrap(standing.euler), atol=1e-9)


def test_full_throttle_roll_exceeds_take_off_threshold_and_lifts_off():
    aircraft = JSBSimAircraft()
    aircraft.command(0.0, 0.0, 0.0, 1.0)
    fx, headings = [], []
    for _ in range(300):  # 1.5 s, tail wheel still on the ground
        aircraft.step()
        state = aircraft.state()
        fx.append(state.specific_force_body[0])
        headings.append(_heading(state))
    assert np.mean(fx[100:]) > TAKE_OFF_THRESHOLD
    assert max(abs(h) for h in headings) < 1.0 * DEG  # tail-down part of the roll: straight
    assert all(aircraft.state().wheels_on_ground)
    lifted = False
    for _ in range(600):
        state = aircraft.state()
        pull = -0.15 if state.airspeed_mps > 13.0 else 0.0
        aircraft.command(0.0, pull, float(np.clip(3.0 * _heading(state), -0.17, 0.17)), 1.0)
        aircraft.step()
        if not any(aircraft.state().wheels_on_ground):
            lifted = True
            break
    assert lifted
    assert not aircraft.state().airframe_contact


def test_rudder_steers_on_the_ground_in_package_sign():
    yaw_rates = {}
    for rudder in (0.1, -0.1):
        aircraft = JSBSimAircraft()
        aircraft.command(0.0, 0.0, rudder, 0.5)
        aircraft.step(400)
        yaw_rates[rudder] = aircraft.state().omega_body[2]
    assert yaw_rates[0.1] < 0.0 < yaw_rates[-0.1]  # delta_r > 0 (trailing edge left) yaws left


def test_brakes_stop_the_roll_without_nosing_over():
    aircraft = JSBSimAircraft()
    aircraft.command(0.0, 0.0, 0.0, 1.0)
    aircraft.step(200)
    assert np.linalg.norm(aircraft.state().vel_ned) > 1.0
    aircraft.command(0.0, 0.0, 0.0, 0.0, brake=1.0)
    aircraft.step(800)
    state = aircraft.state()
    assert np.linalg.norm(state.vel_ned) < 0.05
    assert state.wheels_on_ground == (True, True, True)
    assert not state.airframe_contact


def test_trim_at_17_mps(trimmed):
    aircraft, trim = trimmed
    assert 0.3 < trim.throttle < 0.9
    assert 0.0 < trim.alpha_rad < 8.0 * DEG
    limits = np.asarray(SURFACE_LIMITS_RAD)
    surfaces = np.array([trim.aileron_rad, trim.elevator_rad, trim.rudder_rad])
    assert np.all(np.abs(surfaces) < 0.5 * limits)
    state = aircraft.state()
    assert state.airspeed_mps == pytest.approx(17.0, abs=0.01)
    assert np.allclose(state.surfaces_rad, surfaces)
    assert state.throttle == pytest.approx(trim.throttle)
    assert -state.pos_ned[2] == pytest.approx(100.0, abs=0.1)


def test_trimmed_level_flight_holds_for_5_s():
    aircraft = JSBSimAircraft()
    aircraft.reset_trimmed(airspeed_mps=17.0, altitude_m=100.0, heading_rad=0.5)
    start = aircraft.state()
    aircraft.step(1000)
    end = aircraft.state()
    assert end.t == pytest.approx(5.0)
    assert abs(end.pos_ned[2] - start.pos_ned[2]) < 2.0
    assert abs(end.airspeed_mps - 17.0) < 0.5
    assert abs(_heading(end) - 0.5) < 2.0 * DEG
    assert np.hypot(*end.pos_ned[:2]) == pytest.approx(85.0, rel=0.02)
    assert not any(end.wheels_on_ground)


def test_trim_fails_beyond_the_motor():
    with _raises(TrimError, "JSBSim found no level trim at airspeed 30.0 m/s"):
        JSBSimAircraft().reset_trimmed(airspeed_mps=30.0)


def test_wind_is_applied_to_airspeed_not_ground_speed():
    wind = np.array([0.0, -5.0, 0.0])
    aircraft = JSBSimAircraft(wind_ned=wind)
    standing = aircraft.state()
    assert standing.airspeed_mps == pytest.approx(5.0, rel=0.01)
    assert np.linalg.norm(standing.vel_ned) < 1e-3
    aircraft.reset_trimmed(airspeed_mps=17.0)
    state = aircraft.state()
    air_ned = state.vel_ned - wind
    assert np.linalg.norm(air_ned) == pytest.approx(17.0, rel=0.01)
    assert state.airspeed_mps == pytest.approx(17.0, abs=0.01)
    new_wind = np.array([3.0, 0.0, 0.0])
    aircraft.set_wind(new_wind)
    aircraft.step()
    assert np.allclose(aircraft.wind_ned, new_wind)
    assert aircraft.get_property("atmosphere/wind-north-fps") * 0.3048 == pytest.approx(3.0)
    # the ground velocity cannot change in one step, the air velocity jumps by the change of wind
    assert aircraft.state().airspeed_mps == pytest.approx(np.linalg.norm(state.vel_ned - new_wind), rel=0.01)


def _fly(seed: int, turbulence: Turbulence | None) -> np.ndarray:
    aircraft = JSBSimAircraft(seed=seed, turbulence=turbulence)
    aircraft.reset_trimmed()
    aircraft.command(0.05, -0.07, 0.0, 0.6)
    aircraft.step(400)
    state = aircraft.state()
    return np.concatenate([state.pos_ned, state.vel_ned, state.euler, state.omega_body, state.specific_force_body])


def test_same_seed_same_flight_and_turbulence_uses_the_seed():
    turbulence = Turbulence(kind="milspec", severity=3, windspeed_at_20ft_mps=6.0)
    first = _fly(7, turbulence)
    assert np.array_equal(first, _fly(7, turbulence))
    assert not np.array_equal(first, _fly(8, turbulence))
    assert not np.array_equal(first, _fly(7, None))


def test_actuator_step_matches_second_order_response():
    dt = 1.0 / 200.0
    actuators = SurfaceActuators(dt=dt, limits=SURFACE_LIMITS_RAD)
    actuators.set_command(np.array([0.1, 0.1, 0.1]))
    wn, zeta = ACTUATOR_NATURAL_FREQUENCY, ACTUATOR_DAMPING
    wd = wn * np.sqrt(1.0 - zeta**2)
    for k in range(1, 61):
        actuators.advance()
        t = k * dt
        exact = 0.1 * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t)))
        assert np.allclose(actuators.positions, exact, atol=1e-12)


def test_commands_saturate_at_the_surface_limits():
    aircraft = JSBSimAircraft()
    aircraft.command(1.0, -1.0, 1.0, 0.0)
    aircraft.step(400)
    surfaces = aircraft.state().surfaces_rad
    assert np.allclose(np.abs(surfaces), SURFACE_LIMITS_RAD, rtol=1e-6)
    assert np.sign(surfaces).tolist() == [1.0, -1.0, 1.0]


def test_time_counts_steps():
    aircraft = JSBSimAircraft()
    aircraft.step(10)
    assert aircraft.time == pytest.approx(10 * aircraft.dt)


# --- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("dt", [0.0, -0.005, 0.05, float("nan"), "fast"])
def test_bad_dt(dt):
    with _raises(InvalidValueError, f"dt must be a finite number in (0, 0.01] s; got {dt!r}"):
        JSBSimAircraft(dt=dt)


@pytest.mark.parametrize("airspeed", [5.0, 40.0, float("inf")])
def test_bad_airspeed(airspeed):
    aircraft = JSBSimAircraft()
    with _raises(InvalidValueError, f"airspeed_mps must be a finite number in [12.0, 30.0] m/s; got {airspeed!r}"):
        aircraft.reset_trimmed(airspeed_mps=airspeed)


def test_bad_altitude_and_heading():
    aircraft = JSBSimAircraft()
    with _raises(InvalidValueError, "altitude_m must be a finite number in [5.0, 3000.0] m"):
        aircraft.reset_trimmed(altitude_m=1.0)
    with _raises(InvalidValueError, "heading_rad must be a finite number (rad); got nan"):
        aircraft.reset_on_runway(float("nan"))


def test_bad_wind_shape_and_values():
    with _raises(DimensionError, "wind_ned must be (3,) (north, east, down) in m/s; got shape (2,)"):
        JSBSimAircraft(wind_ned=(1.0, 2.0))
    aircraft = JSBSimAircraft()
    with _raises(DimensionError, "wind_ned must be (3,) (north, east, down) in m/s; got shape (3, 1)"):
        aircraft.set_wind([[1.0], [2.0], [3.0]])
    with _raises(InvalidValueError, "wind_ned must have only finite entries; entry (1,) is nan"):
        aircraft.set_wind([0.0, float("nan"), 0.0])


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ((float("nan"), 0.0, 0.0, 0.5), "aileron_rad must be a finite number (rad); got nan"),
        ((0.0, float("inf"), 0.0, 0.5), "elevator_rad must be a finite number (rad); got inf"),
        ((0.0, 0.0, None, 0.5), "rudder_rad must be a finite number (rad); got None"),
        ((0.0, 0.0, 0.0, float("nan")), "throttle must be a finite number in [0.0, 1.0]; got nan"),
        ((0.0, 0.0, 0.0, 1.5), "throttle must be a finite number in [0.0, 1.0]; got 1.5"),
        ((0.0, 0.0, 0.0, 0.5, -0.1), "brake must be a finite number in [0.0, 1.0]; got -0.1"),
    ],
)
def test_bad_commands(arguments, message):
    aircraft = JSBSimAircraft()
    with pytest.raises(InvalidValueError, match=re.escape(message)):
        aircraft.command(*arguments)


def test_bad_steps_seed_origin_turbulence_property():
    aircraft = JSBSimAircraft()
    with _raises(InvalidValueError, "n must be a whole number >= 1; got 0"):
        aircraft.step(0)
    with _raises(InvalidValueError, "seed must be a whole number >= 0; got -1"):
        JSBSimAircraft(seed=-1)
    with _raises(InvalidValueError, "seed must be a whole number in [0, 2147483647]; got 2147483648"):
        JSBSimAircraft(seed=2**31)
    with _raises(InvalidValueError, "origin_lat_deg must be a finite number in [-89.0, 89.0] deg"):
        JSBSimAircraft(origin_lat_deg=95.0)
    with _raises(InvalidValueError, "turbulence must be a Turbulence or None; got 'milspec'"):
        JSBSimAircraft(turbulence="milspec")  # type: ignore[arg-type]
    with _raises(InvalidValueError, "turbulence severity must be a whole number in [1, 7]; got 9"):
        Turbulence(severity=9)
    with _raises(InvalidValueError, "turbulence kind must be one of ('milspec', 'tustin'); got 'dryden'"):
        Turbulence(kind="dryden")  # type: ignore[arg-type]
    with _raises(InvalidValueError, "name must be a JSBSim property of the aircraft; got 'no/such'"):
        aircraft.get_property("no/such")
