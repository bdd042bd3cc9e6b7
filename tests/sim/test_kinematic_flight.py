"""The kinematic flight generator (docs/theory/attitude-filters.md): physics of the sensor streams, the profiles,
errors.

The checks are independent of the generator's formulas: numerical derivatives of the truth, integration of
the gyro, the mode-1 initialization formulas (thesis eq. 4.4), and the textbook coordinated turn.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from uavtrack.conventions import (
    DEG,
    STANDARD_GRAVITY,
    euler_to_quaternion,
    quaternion_multiply,
    quaternion_to_euler,
    rotation_body_to_ned,
    wrap_angle,
)
from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.estimation.logs.types import FlightLog
from uavtrack.sim.logs import kinematic_profiles as kp
from uavtrack.sim.logs.kinematic_flight import (
    AIR_BLEND_S,
    DEFAULT_FIELD_NED,
    GPS_ORIGIN,
    KinematicProfile,
    SensorNoise,
    coordinated_turn,
    generate_log,
    ground_rotation_test,
    still,
    thesis_flight,
)

G = STANDARD_GRAVITY
BIAS_B = (0.010, 0.008, 0.011)  # the thesis' B case (Sec. 4.4.1)
WIND_W = 6.0 * np.array([np.cos(97.0 * DEG), np.sin(97.0 * DEG), 0.0])  # 6 m/s from 277°, toward 97°


# --- helpers (independent of the generator) --------------------------------------------------------


def _conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _angle_between(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] of q1* ⊗ q2."""
    d = quaternion_multiply(_conj(q1), q2)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def _exact_rotation(rate: np.ndarray, dt: float) -> np.ndarray:
    angle = float(np.linalg.norm(rate)) * dt
    if angle == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    axis = rate / np.linalg.norm(rate)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def _integrate_midpoint(t: np.ndarray, gyro: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Exact rotation per step at the mean of the two rate samples (second order)."""
    q = [q0]
    for k in range(t.size - 1):
        q.append(quaternion_multiply(q[-1], _exact_rotation(0.5 * (gyro[k] + gyro[k + 1]), t[k + 1] - t[k])))
    return np.array(q)


def _integrate_rk4(t: np.ndarray, gyro: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """RK4 on q̇ = ½ q ⊗ (0, ω), the mid-step rate from the 4-point cubic interpolation (uniform steps)."""

    def qdot(q: np.ndarray, w: np.ndarray) -> np.ndarray:
        return 0.5 * quaternion_multiply(q, np.concatenate([[0.0], w]))

    q = [q0]
    n = t.size
    for k in range(n - 1):
        h = t[k + 1] - t[k]
        mid = (
            (-gyro[k - 1] + 9 * gyro[k] + 9 * gyro[k + 1] - gyro[k + 2]) / 16
            if 1 <= k <= n - 3
            else 0.5 * (gyro[k] + gyro[k + 1])
        )
        k1 = qdot(q[-1], gyro[k])
        k2 = qdot(q[-1] + 0.5 * h * k1, mid)
        k3 = qdot(q[-1] + 0.5 * h * k2, mid)
        k4 = qdot(q[-1] + h * k3, gyro[k + 1])
        step = q[-1] + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q.append(step / np.linalg.norm(step))
    return np.array(q)


def _derivative(x: np.ndarray, dt: float) -> np.ndarray:
    """Fourth-order central difference; the result covers samples 2 .. N-3."""
    return (-x[4:] + 8 * x[3:-1] - 8 * x[1:-3] + x[:-4]) / (12 * dt)


def _window(log: FlightLog, start: float, end: float) -> np.ndarray:
    return (log.imu.t >= start) & (log.imu.t <= end)


def _pure_air(log: FlightLog) -> np.ndarray:
    """Airborne samples after the ground-to-air blend and before the air-to-ground blend."""
    return _window(log, log.events["liftoff"] + AIR_BLEND_S, log.events["touchdown"] - AIR_BLEND_S)


# --- fixtures ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def flight() -> KinematicProfile:
    return thesis_flight()


@pytest.fixture(scope="module")
def clean(flight: KinematicProfile) -> FlightLog:
    return generate_log(flight)


@pytest.fixture(scope="module")
def windy(flight: KinematicProfile) -> FlightLog:
    return generate_log(flight, wind_ned=WIND_W, pitot_scale=1.05)


@pytest.fixture(scope="module")
def turn() -> KinematicProfile:
    return coordinated_turn(bank_deg=30.0, airspeed=17.0, duration=120.0)


# --- the accelerometer, gyro and magnetometer -----------------------------------------------------


def test_at_rest_and_level_the_accelerometer_reads_minus_g():
    log = generate_log(still(30.0, (0.0, 0.0, 1.0)))
    np.testing.assert_allclose(log.imu.accel, np.tile([0.0, 0.0, -G], (log.imu.t.size, 1)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(log.imu.gyro, 0.0, atol=1e-12)
    np.testing.assert_allclose(log.gps.vel_ned, 0.0, atol=1e-12)
    np.testing.assert_allclose(log.truth.pos_ned, 0.0, atol=1e-12)
    np.testing.assert_allclose(log.air.speed, 0.0, atol=1e-12)
    assert "liftoff" not in log.events and log.meta["reader"] == "kinematic"


def test_a_taildragger_at_rest_reads_g_sin_theta_forward():
    # docs/theory/nonlinear-flight.md: standing on the runway the accelerometer reads (g sin θ, 0, −g cos θ)
    log = generate_log(ground_rotation_test(pitch_deg=10.0))
    still_samples = log.imu.t < 15.0
    expected = [G * np.sin(10 * DEG), 0.0, -G * np.cos(10 * DEG)]
    np.testing.assert_allclose(log.imu.accel[still_samples], np.tile(expected, (still_samples.sum(), 1)), atol=1e-9)


def test_steady_coordinated_turn_specific_force_and_rates(turn: KinematicProfile):
    log = generate_log(turn)
    phi = 30.0 * DEG
    steady = log.imu.t > turn.phases["steady_turn_start"] + 1.0
    # textbook: the load factor 1/cos φ along body z, no lateral force
    load = np.tile([0.0, 0.0, -G / np.cos(phi)], (steady.sum(), 1))
    np.testing.assert_allclose(log.imu.accel[steady], load, atol=1e-6)
    psi_dot = G * np.tan(phi) / 17.0
    expected_rates = [0.0, psi_dot * np.sin(phi), psi_dot * np.cos(phi)]
    np.testing.assert_allclose(log.imu.gyro[steady], np.tile(expected_rates, (steady.sum(), 1)), atol=1e-6)
    # the airspeed-corrected accelerometer sign check: normalize(ω × V_b − f_b) = (0, sin φ, cos φ)
    v_b = np.column_stack([log.truth.airspeed, np.zeros(log.imu.t.size), np.zeros(log.imu.t.size)])
    y = np.cross(log.imu.gyro, v_b) - log.imu.accel
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    np.testing.assert_allclose(y[steady], np.tile([0.0, np.sin(phi), np.cos(phi)], (steady.sum(), 1)), atol=1e-6)
    # heading rate from the truth attitude (numerical derivative) is g tan φ / V
    psi = np.unwrap(quaternion_to_euler(log.truth.q_wxyz)[:, 2])
    np.testing.assert_allclose(_derivative(psi, 0.02)[steady[2:-2]], psi_dot, atol=1e-6)
    # straight and level before the roll-in: steady sensors
    level = log.imu.t < turn.phases["roll_in_start"] - 0.5
    np.testing.assert_allclose(log.imu.accel[level], np.tile([0.0, 0.0, -G], (level.sum(), 1)), atol=1e-9)


def test_gyro_integrates_back_to_the_truth_over_the_whole_flight(clean: FlightLog):
    q = _integrate_rk4(clean.imu.t, clean.imu.gyro, clean.truth.q_wxyz[0])
    error = _angle_between(q, clean.truth.q_wxyz)
    assert error.max() < 0.01 * DEG  # measured 0.0003°


def test_gyro_integrates_back_over_60_s_of_turning_with_the_exact_midpoint_rotation(turn: KinematicProfile):
    log = generate_log(turn)
    window = log.imu.t <= 60.0
    q = _integrate_midpoint(log.imu.t[window], log.imu.gyro[window], log.truth.q_wxyz[0])
    assert _angle_between(q, log.truth.q_wxyz[window]).max() < 0.01 * DEG


def _tumbling(seconds: float = 60.0, dt: float = 0.02) -> KinematicProfile:
    """All three Euler angles and the speed vary at once, up to 70° pitch, airborne throughout."""
    t = np.arange(int(round(seconds / dt)) + 1) * dt
    euler = np.column_stack([1.2 * np.sin(0.7 * t), 1.2 * np.sin(0.31 * t + 0.4), 2.0 * np.sin(0.23 * t) + 0.5 * t])
    speed = 15.0 + 3.0 * np.sin(0.5 * t)
    return KinematicProfile(t, euler, speed, np.zeros(t.size, bool), np.full(t.size, 0.5))


def test_gyro_and_accelerometer_of_a_tumbling_flight():
    log = generate_log(_tumbling(), wind_ned=WIND_W)
    truth, dt = log.truth, 0.02
    q = _integrate_rk4(log.imu.t, log.imu.gyro, truth.q_wxyz[0])
    assert _angle_between(q, truth.q_wxyz).max() < 0.01 * DEG
    omega = 2.0 * quaternion_multiply(_conj(truth.q_wxyz[2:-2]), _derivative(truth.q_wxyz, dt))[:, 1:]
    np.testing.assert_allclose(log.imu.gyro[2:-2], omega, atol=1e-5)
    accel_ned = np.einsum("nij,nj->ni", rotation_body_to_ned(truth.q_wxyz), log.imu.accel) + np.array([0.0, 0.0, G])
    np.testing.assert_allclose(accel_ned[2:-2], _derivative(truth.vel_ned, dt), atol=1e-4)
    # airborne from the start: the air-relative velocity is along the body x-axis at the given speed
    body = np.einsum("nji,nj->ni", rotation_body_to_ned(truth.q_wxyz), truth.vel_ned - WIND_W)
    np.testing.assert_allclose(body[:, 1:], 0.0, atol=1e-9)
    np.testing.assert_allclose(body[:, 0], 15.0 + 3.0 * np.sin(0.5 * log.imu.t), atol=1e-9)


def test_gyro_of_the_ground_rotation_test_with_a_taildragger_attitude():
    log = generate_log(ground_rotation_test(pitch_deg=10.0, roll_deg=5.0))
    q = _integrate_rk4(log.imu.t, log.imu.gyro, log.truth.q_wxyz[0])
    assert _angle_between(q, log.truth.q_wxyz).max() < 0.01 * DEG


def test_specific_force_and_velocity_are_derivatives_of_the_truth(windy: FlightLog):
    truth = windy.truth
    dt = 0.02
    r_nb = rotation_body_to_ned(truth.q_wxyz)
    accel_ned = np.einsum("nij,nj->ni", r_nb, windy.imu.accel) + np.array([0.0, 0.0, G])
    np.testing.assert_allclose(accel_ned[2:-2], _derivative(truth.vel_ned, dt), atol=1e-3)
    np.testing.assert_allclose(truth.vel_ned[2:-2], _derivative(truth.pos_ned, dt), atol=1e-4)
    # body rates are the derivative of the attitude: ω = 2 Im(q* ⊗ q̇)
    q_dot = _derivative(truth.q_wxyz, dt)
    omega = 2.0 * quaternion_multiply(_conj(truth.q_wxyz[2:-2]), q_dot)[:, 1:]
    np.testing.assert_allclose(windy.imu.gyro[2:-2], omega, atol=1e-3)  # difference error at the ramp ends


def test_magnetometer_rotated_to_the_earth_frame_is_the_field(clean: FlightLog):
    r_nb = rotation_body_to_ned(clean.truth.q_wxyz)
    field = np.einsum("nij,nj->ni", r_nb, clean.mag.field)
    np.testing.assert_allclose(field, np.tile(DEFAULT_FIELD_NED, (clean.mag.t.size, 1)), atol=1e-12)
    dip = np.arctan2(DEFAULT_FIELD_NED[2], np.hypot(DEFAULT_FIELD_NED[0], DEFAULT_FIELD_NED[1]))
    assert np.isclose(np.linalg.norm(DEFAULT_FIELD_NED), 0.54) and np.isclose(dip, 72.0 * DEG)
    assert clean.mag.unit == "G" and clean.meta["declination_deg"] == 0.0


def test_a_given_field_sets_the_declination():
    field = 0.5 * np.array([np.cos(10 * DEG) * 0.3, np.sin(10 * DEG) * 0.3, 0.95])
    log = generate_log(still(5.0), field_ned=field)
    np.testing.assert_allclose(log.mag.field[0], field, atol=1e-15)  # level, heading north: body = NED
    assert np.isclose(log.meta["declination_deg"], 10.0)


def test_ground_rotation_test_matches_the_mode_1_formulas():
    profile = ground_rotation_test(pitch_deg=10.0, roll_deg=3.0, heading0_deg=-89.0)
    log = generate_log(profile)
    headings = []
    for k in range(9):
        start = profile.phases["init_end"] if k == 0 else profile.phases[f"turn_{k}_end"]
        window = _window(log, start - 5.0, start - 1.0) if k == 0 else _window(log, start + 1.0, start + 9.0)
        f, m = log.imu.accel[window].mean(axis=0), log.mag.field[window].mean(axis=0)
        np.testing.assert_allclose(log.imu.gyro[window], 0.0, atol=1e-9)  # standing still
        phi = np.arctan2(-f[1], -f[2])  # thesis eq. 4.4, standard sign
        theta = np.arctan2(f[0], np.hypot(f[1], f[2]))
        m_lx = m[0] * np.cos(theta) + m[1] * np.sin(phi) * np.sin(theta) + m[2] * np.cos(phi) * np.sin(theta)
        m_ly = m[1] * np.cos(phi) - m[2] * np.sin(phi)
        assert np.isclose(phi, 3.0 * DEG, atol=1e-9) and np.isclose(theta, 10.0 * DEG, atol=1e-9)
        headings.append(np.arctan2(-m_ly, m_lx))
    steps = wrap_angle(np.diff(headings))
    np.testing.assert_allclose(steps, 45.0 * DEG, atol=1e-9)
    assert np.isclose(headings[0], -89.0 * DEG, atol=1e-9)
    assert log.duration == pytest.approx(15.0 + 8 * 12.0)


# --- GPS, air data, wind ------------------------------------------------------------------------------


def test_gps_rate_epochs_and_velocity(windy: FlightLog):
    gps, truth = windy.gps, windy.truth
    np.testing.assert_allclose(np.diff(gps.t), 0.25, atol=1e-12)
    assert gps.t[0] == 0.0 and gps.t.size == int(np.floor(windy.imu.t[-1] * 4.0)) + 1
    assert np.all(np.diff(gps.tow) > 0) and np.all(gps.fix == 3)
    index = np.searchsorted(truth.t, gps.t)
    index = np.clip(index, 0, truth.t.size - 1)
    same = np.isclose(truth.t[index], gps.t, rtol=0, atol=1e-9)
    assert same.sum() > gps.t.size // 3  # every other epoch is an IMU time at 4 Hz / 50 Hz
    np.testing.assert_allclose(gps.vel_ned[same], truth.vel_ned[index[same]], atol=1e-12)
    # position: great-circle distance from the origin matches the horizontal NED distance
    lat0, lon0, alt0 = np.asarray(GPS_ORIGIN) * [DEG, DEG, 1.0]
    lat, lon = gps.lat_deg[same] * DEG, gps.lon_deg[same] * DEG
    hav = np.sin((lat - lat0) / 2) ** 2 + np.cos(lat0) * np.cos(lat) * np.sin((lon - lon0) / 2) ** 2
    distance = 2 * 6378137.0 * np.arcsin(np.sqrt(hav))
    horizontal = np.linalg.norm(truth.pos_ned[index[same], :2], axis=1)
    assert horizontal.max() > 500.0
    np.testing.assert_allclose(distance, horizontal, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(gps.alt_m[same], alt0 - truth.pos_ned[index[same], 2], atol=1e-9)


def test_other_gps_rate():
    log = generate_log(still(10.0), gps_rate_hz=1.0)
    np.testing.assert_allclose(log.gps.t, np.arange(11.0))


def test_wind_triangle_in_the_air_and_pitot_scale(windy: FlightLog):
    truth = windy.truth
    air = _pure_air(windy)
    relative = truth.vel_ned - truth.wind_ned
    euler = quaternion_to_euler(truth.q_wxyz)
    theta, psi = euler[air, 1], euler[air, 2]
    # in the air the air-relative velocity lies along the body x-axis (flight-path angle = pitch)
    horizontal = np.linalg.norm(relative[air, :2], axis=1)
    np.testing.assert_allclose(horizontal, truth.airspeed[air] * np.cos(theta), atol=1e-9)
    np.testing.assert_allclose(-relative[air, 2], truth.airspeed[air] * np.sin(theta), atol=1e-9)
    course = np.arctan2(relative[air, 1], relative[air, 0])  # the wind-corrected course (eq. 4.16) is the heading
    np.testing.assert_allclose(wrap_angle(course - psi), 0.0, atol=1e-9)
    # the ground course is not the heading in wind: the crab angle is visible
    ground_course = np.arctan2(truth.vel_ned[air, 1], truth.vel_ned[air, 0])
    assert np.abs(wrap_angle(ground_course - psi)).max() > 10 * DEG
    cruise = _window(windy, windy.events["climb_end"], windy.events["approach_start"])
    np.testing.assert_allclose(truth.airspeed[cruise], 17.0, atol=1e-6)
    # TAS = k·IAS with k = pitot_scale, everywhere
    np.testing.assert_allclose(truth.airspeed, 1.05 * windy.air.speed, atol=1e-9)
    assert windy.air.kind == "IAS"
    np.testing.assert_allclose(truth.wind_ned, np.tile(WIND_W, (truth.t.size, 1)))


def test_on_the_ground_the_wind_does_not_move_the_aircraft(windy: FlightLog):
    truth = windy.truth
    ground = truth.on_ground
    np.testing.assert_allclose(truth.vel_ned[ground, 2], 0.0, atol=1e-9)
    body_velocity = np.einsum("nji,nj->ni", rotation_body_to_ned(truth.q_wxyz[ground]), truth.vel_ned[ground])
    np.testing.assert_allclose(body_velocity[:, 1], 0.0, atol=1e-9)  # no side slip on the wheels
    at_rest = windy.imu.t < 19.0
    np.testing.assert_allclose(truth.vel_ned[at_rest], 0.0, atol=1e-12)
    np.testing.assert_allclose(windy.air.speed[at_rest], 6.0 / 1.05, atol=1e-9)  # the pitot feels the wind


# --- the thesis flight ---------------------------------------------------------------------------------


def test_thesis_flight_stands_still_at_both_ends(flight: KinematicProfile, clean: FlightLog):
    t, gyro, accel = clean.imu.t, clean.imu.gyro, clean.imu.accel
    moving = (np.abs(gyro).max(axis=1) > 1e-9) | (np.abs(accel - [0.0, 0.0, -G]).max(axis=1) > 1e-9)
    first_motion, last_motion = t[moving][0], t[moving][-1]
    assert 15.0 <= first_motion <= flight.phases["still_end"] + 0.05
    assert t[-1] - last_motion >= 19.0
    speed = np.linalg.norm(clean.gps.vel_ned, axis=1)
    assert np.all(speed[clean.gps.t < first_motion] < 1e-12)
    slow = clean.gps.t[(speed >= 0.2)]
    assert t[-1] - slow[-1] >= 20.0  # below 0.2 m/s for the last 20 s and more
    after = clean.gps.t > slow[-1]
    assert np.all(speed[after] < 0.2) and after.sum() >= 80
    assert slow[-1] - clean.events["touchdown"] > 5.0  # a roll-out, not a stop at touchdown


def test_thesis_flight_take_off_conditions(clean: FlightLog):
    fx, throttle, ground = clean.imu.accel[:, 0], clean.throttle.value, clean.truth.on_ground
    liftoff = clean.events["liftoff"]
    both = (fx > 0.32 * G) & (throttle > 0.8) & ground
    assert both.sum() >= 50  # at least a second at 50 Hz
    assert clean.imu.t[both][0] >= clean.events["still_end"] and clean.imu.t[both][-1] < liftoff
    # speed at liftoff, and the ground contact switches exactly at the events
    i_lo = np.searchsorted(clean.imu.t, liftoff)
    assert clean.truth.airspeed[i_lo] == pytest.approx(17.0, abs=1e-6)
    airborne = ~ground
    assert np.all(airborne == ((clean.imu.t >= liftoff) & (clean.imu.t < clean.events["touchdown"])))
    assert clean.events["touchdown"] - liftoff > 12.0  # longer than land_min_flight_s (mode switching)


def test_thesis_flight_climbs_and_lands_at_the_take_off_height(clean: FlightLog):
    down = clean.truth.pos_ned[:, 2]
    assert 40.0 < -down.min() < 100.0
    assert down.max() < 0.01  # never below the runway
    i_td = np.searchsorted(clean.imu.t, clean.events["touchdown"])
    assert abs(down[i_td]) < 0.01
    np.testing.assert_allclose(clean.truth.vel_ned[clean.truth.on_ground, 2], 0.0, atol=1e-9)


def test_thesis_flight_attitude_phases(flight: KinematicProfile, clean: FlightLog):
    euler = quaternion_to_euler(clean.truth.q_wxyz)
    phi, theta = euler[:, 0], euler[:, 1]
    psi = np.unwrap(euler[:, 2])
    assert phi.max() == pytest.approx(30.0 * DEG, abs=1e-9) and phi.min() == pytest.approx(-30.0 * DEG, abs=1e-9)
    assert theta.max() == pytest.approx(8.0 * DEG, abs=1e-9) and theta.min() == pytest.approx(-6.0 * DEG, abs=1e-9)
    np.testing.assert_allclose(phi[clean.truth.on_ground], 0.0, atol=1e-12)
    for k in (1, 2):
        window = _window(clean, flight.phases[f"doublets_{k}_start"], flight.phases[f"doublets_{k}_end"])
        assert phi[window].max() == pytest.approx(15.0 * DEG, abs=1e-9)
        assert phi[window].min() == pytest.approx(-15.0 * DEG, abs=1e-9)
        assert abs(psi[window][-1] - psi[window][0]) < 1e-4  # doublets do not change the heading
    turn = _window(clean, flight.phases["turn_start"], flight.phases["turn_end"])
    assert psi[turn][-1] - psi[turn][0] == pytest.approx(np.pi, abs=1e-4)  # a right turn by 180°
    eight = _window(clean, flight.phases["figure_eight_start"], flight.phases["figure_eight_end"])
    middle = np.argmax(psi[eight])
    right, left = psi[eight][: middle + 1], psi[eight][middle:]
    assert right[-1] - right[0] == pytest.approx(2 * np.pi, abs=1e-4)
    assert left[-1] - left[0] == pytest.approx(-2 * np.pi, abs=1e-4)
    for loop in (right, left):
        bins = np.floor(np.mod(loop, 2 * np.pi) / (10 * DEG)).astype(int)
        assert set(bins) == set(range(36))  # every heading, in both loops


def test_thesis_flight_turns_are_coordinated(clean: FlightLog):
    air = _pure_air(clean)
    np.testing.assert_allclose(clean.imu.accel[air, 1], 0.0, atol=1e-3)
    euler = quaternion_to_euler(clean.truth.q_wxyz)
    psi_dot = _derivative(np.unwrap(euler[:, 2]), 0.02)
    level = air[2:-2] & (np.abs(euler[2:-2, 1]) < 1e-12)
    expected = G * np.tan(euler[2:-2, 0][level]) / clean.truth.airspeed[2:-2][level]
    assert level.sum() > 3000
    np.testing.assert_allclose(psi_dot[level], expected, atol=1e-4)


def test_thesis_flight_takes_the_runway_heading_and_options():
    profile = thesis_flight(heading_deg=-89.0, bank_deg=25.0, doublet_deg=10.0, still_s=16.0, final_still_s=12.0)
    log = generate_log(profile)
    euler = quaternion_to_euler(log.truth.q_wxyz)
    ground = log.imu.t < profile.phases["liftoff"]
    np.testing.assert_allclose(euler[ground, 2], -89.0 * DEG, atol=1e-9)
    assert euler[:, 0].max() == pytest.approx(25.0 * DEG, abs=1e-9)
    assert log.events["still_end"] == pytest.approx(16.0)
    assert log.events["end"] - log.events["stop"] == pytest.approx(12.0)


# --- noise, bias, irregular time stamps -----------------------------------------------------------


def test_noise_is_seeded_reproducible_and_has_the_given_sigma(flight: KinematicProfile, clean: FlightLog):
    noise = SensorNoise()
    first = generate_log(flight, noise=noise, rng=np.random.default_rng(7))
    again = generate_log(flight, noise=noise, rng=np.random.default_rng(7))
    other = generate_log(flight, noise=noise, rng=np.random.default_rng(8))
    np.testing.assert_array_equal(first.imu.gyro, again.imu.gyro)
    np.testing.assert_array_equal(first.gps.lat_deg, again.gps.lat_deg)
    assert not np.allclose(first.imu.gyro, other.imu.gyro)
    assert not np.allclose(first.air.speed, other.air.speed)
    for measured, exact, sigma in (
        (first.imu.gyro, clean.imu.gyro, noise.sigma_gyro),
        (first.imu.accel, clean.imu.accel, noise.sigma_accel),
        (first.mag.field, clean.mag.field, noise.sigma_mag),
        (first.gps.vel_ned, clean.gps.vel_ned, noise.sigma_gps_vel),
    ):
        error = measured - exact
        assert np.std(error) == pytest.approx(sigma, rel=0.05)
        assert abs(np.mean(error)) < 4 * sigma / np.sqrt(error.size)
    air = _pure_air(clean)
    assert np.std(first.air.speed[air] - clean.air.speed[air]) == pytest.approx(noise.sigma_airspeed, rel=0.05)
    assert np.all(first.air.speed >= 0.0)
    np.testing.assert_array_equal(first.truth.q_wxyz, clean.truth.q_wxyz)  # the truth is noiseless


def test_gps_position_jitter_alone():
    noise = SensorNoise(0.0, 0.0, 0.0, 0.0, 0.01, 0.0)
    log = generate_log(still(20.0), noise=noise, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(log.imu.gyro, 0.0)
    assert np.all(np.diff(log.gps.lat_deg) != 0.0)  # a standing receiver is not frozen (GPS validity)
    north = (log.gps.lat_deg - GPS_ORIGIN[0]) * DEG * 6378137.0
    assert np.std(north) == pytest.approx(0.01, rel=0.35)


def test_constant_and_stepping_gyro_bias(flight: KinematicProfile, clean: FlightLog):
    biased = generate_log(flight, gyro_bias=BIAS_B)
    np.testing.assert_allclose(biased.imu.gyro - clean.imu.gyro, np.tile(BIAS_B, (clean.imu.t.size, 1)), atol=1e-15)
    np.testing.assert_allclose(biased.truth.bias, np.tile(BIAS_B, (clean.imu.t.size, 1)))
    np.testing.assert_array_equal(biased.imu.accel, clean.imu.accel)
    step = clean.events["liftoff"]
    late = generate_log(flight, gyro_bias=BIAS_B, bias_step_time=step)  # the "B-late" case
    after = clean.imu.t >= step
    np.testing.assert_allclose(late.imu.gyro[~after], clean.imu.gyro[~after], atol=0)
    step_error = late.imu.gyro[after] - clean.imu.gyro[after]
    np.testing.assert_allclose(step_error, np.tile(BIAS_B, (after.sum(), 1)), atol=1e-15)
    np.testing.assert_array_equal(late.truth.bias[~after], 0.0)
    np.testing.assert_array_equal(late.truth.bias[after], np.tile(BIAS_B, (after.sum(), 1)))
    assert late.meta["bias_step_time"] == step


def test_irregular_imu_times(turn: KinematicProfile):
    rng = np.random.default_rng(3)
    regular = generate_log(turn)
    grid = regular.imu.t[regular.imu.t <= 60.0]
    jitter = rng.uniform(-0.008, 0.008, grid.size)
    jitter[::5] = 0.0  # every fifth regular sample stays, the others move by up to ±8 ms
    times = grid + jitter
    times = times[(times >= 0.0) & (times <= 60.0)]
    keep = grid[::5]
    log = generate_log(turn, imu_times=times)
    assert np.diff(log.imu.t).min() < 0.008 and np.diff(log.imu.t).max() > 0.032
    np.testing.assert_array_equal(log.imu.t, times)
    # the same truth and sensors where the time stamps coincide
    i_log = np.searchsorted(log.imu.t, keep)
    i_reg = np.searchsorted(regular.imu.t, keep)
    np.testing.assert_allclose(log.imu.gyro[i_log], regular.imu.gyro[i_reg], atol=1e-12)
    np.testing.assert_allclose(log.imu.accel[i_log], regular.imu.accel[i_reg], atol=1e-10)
    np.testing.assert_allclose(log.truth.q_wxyz[i_log], regular.truth.q_wxyz[i_reg], atol=1e-12)
    np.testing.assert_allclose(log.truth.pos_ned[i_log], regular.truth.pos_ned[i_reg], atol=1e-6)
    # and the gyro still integrates back to the truth on the irregular steps
    q = _integrate_midpoint(log.imu.t, log.imu.gyro, log.truth.q_wxyz[0])
    assert _angle_between(q, log.truth.q_wxyz).max() < 0.01 * DEG
    np.testing.assert_allclose(log.gps.t, np.arange(0.0, 60.0 + 1e-9, 0.25))


def test_the_log_streams_and_events(clean: FlightLog, flight: KinematicProfile):
    assert clean.reference.label == "truth" and np.all(clean.reference.valid)
    np.testing.assert_array_equal(clean.reference.q_wxyz, clean.truth.q_wxyz)
    np.testing.assert_allclose(np.linalg.norm(clean.truth.q_wxyz, axis=1), 1.0, atol=1e-12)
    assert clean.events["liftoff"] == pytest.approx(flight.phases["liftoff"])
    assert clean.events["touchdown"] == pytest.approx(flight.phases["touchdown"])
    assert clean.throttle.value.max() == 1.0 and clean.throttle.value[-1] == 0.0
    assert clean.meta["declination_deg"] == 0.0 and clean.meta["noise"] is None


def test_profile_unwraps_the_yaw():
    t = np.arange(200) * 0.02
    psi = wrap_angle(np.pi - 0.5 + 0.5 * t)  # crosses ±180°
    profile = KinematicProfile(t, np.column_stack([0 * t, 0 * t, psi]), 0 * t, np.ones(t.size, bool), 0 * t)
    log = generate_log(profile)
    np.testing.assert_allclose(log.imu.gyro[5:-5, 2], 0.5, atol=1e-9)
    q = euler_to_quaternion(0.0, 0.0, psi)
    assert _angle_between(q, log.truth.q_wxyz).max() < 1e-12


# --- errors --------------------------------------------------------------------------------------------


def _profile_args(n: int = 10) -> dict:
    t = np.arange(n) * 0.1
    return {
        "t": t,
        "euler": np.zeros((n, 3)),
        "speed": np.zeros(n),
        "on_ground": np.ones(n, dtype=bool),
        "throttle": np.zeros(n),
    }


@pytest.mark.parametrize(
    ("change", "error", "message"),
    [
        ({"t": np.arange(3.0)}, DimensionError, "t must hold at least 4 samples"),
        ({"t": np.array([0, 1, 1, 2, 3, 4, 5, 6, 7, 8.0])}, InvalidValueError, "t must be strictly increasing"),
        ({"t": np.array([0, 1, 2, np.nan, 4, 5, 6, 7, 8, 9.0])}, InvalidValueError, "t must have only finite"),
        ({"euler": np.zeros((10, 2))}, DimensionError, "euler must be (N, 3) = (10, 3)"),
        ({"euler": np.tile([0.0, 85 * DEG, 0.0], (10, 1))}, InvalidValueError, "euler pitch must stay within"),
        ({"speed": -np.ones(10)}, InvalidValueError, "speed must be >= 0"),
        ({"speed": np.zeros(9)}, DimensionError, "speed must be (10,)"),
        ({"on_ground": np.ones(9, dtype=bool)}, DimensionError, "on_ground must be (N,) = (10,)"),
        ({"on_ground": np.full(10, 2)}, InvalidValueError, "on_ground must hold booleans"),
        ({"on_ground": np.array(["yes"] * 10)}, InvalidValueError, "on_ground must hold booleans"),
        ({"throttle": np.zeros((10, 1))}, DimensionError, "throttle must be (10,)"),
        ({"pos0_ned": np.zeros(2)}, DimensionError, "pos0_ned must be (3,)"),
        ({"phases": {"liftoff": np.nan}}, InvalidValueError, "phases['liftoff'] must have only finite"),
    ],
)
def test_profile_errors(change: dict, error: type[Exception], message: str):
    with pytest.raises(error, match=re.escape(message)):
        KinematicProfile(**{**_profile_args(), **change})


def test_profile_with_0_1_ground_flags():
    profile = KinematicProfile(**{**_profile_args(), "on_ground": np.r_[np.ones(5), np.zeros(5)].astype(int)})
    assert profile.on_ground.dtype == bool and profile.liftoff_times == (0.5,)


@pytest.mark.parametrize(
    ("builder", "kwargs", "message"),
    [
        (still, {"duration": 0.0}, "duration must be a finite positive number"),
        (still, {"duration": 1.0, "dt": -0.1}, "dt must be a finite positive number"),
        (still, {"duration": 1.0, "euler0": (0.0, 0.0)}, "euler0 must be (3,)"),
        (ground_rotation_test, {"n_steps": 0}, "n_steps must be a whole number >= 1"),
        (ground_rotation_test, {"n_steps": 1.5}, "n_steps must be a whole number >= 1"),
        (ground_rotation_test, {"step_deg": 200.0}, "step_deg must lie within ±180.0°"),
        (ground_rotation_test, {"still_s": 0.0}, "still_s must be a finite positive number"),
        (ground_rotation_test, {"turn_s": -1.0}, "turn_s must be a finite positive number"),
        (ground_rotation_test, {"init_s": np.inf}, "init_s must be a finite positive number"),
        (ground_rotation_test, {"dt": 0.0}, "dt must be a finite positive number"),
        (ground_rotation_test, {"pitch_deg": 85.0}, "pitch_deg must lie within ±80.0°"),
        (ground_rotation_test, {"roll_deg": 95.0}, "roll_deg must lie within ±90.0°"),
        (ground_rotation_test, {"heading0_deg": np.nan}, "heading0_deg must have only finite"),
        (coordinated_turn, {"bank_deg": 85.0}, "bank_deg must lie within ±80.0°"),
        (coordinated_turn, {"airspeed": 0.0}, "airspeed must be a finite positive number"),
        (coordinated_turn, {"duration": 16.0}, "duration must exceed still_s + roll_in_s = 17 s"),
        (coordinated_turn, {"still_s": -1.0}, "still_s must be a finite positive number"),
        (coordinated_turn, {"roll_in_s": 0.0}, "roll_in_s must be a finite positive number"),
        (coordinated_turn, {"heading0_deg": "north"}, "heading0_deg must be a numeric array"),
        (coordinated_turn, {"altitude": np.nan}, "altitude must have only finite"),
        (thesis_flight, {"dt": 0.0}, "dt must be a finite positive number"),
        (thesis_flight, {"airspeed": -17.0}, "airspeed must be a finite positive number"),
        (thesis_flight, {"bank_deg": 80.0}, "bank_deg must lie within ±80.0°"),
        (thesis_flight, {"doublet_deg": -90.0}, "doublet_deg must lie within ±80.0°"),
        (thesis_flight, {"heading_deg": np.inf}, "heading_deg must have only finite"),
        (thesis_flight, {"still_s": 0.0}, "still_s must be a finite positive number"),
        (thesis_flight, {"final_still_s": -5.0}, "final_still_s must be a finite positive number"),
        (thesis_flight, {"airspeed": 3.0, "bank_deg": 75.0}, "turns by more than 180°"),
    ],
)
def test_builder_errors(builder, kwargs: dict, message: str):
    error = DimensionError if "must be (" in message else InvalidValueError
    with pytest.raises(error, match=re.escape(message)):
        builder(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"sigma_gyro": -0.1}, "sigma_gyro must be a finite number >= 0"),
        ({"sigma_mag": np.nan}, "sigma_mag must be a finite number >= 0"),
        ({"sigma_airspeed": "loud"}, "sigma_airspeed must be a number >= 0"),
    ],
)
def test_sensor_noise_errors(kwargs: dict, message: str):
    with pytest.raises(InvalidValueError, match=re.escape(message)):
        SensorNoise(**kwargs)


@pytest.fixture(scope="module")
def short() -> KinematicProfile:
    return still(2.0)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"wind_ned": (1.0, 2.0)}, DimensionError, "wind_ned must be (3,)"),
        ({"gyro_bias": np.zeros((3, 1))}, DimensionError, "gyro_bias must be (3,)"),
        ({"bias_step_time": np.nan}, InvalidValueError, "bias_step_time must be a finite time"),
        ({"bias_step_time": "takeoff"}, InvalidValueError, "bias_step_time must be a time in s or None"),
        ({"noise": 0.01, "rng": np.random.default_rng(0)}, InvalidValueError, "noise must be a SensorNoise or None"),
        ({"noise": SensorNoise()}, InvalidValueError, "rng must be a numpy.random.Generator when noise is given"),
        ({"noise": SensorNoise(), "rng": 42}, InvalidValueError, "rng must be a numpy.random.Generator"),
        ({"gps_rate_hz": 0.0}, InvalidValueError, "gps_rate_hz must be a finite positive number"),
        ({"pitot_scale": -1.0}, InvalidValueError, "pitot_scale must be a finite positive number"),
        ({"field_ned": (0.0, 0.0, 0.0)}, InvalidValueError, "field_ned must be a non-zero vector"),
        ({"field_ned": (0.2, 0.5)}, DimensionError, "field_ned must be (3,)"),
        ({"gps_origin": (44.7, -93.0)}, DimensionError, "gps_origin must be (3,)"),
        ({"gps_origin": (90.0, 0.0, 0.0)}, InvalidValueError, "gps_origin latitude must lie within ±89°"),
        ({"imu_times": [0.5]}, DimensionError, "imu_times must hold at least 2 time stamps"),
        ({"imu_times": np.zeros((4, 2))}, DimensionError, "imu_times must be 1-D"),
        ({"imu_times": [0.0, 0.5, 0.5, 1.0]}, InvalidValueError, "imu_times must be strictly increasing"),
        ({"imu_times": [0.0, 1.0, 2.5]}, InvalidValueError, "imu_times must lie within the profile's [0, 2] s"),
        ({"imu_times": [-0.1, 1.0]}, InvalidValueError, "imu_times must lie within the profile's"),
    ],
)
def test_generate_log_errors(short: KinematicProfile, kwargs: dict, error: type[Exception], message: str):
    with pytest.raises(error, match=re.escape(message)):
        generate_log(short, **kwargs)


def test_generate_log_needs_a_profile():
    with pytest.raises(InvalidValueError, match="profile must be a KinematicProfile; got dict"):
        generate_log(_profile_args())  # type: ignore[arg-type]


def test_builders_are_also_in_the_profiles_module():
    assert kp.thesis_flight is thesis_flight and kp.KinematicProfile is KinematicProfile
