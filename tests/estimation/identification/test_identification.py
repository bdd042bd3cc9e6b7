"""Lateral identification: exact nuisance fits, recovery of known derivatives, the coloured-residual
covariance against theory, the identifiability rules and every bad-input error."""

from __future__ import annotations

from dataclasses import replace

import control
import numpy as np
import pytest
from scipy.linalg import expm
from tests.estimation.identification.synthetic import ACTUATOR, STRUCTURE, TRUTH, as_log, simulate, with_nan

from uavtrack.errors import InvalidValueError, LogFormatError
from uavtrack.estimation.identification import (
    DiscreteLTI,
    IdentificationOptions,
    LateralStructure,
    WindowData,
    fit_windows,
    identify_lateral,
    lateral_channels,
    parameter_covariance,
    window_data,
)
from uavtrack.estimation.identification.actuator import actuator_run, delayed, surface_positions
from uavtrack.estimation.identification.lateral import feedback_share

BASE = dict.fromkeys(STRUCTURE.free, 0.0)


@pytest.fixture(scope="module")
def flight():
    return simulate(80.0, seed=3)


@pytest.fixture(scope="module")
def identified(flight):
    return identify_lateral(flight, [(0.0, 50.0)], [(50.0, 79.0)], actuator=ACTUATOR, base_values=TRUTH,
                            options=IdentificationOptions(max_delay_s=0.1))


def _windows(model, x0, constants, offsets, u, segment):
    W, L = u.shape[:2]
    y = np.zeros((W, L, 4))
    for w in range(W):
        x = x0[w]
        for k in range(L):
            y[w, k] = model.C @ x
            x = model.A @ x + model.B @ u[w, k] + model.K @ constants[segment[w]]
        y[w][:, [0, 1, 3]] += offsets[segment[w]]
    return WindowData(u=u, y=y, segment=segment, start_index=np.arange(W) * L)


def test_window_fit_reproduces_windows_with_initial_states_constants_and_offsets():
    rng = np.random.default_rng(0)
    A, B = STRUCTURE.matrices(TRUTH)
    block = np.zeros((9, 9))
    block[:4, :4], block[:4, 4:6], block[:3, 6:9] = A, B, np.eye(3)
    F = expm(block * 0.02)
    model = DiscreteLTI(A=F[:4, :4], B=F[:4, 4:6], C=np.eye(4)[[1, 2, 3, 0]], D=np.zeros((4, 2)), K=F[:4, 6:9],
                        Dk=np.zeros((4, 3)))
    segment = np.array([0, 0, 0, 1, 1, 1])
    u = rng.normal(scale=0.03, size=(6, 120, 2))
    x0 = rng.normal(scale=0.2, size=(6, 4))
    constants = rng.normal(size=(2, 3))
    # without offsets the nuisance parameters are unique: recovered exactly
    data = _windows(model, x0, constants, np.zeros((2, 3)), u, segment)
    fit = fit_windows(model, data, np.ones(4), ())
    assert np.max(np.abs(fit.residual)) < 1e-9
    assert np.allclose(fit.initial_states, x0, atol=1e-8) and np.allclose(fit.constants, constants, atol=1e-7)
    # with sensor offsets too, a constant forcing and an offset can trade within a segment; the windows are
    # still reproduced exactly (the projection does not depend on which combination is reported)
    data = _windows(model, x0, constants, rng.normal(scale=0.05, size=(2, 3)), u, segment)
    fit = fit_windows(model, data, np.array([1.0, 2.0, 3.0, 0.5]), (0, 1, 3))
    assert np.max(np.abs(fit.residual)) < 1e-9
    assert np.allclose(fit.simulated, data.y, atol=1e-9)


def test_sampled_model_with_actuators_matches_python_control():
    # the airframe in series with the two servos, sampled by python-control: same Markov parameters
    A, B = STRUCTURE.matrices(TRUTH)
    w, zeta = ACTUATOR.natural_frequency, ACTUATOR.damping
    servo = control.tf([w * w], [1.0, 2.0 * zeta * w, w * w])
    servos = control.append(control.ss(servo), control.ss(servo))
    chain = control.c2d(control.series(servos, control.ss(A, B, np.eye(4)[[1, 2, 3, 0]], np.zeros((4, 2)))), 0.02)
    model = STRUCTURE.sampled(TRUTH, 0.02, ACTUATOR)
    for k in range(60):
        ours = model.C @ np.linalg.matrix_power(model.A, k) @ model.B
        theirs = chain.C @ np.linalg.matrix_power(chain.A, k) @ chain.B
        assert np.allclose(ours, theirs, rtol=1e-9, atol=1e-12), k


def test_actuator_run_starts_at_rest_and_equals_the_filter():
    rng = np.random.default_rng(4)
    commands = np.repeat(rng.normal(scale=0.05, size=(40, 2)), 10, axis=0)
    u, states, positions = actuator_run(commands, 0.02, ACTUATOR, delay_samples=3)
    assert np.array_equal(u, delayed(commands, 3))
    assert np.allclose(positions[0], commands[0]) and np.allclose(states[0, [1, 3]], 0.0)
    filtered = surface_positions(commands, 0.02, order=2, natural_frequency=ACTUATOR.natural_frequency,
                                 damping=ACTUATOR.damping, delay_samples=3)
    assert np.allclose(positions, filtered, atol=1e-12)


def test_actuator_has_unit_gain_and_the_delay_shifts_whole_samples():
    u = np.r_[np.zeros(20), np.ones(500)][:, None]
    x = surface_positions(u, 0.02, order=2, natural_frequency=25.0, damping=0.7, delay_samples=3)
    assert x[22, 0] == 0.0 and x[24, 0] > 0.0 and abs(x[-1, 0] - 1.0) < 1e-9
    first = surface_positions(u, 0.02, order=1, natural_frequency=10.0)
    assert abs(first[21, 0] - (1 - np.exp(-10.0 * 0.02))) < 1e-12
    assert delayed(u, 0).tolist() == u.tolist()
    with pytest.raises(InvalidValueError, match="order must be 1 or 2"):
        surface_positions(u, 0.02, order=3, natural_frequency=1.0)


def test_known_derivatives_are_recovered_within_their_standard_errors(identified):
    # Yda is zero in the truth: the data cannot tell it from zero, and say so
    assert set(identified.held) <= {"Yda"}
    z = {name: (identified.estimates[name] - TRUTH[name]) / identified.standard_errors[name]
         for name in identified.fitted_names}
    assert max(abs(v) for v in z.values()) < 3.5, z
    for name in ("Lp", "Lda", "Nr", "Ndr", "Nv", "Lv"):
        assert abs(identified.estimates[name] / TRUTH[name] - 1) < 0.05, name


def test_the_delay_of_the_grid_is_the_true_one(identified):
    assert identified.delay_s == pytest.approx(0.04)
    assert min(identified.delay_costs, key=identified.delay_costs.__getitem__) == pytest.approx(0.04)


def test_a_model_with_the_true_derivatives_fits_validation_windows_to_the_noise(identified):
    fit = identified.fit_table()
    assert all(value > 90.0 for value in fit["validation"].values()), fit
    # residual levels close to the simulated sensor noise (p, r 0.004 rad/s; phi 0.003 rad; v 17 * 0.004 m/s)
    levels = np.sqrt(np.mean(identified.validation.fit.residual.reshape(-1, 4) ** 2, axis=0))
    assert np.all(levels < 2.0 * np.array([0.004, 0.004, 0.003, 0.068])), levels


def test_three_state_fit_without_sideslip(flight):
    channels = replace(flight, beta=None)
    result = identify_lateral(channels, [(0.0, 60.0)], actuator=ACTUATOR, base_values=TRUTH,
                              options=IdentificationOptions(delay_s=0.04))
    assert result.outputs == ("p", "r", "phi")
    assert set(result.estimates) == set(LateralStructure(False, 17.0).free)
    assert result.validation is None
    # the missing v column biases the 3-state damping derivatives, but the roll gain stays close
    assert abs(result.estimates["Lda"] / result.estimates["Lp"] / (TRUTH["Lda"] / TRUTH["Lp"]) - 1) < 0.25


def test_coloured_residuals_widen_the_standard_errors_as_theory_says():
    # y = theta x + e with x and e both AR(1), rho = 0.8: var(theta_hat) = (1 + rho^2) / (1 - rho^2) times
    # the white-noise formula (Bartlett): the standard error grows by sqrt(4.556) = 2.13
    rng = np.random.default_rng(7)
    rho, W, L = 0.8, 40, 500

    def ar1(size):
        out = np.zeros(size)
        noise = rng.normal(size=size)
        for k in range(1, size[1]):
            out[:, k] = rho * out[:, k - 1] + noise[:, k]
        return out

    x, e = ar1((W, L)), ar1((W, L))
    covariance = parameter_covariance(x[:, :, None, None], e[:, :, None], max_lag=60)
    ratio = covariance.standard_errors[0] / covariance.white_standard_errors[0]
    assert ratio == pytest.approx(np.sqrt((1 + rho**2) / (1 - rho**2)), rel=0.15)


def test_a_surface_constant_on_every_segment_holds_its_derivatives(flight):
    channels = simulate(60.0, seed=5, rudder=False)
    result = identify_lateral(channels, [(0.0, 59.0)], actuator=ACTUATOR, base_values=TRUTH,
                              options=IdentificationOptions(delay_s=0.04))
    for name in ("Ydr", "Ldr", "Ndr"):
        assert "delta_r is constant on every segment" in result.held[name]
        assert result.estimates[name] == TRUTH[name]
        assert name not in result.standard_errors


def test_undetermined_derivatives_are_held_with_the_reason():
    # one second of excitation in 30 s: the weak cross derivatives are not determined
    channels = simulate(30.0, seed=11, noise=20.0)
    result = identify_lateral(channels, [(0.0, 29.0)], actuator=ACTUATOR, base_values=BASE,
                              options=IdentificationOptions(delay_s=0.04))
    assert result.held, "20x sensor noise leaves some derivative undetermined"
    for name, reason in result.held.items():
        assert reason.startswith("not determined by the data") and result.estimates[name] == 0.0
    # the base has no scale here: the equation-error estimates give the plausible ranges
    for name in result.fitted_names:
        assert abs(result.estimates[name]) >= 2.0 * result.standard_errors[name] - 1e-9


@pytest.mark.parametrize(("segment", "message"), [
    ((70.0, 95.0), "segment 70:95 lies outside the log (0.00 to 79.98 s)"),
    ((10.0, 15.0), "segment 10:15 is 5 s long; a segment needs at least 10 s"),
    ((20.0, 10.0), "segment 20:10: expected T0:T1 with T0 < T1"),
])
def test_bad_segments_are_refused(flight, segment, message):
    with pytest.raises(InvalidValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        identify_lateral(flight, [segment], actuator=ACTUATOR, base_values=TRUTH)


def test_nan_in_a_used_channel_is_refused(flight):
    with pytest.raises(InvalidValueError, match=r"segment 0:30: channel p has 26 non-finite samples"):
        identify_lateral(with_nan(flight, 10.0, 10.5), [(0.0, 30.0)], actuator=ACTUATOR, base_values=TRUTH)


def test_nan_in_a_validation_segment_is_refused(flight):
    with pytest.raises(InvalidValueError, match=r"validation segment 40:60: channel p"):
        identify_lateral(with_nan(flight, 50.0, 51.0), [(0.0, 30.0)], [(40.0, 60.0)], actuator=ACTUATOR,
                         base_values=TRUTH)


def test_a_segment_without_excitation_names_what_cannot_be_identified():
    channels = simulate(40.0, seed=2, rudder=False, aileron=False)
    with pytest.raises(InvalidValueError, match=r"segment 0:30 has no excitation: delta_a and delta_r are constant"
                                                r".*Yda, Lda, Nda, Ydr, Ldr, Ndr cannot be identified"):
        identify_lateral(channels, [(0.0, 30.0)], actuator=ACTUATOR, base_values=TRUTH)


def test_a_four_state_fit_needs_the_sideslip(flight):
    with pytest.raises(InvalidValueError, match="a 4-state fit needs the sideslip"):
        identify_lateral(replace(flight, beta=None), [(0.0, 30.0)], actuator=ACTUATOR, base_values=TRUTH,
                         options=IdentificationOptions(sideslip=True))


def test_missing_base_values_are_refused(flight):
    with pytest.raises(InvalidValueError, match="base_values: missing Lv"):
        identify_lateral(flight, [(0.0, 30.0)], actuator=ACTUATOR,
                         base_values={k: v for k, v in TRUTH.items() if k != "Lv"})


def test_channels_of_a_log_and_the_errors_of_a_log_without_them(flight):
    log = as_log(flight)
    channels = lateral_channels(log)
    assert np.array_equal(channels.delta_a, flight.delta_a) and np.allclose(channels.phi, flight.phi, atol=1e-12)
    assert np.array_equal(channels.beta, flight.beta)
    with pytest.raises(LogFormatError, match="the log has no surface channels"):
        lateral_channels(as_log(flight, surfaces=False))
    with pytest.raises(LogFormatError, match="no reference attitude"):
        lateral_channels(replace(log, reference=None))
    with pytest.raises(LogFormatError, match="no air data"):
        lateral_channels(replace(log, air=None))


def test_thor_surfaces_follow_the_package_signs(data_dir):
    from uavtrack.estimation.logs import read_umn_thor

    path = data_dir / "flightlogs/umn_thor_flt75/thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
    log = read_umn_thor(path, add_onboard_bias=False)
    channels = lateral_channels(log)
    assert "umn-thor" not in channels.surface_rule and "(da_l - da_r) / 2" in channels.surface_rule
    start, stop = channels.indices(235.0, 533.0)
    assert np.allclose(channels.delta_a[start:stop], log.extras["da_l"].value[start:stop], atol=1e-12)
    assert np.all(np.isfinite(channels.beta[start:stop])) and np.all(np.isfinite(channels.phi[start:stop]))


def test_window_data_refuses_segments_shorter_than_a_window():
    with pytest.raises(InvalidValueError, match="no segment holds a whole window of 50 samples"):
        window_data(np.zeros((40, 1)), np.zeros((40, 1)), [(0, 40)], 50)


def test_discrete_model_shapes_are_checked():
    with pytest.raises(Exception, match="B: expected shape"):
        DiscreteLTI(A=np.eye(2), B=np.zeros((3, 1)), C=np.eye(2), D=np.zeros((2, 1)), K=np.zeros((2, 0)),
                    Dk=np.zeros((2, 0)))


def test_a_surface_that_is_only_feedback_is_not_identified():
    # the rudder follows the yaw rate (a yaw damper) with no excitation of its own: its derivatives are held
    channels = simulate(60.0, seed=8, rudder=False)
    yaw_damper = replace(channels, delta_r=-0.2 * channels.r + 0.004 * np.sin(channels.t))
    share = feedback_share(yaw_damper.delta_r, np.column_stack([channels.r, np.sin(channels.t)]), [(0, 2900)], 25)
    assert share > 0.999
    result = identify_lateral(replace(yaw_damper, delta_r=-0.2 * channels.r), [(0.0, 59.0)], actuator=ACTUATOR,
                              base_values=TRUTH, options=IdentificationOptions(delay_s=0.04))
    for name in ("Ydr", "Ldr", "Ndr"):
        assert "delta_r is a feedback of the measured outputs" in result.held[name]
    assert "Lda" not in result.held
    # random steps held for 0.5 s are partly predictable from the response they cause, but keep more than
    # the 5 % of their own that the rule asks for
    assert feedback_share(channels.delta_a, np.column_stack([channels.p, channels.r, channels.phi]),
                          [(0, 2900)], 25) < IdentificationOptions().max_feedback_share


def test_data_that_determine_nothing_are_refused():
    # a significance no estimate can reach: every derivative is held in turn, then the fit has nothing left
    channels = simulate(20.0, seed=12)
    with pytest.raises(InvalidValueError, match="no derivative is determined by these segments"):
        identify_lateral(channels, [(0.0, 19.0)], actuator=ACTUATOR, base_values=TRUTH,
                         options=IdentificationOptions(delay_s=0.04, significance=1e12, window_s=2.0))
