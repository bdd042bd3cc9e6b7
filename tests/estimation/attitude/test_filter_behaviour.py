"""Estimation behaviour of the multi-mode attitude EKF on kinematic flights (thesis Sections 4.1-4.5).

The oracles are physical: the mode-1 formulas (thesis eqs. 4.4-4.5) applied offline to each still window of the thesis'
ground rotation test; the χ² statistics of the innovations when the simulated noise equals the filter's
noise model; the exact truth of the generator (bias, wind, pitot scale, attitude); and the ref. [42]
baseline on a circling test (thesis Section 4.1: ref. [42] takes the turn rate as bias).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from flights import (
    BIAS_B,
    G0,
    airborne,
    euler_error,
    index_at,
    mode1_angles,
    rms_deg,
    rows,
    run,
    thesis_log,
    thesis_run,
)

from uavtrack.conventions import DEG, wrap_angle
from uavtrack.estimation.attitude import AttitudeEKFConfig, AttitudeResult, Mode, Sensor, run_ref42
from uavtrack.sim.logs.kinematic_flight import (
    DEFAULT_FIELD_NED,
    SensorNoise,
    coordinated_turn,
    generate_log,
    ground_rotation_test,
    thesis_flight,
)

FIELD_NORM = float(np.linalg.norm(DEFAULT_FIELD_NED))


# ------------------------------------------------------------------------------- ground rotation test


@pytest.mark.parametrize("mag_ground", ["heading", "vector"])
def test_ground_rotation_matches_mode1_formulas(mag_ground):
    """Thesis Section 4.4.2: after each 45° step, the mode-2 angles equal the mode-1 formulas on that still window."""
    profile = ground_rotation_test(pitch_deg=10.0, roll_deg=-2.0, heading0_deg=20.0)
    log = generate_log(
        profile, noise=SensorNoise(sigma_gps_pos=0.5), gyro_bias=(0.004, -0.003, 0.005), rng=np.random.default_rng(3)
    )
    result = run(log, AttitudeEKFConfig(mag_ground=mag_ground))
    assert [e.to_mode for e in result.events] == [Mode.GROUND]
    phases = log.events
    worst = np.zeros(3)
    for k in range(1, 9):
        t_a, t_b = phases[f"turn_{k}_end"], phases.get(f"turn_{k + 1}_start", phases["end"])
        window = (log.imu.t >= t_a) & (log.imu.t < t_b)
        offline = mode1_angles(log.imu.accel[window].mean(0), log.mag.field[window].mean(0))
        settled = (result.t >= t_b - 2.0) & (result.t < t_b)
        assert np.all(result.mode[settled] == Mode.GROUND)
        estimate = result.euler[settled].mean(0)
        difference = np.abs(np.asarray(wrap_angle(estimate - offline)))
        worst = np.maximum(worst, difference)
        assert np.all(difference < 0.5 * DEG), f"step {k}: |estimate - mode-1 formulas| = {difference / DEG} deg"
    print(f"ground rotation ({mag_ground}): worst |Δ(φ, θ, ψ)| = {np.round(worst / DEG, 3)} deg")


# ------------------------------------------------------------------------------------ NIS consistency


def test_nis_consistency_at_the_true_noise_levels():
    """Mean NIS/dof in [0.7, 1.4] where the measurement model is exact and the noise matches the filter's."""
    sigma_mag, sigma_acc = 0.015, 0.01  # per axis of the normalized vectors
    cfg = AttitudeEKFConfig(sigma_mag_ground=sigma_mag, sigma_mag_air=sigma_mag, sigma_acc_ground=sigma_acc)
    noise = SensorNoise(sigma_gyro=cfg.sigma_gyro, sigma_accel=sigma_acc * G0, sigma_mag=sigma_mag * FIELD_NORM)
    log = generate_log(thesis_flight(final_still_s=15.0), noise=noise, rng=np.random.default_rng(1))
    result = run(log, cfg)
    phases = log.events
    # gravity is exact only while the aircraft stands: before the take-off roll and after the stop
    groups = [
        (Sensor.GRAVITY, Mode.GROUND, 0.0, phases["roll_start"]),
        (Sensor.MAG_HEADING, Mode.GROUND, 0.0, phases["roll_start"]),
        (Sensor.GRAVITY, Mode.LANDED, phases["stop"], np.inf),
        (Sensor.MAG_HEADING, Mode.LANDED, phases["stop"], np.inf),
        (Sensor.MAG_VECTOR, Mode.AIR_GPS, 0.0, np.inf),
    ]
    report = []
    for sensor, mode, t_a, t_b in groups:
        selected = rows(result, sensor, (mode,))
        selected = selected[(selected["t_s"] >= t_a) & (selected["t_s"] < t_b)]
        assert selected.size >= 400, (sensor.name, mode, selected.size)
        assert np.all(selected["dof"] == (1 if sensor == Sensor.MAG_HEADING else 2))
        value = float(np.mean(selected["nis"] / selected["dof"]))
        report.append(f"{sensor.name}/{int(mode)}: {value:.3f} ({selected.size})")
        assert 0.7 <= value <= 1.4, f"{sensor.name} in mode {int(mode)}: mean NIS/dof = {value:.3f}"
    print("NIS/dof:", ", ".join(report))


# ------------------------------------------------------------------------------------- circling test


@pytest.mark.parametrize("pitot_scale", [1.0, 1.05])
def test_circling_yaw_bias(pitot_scale):
    """Circling test: 120 s at 30° bank. Ours keeps b_r at its init value; ref. [42]'s b_r departs further.

    With an exact pitot (the default case) the airspeed-corrected gravity of ref. [42] is exact in this
    kinematic turn, so its b_r departs only a little; a 5 % pitot-scale error (ref. [42] has no k) leaves a
    centripetal residual that its estimated b_r absorbs.
    """
    true_bias = np.array([0.002, -0.001, 0.003])
    log = generate_log(
        coordinated_turn(bank_deg=30.0, duration=120.0), gyro_bias=true_bias, pitot_scale=pitot_scale,
        noise=SensorNoise(), rng=np.random.default_rng(11),
    )
    ours = run(log, force_modes=[(10.0, Mode.AIR_GPS)])  # airborne throughout: no take-off roll to detect
    ref42 = run_ref42(log, backend="numpy")
    assert np.array_equal(ours.t, ref42.t)
    turning = ours.t >= log.events["roll_in_start"]

    def figures(result: AttitudeResult) -> tuple[float, float, float]:
        departure = np.abs(result.bias[turning, 2] - true_bias[2])
        return float(departure.max()), float(departure[-1]), rms_deg(euler_error(result, log)[turning, 2])

    ours_max, ours_end, ours_psi = figures(ours)
    ref_max, ref_end, ref_psi = figures(ref42)
    message = (
        f"k = {pitot_scale}: |b_r - truth| ours max {ours_max:.5f} (end {ours_end:.5f}) rad/s, ref42 max "
        f"{ref_max:.5f} (end {ref_end:.5f}) rad/s; psi RMS ours {ours_psi:.2f} deg, ref42 {ref_psi:.2f} deg"
    )
    print("circling:", message)
    k = index_at(ours, ours.events[0].t)
    assert np.all(ours.bias[k:, 2] == ours.bias[k, 2]), "ours changed b_r although yaw_bias='fixed'\n" + message
    assert ours_max < 0.001, message
    assert ours_psi < 3.0, message
    assert np.ptp(ref42.bias[turning, 2]) > 0.0, "ref42 does not estimate b_r\n" + message
    assert ref_max > ours_max, message
    if pitot_scale != 1.0:
        assert ref_max > 5.0 * ours_max and ref_max > 0.002, message


# ------------------------------------------------------------------------------------------------ wind


WIND_FROM_DEG = 277.0
WIND_SPEED = 6.0
PITOT_SCALE = 1.05


def _wind_flight() -> tuple:
    toward = math.radians(WIND_FROM_DEG + 180.0)
    wind = WIND_SPEED * np.array([math.cos(toward), math.sin(toward), 0.0])
    log = generate_log(
        thesis_flight(), wind_ned=wind, pitot_scale=PITOT_SCALE, noise=SensorNoise(), rng=np.random.default_rng(2)
    )
    return log, log.events["figure_eight_end"] + 1.0


def test_steady_wind_is_estimated_and_corrects_the_course():
    """W case: 6 m/s from 277°, k = 1.05. The wind filter is ready by the end of the figure eight, close to the
    truth, and the corrected course gives a lower airborne ψ RMS than the raw course (claim C3)."""
    log, t_end = _wind_flight()
    corrected = run(log, t_end=t_end)
    raw = run(log, AttitudeEKFConfig(wind_correction=False), t_end=t_end)
    wind = corrected.wind
    assert wind is not None
    k = corrected.t.size - 1
    speed, from_deg, scale = wind.speed[k], wind.direction_from[k] / DEG, wind.scale[k]
    message = f"wind {speed:.2f} m/s from {from_deg:.1f} deg, k = {scale:.3f}"
    print("steady wind:", message)
    assert wind.ready[k], message
    assert abs(speed - WIND_SPEED) < 1.0, message
    assert abs(float(wrap_angle((from_deg - WIND_FROM_DEG) * DEG))) < 10.0 * DEG, message
    assert abs(scale - PITOT_SCALE) < 0.03, message

    air = airborne(corrected, log)
    psi_corrected = rms_deg(euler_error(corrected, log)[air, 2])
    psi_raw = rms_deg(euler_error(raw, log)[air, 2])
    print(f"steady wind: airborne psi RMS {psi_corrected:.2f} deg corrected, {psi_raw:.2f} deg raw course")
    assert psi_corrected < 0.5 * psi_raw, (psi_corrected, psi_raw)
    assert psi_corrected < 3.0, psi_corrected


def test_no_wind_gives_no_wind():
    """NW case: whenever the wind filter reports ready, its wind is near zero and its pitot scale near 1."""
    log, result = thesis_log(), thesis_run()
    wind = result.wind
    assert wind is not None
    ready = wind.ready
    assert ready.any()
    assert np.max(wind.speed[ready]) < 1.5, f"max ready wind speed {np.max(wind.speed[ready]):.2f} m/s (truth 0)"
    assert np.max(np.abs(wind.scale[ready] - 1.0)) < 0.05, f"min ready k {np.min(wind.scale[ready]):.3f} (truth 1)"
    psi = rms_deg(euler_error(result, log)[airborne(result, log), 2])
    assert psi < 2.0, f"airborne psi RMS {psi:.2f} deg"


# ------------------------------------------------------------------------------------------------ bias


def test_gyro_bias_estimation():
    """Case B from the start: p/q biases end within 0.002 rad/s; b_r stays at its mode-1 value (= truth)."""
    log, result = thesis_log(), thesis_run()
    k = index_at(result, result.events[0].t)
    truth = np.asarray(BIAS_B)
    end_error = result.bias[-1] - truth
    print(f"bias: end error (p, q) = {end_error[:2]} rad/s, b_r - truth = {result.bias[k, 2] - truth[2]:.5f} rad/s")
    assert np.all(np.abs(end_error[:2]) < 0.002), end_error
    assert np.all(result.bias[k:, 2] == result.bias[k, 2]), "b_r moved with yaw_bias='fixed'"
    assert np.all(result.sigma[k:, 5] == 0.0)
    assert abs(result.bias[k, 2] - truth[2]) < 0.002
    # after the P0 transient the biases stay near the truth through the whole flight, manoeuvres included
    settled = result.t >= result.events[0].t + 10.0
    assert np.max(np.abs(result.bias[settled, :2] - truth[:2])) < 0.002
    assert log.truth is not None and np.allclose(log.truth.bias, truth)


# --------------------------------------------------------------------------------- covariance hygiene


def _ref42_run() -> AttitudeResult:
    return run_ref42(thesis_log(), t_end=80.0, backend="numpy")


@pytest.mark.parametrize("which", ["thesis", "ref42"])
def test_sigma_is_finite_and_positive_after_init(which):
    """σ is NaN only during mode 1; afterwards finite and > 0 (b_r: 0 when fixed, > 0 when estimated)."""
    result = thesis_run() if which == "thesis" else _ref42_run()
    assert "P" not in {f.name for f in dataclasses.fields(AttitudeResult)}
    k = index_at(result, result.events[0].t)
    assert np.all(np.isnan(result.sigma[:k]))
    sigma = result.sigma[k:]
    assert np.all(np.isfinite(sigma))
    assert np.all(sigma[:, :5] > 0.0)
    if which == "thesis":
        assert np.all(sigma[:, 5] == 0.0)
    else:
        assert np.all(sigma[:, 5] > 0.0)
    # the attitude σ stays physically sensible: below the 5° of P0 plus recoveries, above round-off
    assert np.all(sigma[:, :3] < 20.0 * DEG) and np.all(sigma[:, :3] > 1e-5)
    assert np.all(np.isfinite(result.q_wxyz[k:]))
    np.testing.assert_allclose(np.linalg.norm(result.q_wxyz[k:], axis=1), 1.0, rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------- init-offset test


@pytest.mark.parametrize("offset_deg", [(0.0, 0.0, 0.0), (10.0, 10.0, 20.0)])
def test_init_offset_bias_converges_within_100_s(offset_deg):
    """Thesis Section 4.4.1 ("init-offset"): N/B/NW with the bias estimate forced to (0.007, 0.004, 0.011)
    rad/s at the end of mode 1, from the true or an offset attitude: the bias error falls below 0.002 rad/s
    within 100 s."""
    forced = (0.007, 0.004, 0.011)
    result = run(thesis_log(), AttitudeEKFConfig(init_bias=forced, init_offset_deg=offset_deg))
    truth = thesis_log().truth
    start = int(np.argmax(result.mode > 1))
    np.testing.assert_allclose(result.bias[start], forced, atol=5e-4)
    assert np.abs(thesis_run().bias[start] - forced).max() > 2e-3  # the mode-1 estimate is elsewhere
    reference = thesis_run()
    first = reference.euler[start]
    shifted = wrap_angle(result.euler[start] - first)
    np.testing.assert_allclose(shifted, np.radians(offset_deg), atol=1.0 * DEG)
    # the field reference keeps the mode-1 attitude: only the state starts wrong, so the tilt recovers for good
    np.testing.assert_allclose(result.init["field_ned"], reference.init["field_ned"], atol=1e-12)
    t_end = float(result.init["t_end_s"])
    settled = result.t >= t_end + 60.0
    tilt = np.abs(wrap_angle(result.euler[settled, :2] - reference.euler[settled, :2]))
    assert tilt.max() < 0.5 * DEG, f"largest tilt difference 60 s after init: {tilt.max() / DEG:.2f} deg"
    later = (result.t >= t_end + 100.0) & airborne(result, thesis_log())
    assert later.any()
    error = np.abs(result.bias[later, :2] - np.asarray(truth.bias)[np.searchsorted(truth.t, result.t[later])][:, :2])
    assert error.max() < 0.002, f"largest p/q bias error 100 s after init: {error.max():.4f} rad/s"


def test_init_bias_and_offset_are_validated():
    with pytest.raises(ValueError, match="init_offset_deg"):
        AttitudeEKFConfig(init_offset_deg=(1.0, 2.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="init_bias"):
        AttitudeEKFConfig(init_bias=(0.0, "x", 0.0))  # type: ignore[arg-type]
