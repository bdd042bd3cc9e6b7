"""One IMU sample of the multi-mode attitude EKF and the wind EKF (thesis Sections 4.2-4.5).

See docs/theory/attitude-filters.md (the step API).

:func:`build_step` turns one source into the NumPy and the compiled step. ``step(s, par, ...)`` advances the
flat state ``s`` (:mod:`.state`) by one IMU sample in place and writes what the step produced into ``out``
(:data:`~.state.OUTPUT_FIELDS`) and ``innov`` (one row per update attempt). Its jobs are functions of their
own, in the order the step runs them:

1. :func:`screen_sensors`: validity, saturation and gap rules of the gyro, accelerometer and magnetometer.
2. :func:`filter_airspeed`: the IAS low-pass and the take-off condition.
3. :func:`initialise`: mode 1 (thesis eqs. 4.3-4.5), until it hands over to mode 2 (or 3/4).
4. :func:`propagate`: the Heun prediction (thesis eqs. 4.8-4.11) and the covariance hygiene.
5. :func:`switch_mode`: the mode machine (thesis Section 4.2).
6. :func:`magnetometer_update`, :func:`gravity_update`, :func:`course_update` (thesis eqs. 4.12-4.16) and the
   wind / pitot-scale filter, :func:`wind_predict` and :func:`wind_update` (thesis Section 4.5.1).

A step that turns the estimate non-finite is reverted (``NUMERIC_FAULT``); a sample whose time does not
increase is skipped (``TIME_NONMONOTONIC``), so the state never holds NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np

from . import state as st
from .flags import EventReason, Mode, Sensor, StatusFlag, Submode
from .updates import build_updates

__all__ = ["GPS_INVALID", "GPS_NONE", "GPS_STALE", "GPS_VALID", "build_step"]

GPS_NONE, GPS_VALID, GPS_INVALID, GPS_STALE = 0, 1, 2, 3
"""Per-step GPS codes: no epoch at this step, a valid one, one failing the range or fix check, a frozen one."""

F_INIT_RESTART = int(StatusFlag.INIT_RESTART)
F_INIT_DEGRADED = int(StatusFlag.INIT_DEGRADED)
F_GYRO_INVALID = int(StatusFlag.GYRO_INVALID)
F_DEGRADED = int(StatusFlag.DEGRADED)
F_ACC_INVALID = int(StatusFlag.ACC_INVALID)
F_MAG_INVALID = int(StatusFlag.MAG_INVALID)
F_ACC_DYNAMIC = int(StatusFlag.ACC_DYNAMIC)
F_MAG_DISTURBED = int(StatusFlag.MAG_DISTURBED)
F_TIME_NONMONOTONIC = int(StatusFlag.TIME_NONMONOTONIC)
F_TIME_GAP = int(StatusFlag.TIME_GAP)
F_GPS_INVALID = int(StatusFlag.GPS_INVALID)
F_GPS_STALE = int(StatusFlag.GPS_STALE)
F_GPS_LOW_SPEED = int(StatusFlag.GPS_LOW_SPEED)
F_SATURATED_GYRO = int(StatusFlag.SATURATED_GYRO)
F_SATURATED_ACC = int(StatusFlag.SATURATED_ACC)
F_REJECTED_MAG = int(StatusFlag.REJECTED_MAG)
F_REJECTED_ACC = int(StatusFlag.REJECTED_ACC)
F_REJECTED_COURSE = int(StatusFlag.REJECTED_COURSE)
F_REJECTED_WIND = int(StatusFlag.REJECTED_WIND)
F_NUMERIC_FAULT = int(StatusFlag.NUMERIC_FAULT)

M_INIT, M_GROUND, M_AIR_GPS, M_AIR_NO_GPS, M_LANDED = (int(m) for m in Mode)
SUB_NONE, SUB_A, SUB_B = (int(s) for s in Submode)
S_MAG_VECTOR, S_MAG_HEADING, S_GRAVITY, S_AIRSPEED_GRAVITY, S_COURSE, S_WIND = (int(s) for s in Sensor)
R_INIT_COMPLETE, R_INIT_DEGRADED, R_TAKEOFF, R_GPS_LOST, R_GPS_REGAINED, R_LANDING, R_FORCED = (
    int(r) for r in EventReason
)

_INVALID_GYRO_SIGMA = 0.1
_SATURATED_GYRO_SIGMA = 0.5
_MIN_STILL_TEST_S = 0.5
_HYGIENE_EVERY = 25
_WIND_MIN_GROUND_SPEED = 3.0
_EYE3 = np.eye(3)


def build_step(jit: Callable[[Callable[..., Any]], Callable[..., Any]]) -> SimpleNamespace:
    """Build the step and its jobs with ``jit`` (identity: NumPy; ``numba.njit``: compiled)."""
    updates = build_updates(jit)
    kernels = updates.kernels
    h_vector = kernels.h_vector
    h_gravity = kernels.h_gravity
    h_yaw = kernels.h_yaw
    course = kernels.course
    euler_of = kernels.euler_of
    quaternion_of_euler = kernels.quaternion_of_euler
    level_heading = kernels.level_heading
    wrap = kernels.wrap
    log_innovation = updates.log_innovation
    after_attempt = updates.after_attempt
    innovation_test = updates.innovation_test
    update = updates.update
    inflate = updates.inflate
    predict = updates.predict
    hygiene = updates.hygiene
    store_covariance = updates.store_covariance
    quaternion_rotate = updates.quaternion_rotate

    @jit
    def covariance_of(s: np.ndarray, mekf: bool) -> np.ndarray:
        """The covariance block of ``s`` as a writable ``(7, 7)`` (additive) or ``(6, 6)`` (MEKF) view."""
        n = 6 if mekf else 7
        return s[st.P:st.P + n * n].reshape((n, n))

    @jit
    def screen_sensors(
        s: np.ndarray, par: Any, tk: float, dt: float, gyro_k: np.ndarray, acc_k: np.ndarray, mag_k: np.ndarray,
        mag_new_k: bool,
    ) -> tuple[Any, float, int, bool, float, bool, bool, float, bool]:
        """Validity, saturation and gap rules of one IMU sample (docs/theory/attitude-filters.md, bad input).

        Returns ``(w, sigma_g, flags, gyro_ok, f_norm, acc_ok, acc_saturated, m_norm, mag_ok)``: the gyro
        sample to integrate (the last valid one when this is not finite, clipped at 98 % of the range when
        saturated) and its noise.
        """
        flags = 0
        sigma_g = par.sigma_gyro
        w = gyro_k.copy()
        last_gyro = s[st.LAST_GYRO:st.LAST_GYRO + 3]
        if math.isfinite(w[0]) and math.isfinite(w[1]) and math.isfinite(w[2]):
            s[st.GYRO_INVALID_SINCE] = np.nan
            limit = 0.98 * par.gyro_range
            if max(abs(w[0]), abs(w[1]), abs(w[2])) >= limit:
                w = np.minimum(np.maximum(w, -limit), limit)
                sigma_g = _SATURATED_GYRO_SIGMA
                flags |= F_SATURATED_GYRO
            gyro_ok = True
        else:
            w = last_gyro.copy()
            sigma_g = _INVALID_GYRO_SIGMA
            flags |= F_GYRO_INVALID
            if math.isnan(s[st.GYRO_INVALID_SINCE]):
                s[st.GYRO_INVALID_SINCE] = tk
            if tk - s[st.GYRO_INVALID_SINCE] >= 1.0:
                flags |= F_DEGRADED
            gyro_ok = False
        if dt > par.dt_gap:
            sigma_g = max(sigma_g, _INVALID_GYRO_SIGMA)
            flags |= F_TIME_GAP
        if s[st.HAVE_GYRO] == 0.0:
            last_gyro[:] = w
            s[st.HAVE_GYRO] = 1.0 if gyro_ok else 0.0

        f_norm = math.sqrt(acc_k[0] * acc_k[0] + acc_k[1] * acc_k[1] + acc_k[2] * acc_k[2])
        acc_ok = math.isfinite(f_norm) and f_norm > 0.0
        acc_saturated = False
        if not acc_ok:
            flags |= F_ACC_INVALID
        elif max(abs(acc_k[0]), abs(acc_k[1]), abs(acc_k[2])) >= 0.98 * par.acc_range:
            acc_saturated = True
            flags |= F_SATURATED_ACC
        m_norm = math.sqrt(mag_k[0] * mag_k[0] + mag_k[1] * mag_k[1] + mag_k[2] * mag_k[2])
        mag_ok = math.isfinite(m_norm) and m_norm > 0.0
        if mag_new_k and not mag_ok:
            flags |= F_MAG_INVALID
        return w, sigma_g, flags, gyro_ok, f_norm, acc_ok, acc_saturated, m_norm, mag_ok

    @jit
    def filter_airspeed(
        s: np.ndarray, par: Any, dt: float, ias_k: float, throttle_k: float, acc_k: np.ndarray, acc_ok: bool,
    ) -> bool:
        """Low-pass the IAS (time constant ``ias_tau``) and return the take-off condition (thesis Section 4.2).

        Take-off: a longitudinal specific force above ``takeoff_fx`` with the throttle above
        ``takeoff_throttle`` (or, in a log without throttle, the filtered IAS above ``takeoff_ias``).
        """
        if not math.isnan(ias_k):
            if math.isnan(s[st.IAS_F]):
                s[st.IAS_F] = ias_k
            else:
                s[st.IAS_F] += (1.0 - math.exp(-dt / par.ias_tau)) * (ias_k - s[st.IAS_F])
        ias_f = s[st.IAS_F]
        if math.isnan(throttle_k):
            throttle_high = (not math.isnan(ias_f)) and ias_f >= par.takeoff_ias
        else:
            throttle_high = throttle_k > par.takeoff_throttle
        return acc_ok and acc_k[0] > par.takeoff_fx and throttle_high

    @jit
    def initialise(
        s: np.ndarray, par: Any, tk: float, w: np.ndarray, f: np.ndarray, f_norm: float, mk: np.ndarray,
        m_norm: float, gyro_ok: bool, acc_ok: bool, mag_ok: bool, takeoff_condition: bool, code: int,
        event: np.ndarray,
    ) -> int:
        """Mode 1: average a still window, then set the attitude, bias and field reference (thesis eqs. 4.3-4.5).

        The running means and variances are Welford's; a window whose gyro or accelerometer std exceeds the
        stillness limits restarts (``INIT_RESTART``). Mode 1 ends after ``init_s`` seconds of still window, or
        degraded (``INIT_DEGRADED``, the quietest window seen and the bias prior) at the timeout or a take-off.
        Writes the mode event into ``event`` when it ends; returns the step's flags.
        """
        flags = 0
        mekf = par.mekf
        x = s[st.X:st.X + 7]
        P = covariance_of(s, mekf)
        mean_g = s[st.MEAN_G:st.MEAN_G + 3]
        m2_g = s[st.M2_G:st.M2_G + 3]
        mean_a = s[st.MEAN_A:st.MEAN_A + 3]
        m2_a = s[st.M2_A:st.M2_A + 3]
        mean_m = s[st.MEAN_M:st.MEAN_M + 3]
        usable = gyro_ok and acc_ok and mag_ok
        if usable and abs(f_norm / par.gravity - 1.0) <= par.acc_norm_gate:
            s[st.ALL_COUNT] += 1.0
            all_count = s[st.ALL_COUNT]
            s[st.ALL_DIP_SINE] += (-(f @ mk) / (f_norm * m_norm) - s[st.ALL_DIP_SINE]) / all_count
            s[st.ALL_NORM] += (m_norm - s[st.ALL_NORM]) / all_count
        if usable:
            if s[st.COUNT] == 0.0:
                s[st.T_WINDOW] = tk
            s[st.COUNT] += 1.0
            count = s[st.COUNT]
            dg = w - mean_g
            mean_g += dg / count
            m2_g += dg * (w - mean_g)
            da = f - mean_a
            mean_a += da / count
            m2_a += da * (f - mean_a)
            mean_m += (mk - mean_m) / count
            if tk - s[st.T_WINDOW] >= _MIN_STILL_TEST_S and count > 2:
                std_g = math.sqrt(m2_g.max() / (count - 1))
                std_a = math.sqrt(m2_a.max() / (count - 1))
                score = max(std_g / par.still_gyro, std_a / par.still_acc)
                if score < s[st.BEST_SCORE]:
                    s[st.BEST_SCORE] = score
                    s[st.BEST_G:st.BEST_G + 3] = mean_g
                    s[st.BEST_A:st.BEST_A + 3] = mean_a
                    s[st.BEST_M:st.BEST_M + 3] = mean_m
                if score > 1.0:
                    flags |= F_INIT_RESTART
                    s[st.COUNT] = 0.0
                    mean_g[:] = 0.0
                    m2_g[:] = 0.0
                    mean_a[:] = 0.0
                    m2_a[:] = 0.0
                    mean_m[:] = 0.0
        complete = s[st.COUNT] > 0.0 and tk - s[st.T_WINDOW] >= par.init_s
        timeout = tk - s[st.T_FIRST] >= par.init_timeout
        degraded = (not complete) and (timeout or takeoff_condition) and s[st.BEST_SCORE] < np.inf
        if not (complete or degraded):
            return flags
        if degraded:
            mean_g[:] = s[st.BEST_G:st.BEST_G + 3]
            mean_a[:] = s[st.BEST_A:st.BEST_A + 3]
            mean_m[:] = s[st.BEST_M:st.BEST_M + 3]
            flags |= F_INIT_DEGRADED
        phi0 = math.atan2(-mean_a[1], -mean_a[2])
        theta0 = math.atan2(mean_a[0], math.sqrt(mean_a[1] * mean_a[1] + mean_a[2] * mean_a[2]))
        psi0 = wrap(level_heading(mean_m, phi0, theta0) + s[st.DECLINATION])
        x[:4] = quaternion_of_euler(phi0, theta0, psi0)
        P[:, :] = 0.0
        inflate(P, x[:4], par.p0_attitude, mekf)
        bias0 = 3 if mekf else 4
        if degraded:
            x[4] = par.bias_prior_p
            x[5] = par.bias_prior_q
            x[6] = par.bias_prior_r
            s[st.ESTIMATE_YAW_BIAS] = 1.0
            p0b = par.p0_bias_degraded
        else:
            x[4:] = mean_g
            p0b = par.p0_bias
        if par.init_bias_forced:
            x[4] = par.init_bias_p
            x[5] = par.init_bias_q
            x[6] = par.init_bias_r
        for j in range(3):
            P[bias0 + j, bias0 + j] = p0b * p0b
        if s[st.ESTIMATE_YAW_BIAS] == 0.0:
            P[bias0 + 2, bias0 + 2] = 0.0
        h_n = s[st.H_N:st.H_N + 3]
        h_n[:] = quaternion_rotate(x[:4], mean_m / math.sqrt(mean_m @ mean_m))
        s[st.M_REF_NORM] = math.sqrt(mean_m @ mean_m)
        # the thesis' init-offset test (Section 4.4.1): the state starts with a given attitude error; the
        # field reference above keeps the mode-1 attitude, so only the estimate is wrong
        if par.init_offset_phi != 0.0 or par.init_offset_theta != 0.0 or par.init_offset_psi != 0.0:
            x[:4] = quaternion_of_euler(phi0 + par.init_offset_phi, theta0 + par.init_offset_theta,
                                        wrap(psi0 + par.init_offset_psi))
        if degraded:
            # the quietest window of a handled start is not still: take the dip (the angle between the
            # gravity direction and the field, which needs no attitude) and the field magnitude from every
            # usable mode-1 sample instead
            sine = min(1.0, max(-1.0, s[st.ALL_DIP_SINE]))
            cosine = math.sqrt(1.0 - sine * sine)
            h_n[0] = cosine * math.cos(s[st.DECLINATION])
            h_n[1] = cosine * math.sin(s[st.DECLINATION])
            h_n[2] = sine
            s[st.M_REF_NORM] = s[st.ALL_NORM]
        s[st.LAST_GYRO:st.LAST_GYRO + 3] = w
        report = s[st.INIT_REPORT:st.INIT_REPORT + 16]
        report[0] = s[st.T_WINDOW] if complete else np.nan
        report[1] = tk
        report[2] = 1.0 if degraded else 0.0
        report[3], report[4], report[5] = phi0, theta0, psi0
        report[6:9] = x[4:7]
        report[9:12] = h_n
        report[12] = s[st.M_REF_NORM]
        report[13] = s[st.BEST_SCORE]
        if par.single_mode > 0:
            new_mode = par.single_mode
        elif degraded and takeoff_condition:
            new_mode = M_AIR_GPS
            s[st.T_TAKEOFF] = tk
        else:
            new_mode = M_GROUND
        event[0], event[1], event[2] = tk, M_INIT, new_mode
        event[3] = R_INIT_DEGRADED if degraded else R_INIT_COMPLETE
        s[st.MODE] = new_mode
        if new_mode == M_AIR_GPS and code == GPS_VALID:
            s[st.T_LAST_GPS] = tk
        return flags

    @jit
    def propagate(s: np.ndarray, par: Any, w: np.ndarray, dt: float, sigma_g: float, k: int) -> None:
        """Heun prediction of q̂ and P over ``dt`` (thesis eqs. 4.8-4.11), then every 25th step the hygiene."""
        mekf = par.mekf
        x = s[st.X:st.X + 7]
        P = covariance_of(s, mekf)
        last_gyro = s[st.LAST_GYRO:st.LAST_GYRO + 3]
        estimate_yaw_bias = s[st.ESTIMATE_YAW_BIAS] != 0.0
        rw = par.sigma_bias_rw * par.sigma_bias_rw * dt
        predict(x, P, last_gyro, w, dt, sigma_g, rw, estimate_yaw_bias, mekf)
        last_gyro[:] = w
        if k % _HYGIENE_EVERY == 0 and math.isfinite(P.sum()):
            hygiene(P, x[:4], not estimate_yaw_bias, mekf)

    @jit
    def switch_mode(
        s: np.ndarray, par: Any, tk: float, code: int, ground_speed: float, takeoff_condition: bool, force_k: int,
        event: np.ndarray,
    ) -> int:
        """The mode machine after mode 1 (thesis Section 4.2): take-off, GPS lost / regained, landing, forced.

        A switch resets the lockout timers (a lockout needs continuous rejection within one mode) and is
        written into ``event``. Returns the mode of the step.
        """
        mode = int(s[st.MODE])
        new_mode = mode
        reason = 0
        if force_k > 0:
            new_mode = force_k
            reason = R_FORCED
            if new_mode == M_AIR_GPS and mode != M_AIR_GPS and mode != M_AIR_NO_GPS:
                s[st.T_TAKEOFF] = tk
        elif par.single_mode > 0:
            new_mode = mode
        elif mode == M_GROUND and takeoff_condition:
            new_mode = M_AIR_GPS
            reason = R_TAKEOFF
            s[st.T_TAKEOFF] = tk
        elif mode == M_AIR_GPS:
            if code == GPS_VALID:
                if ground_speed < par.land_speed and tk - s[st.T_TAKEOFF] > par.land_min_flight:
                    new_mode = M_LANDED
                    reason = R_LANDING
            elif tk - max(s[st.T_LAST_GPS], s[st.T_TAKEOFF]) > par.gps_dwell:
                new_mode = M_AIR_NO_GPS
                reason = R_GPS_LOST
        elif mode == M_AIR_NO_GPS and code == GPS_VALID:
            s[st.REGAIN_COUNT] += 1.0
            if s[st.REGAIN_COUNT] >= par.gps_regain:
                new_mode = M_AIR_GPS
                reason = R_GPS_REGAINED
        if code == GPS_VALID:
            s[st.T_LAST_GPS] = tk
        if new_mode != mode:
            event[0], event[1], event[2], event[3] = tk, mode, new_mode, reason
            s[st.REGAIN_COUNT] = 0.0
            s[st.MODE] = new_mode
            # a lockout needs continuous rejection within one mode: the updates change model at a switch, and
            # a sensor unused since (ground gravity before take-off, say) is not locked out
            s[st.REJECT_MAG] = np.nan
            s[st.REJECT_ACC] = np.nan
            s[st.REJECT_COURSE] = np.nan
            s[st.REJECT_WIND] = np.nan
        return new_mode

    @jit
    def magnetometer_update(
        s: np.ndarray, par: Any, tk: float, mode: int, submode: int, mk: np.ndarray, m_norm: float,
        innov: np.ndarray, row: int,
    ) -> tuple[int, int]:
        """Gated magnetometer update: heading on the ground (thesis eq. 4.14), the unit vector in the air (4.12).

        A reading whose magnitude is ``mag_norm_gate`` off the mode-1 reference is skipped (``MAG_DISTURBED``).
        Returns ``(flags, next innovation row)``.
        """
        if abs(m_norm / s[st.M_REF_NORM] - 1.0) > par.mag_norm_gate:
            return F_MAG_DISTURBED, row
        mekf = par.mekf
        x = s[st.X:st.X + 7]
        P = covariance_of(s, mekf)
        h_n = s[st.H_N:st.H_N + 3]
        ground = mode in (M_GROUND, M_LANDED)
        recovery = (not math.isnan(s[st.REJECT_MAG])) and tk - s[st.REJECT_MAG] >= par.lockout_mag
        if recovery:
            inflate(P, x[:4], par.recovery, mekf)
        if ground and not par.mag_ground_vector:
            eul = euler_of(x[:4])
            psi_m = level_heading(mk, eul[0], eul[1]) + math.atan2(h_n[1], h_n[0])
            psi_hat, Hy = h_yaw(x[:4])
            horizontal = math.sqrt(h_n[0] * h_n[0] + h_n[1] * h_n[1])
            sigma_psi = par.sigma_mag_ground / max(horizontal, 1e-3)
            nu = np.empty(1)
            nu[0] = wrap(psi_m - psi_hat)
            R = np.empty((1, 1))
            R[0, 0] = sigma_psi * sigma_psi
            accepted, nis, ratio, S = update(x, P, Hy.reshape(1, 4), nu, R, par.gate_dof1, recovery, mekf)
            sensor = S_MAG_HEADING
        else:
            if ground:
                sigma_m = par.sigma_mag_ground
            elif mode == M_AIR_NO_GPS:
                sigma_m = par.sigma_mag_no_gps
            else:
                sigma_m = par.sigma_mag_air
            h, H4 = h_vector(x[:4], h_n)
            nu = mk / m_norm - h
            R = (sigma_m * sigma_m) * _EYE3
            accepted, nis, ratio, S = update(x, P, H4, nu, R, par.gate_dof2, recovery, mekf)
            sensor = S_MAG_VECTOR
        row = log_innovation(innov, row, tk, sensor, mode, submode, nu, S, nis, ratio, accepted, recovery)
        flags, s[st.REJECT_MAG] = after_attempt(accepted, recovery, s[st.REJECT_MAG], tk, F_REJECTED_MAG)
        return flags, row

    @jit
    def gravity_update(
        s: np.ndarray, par: Any, tk: float, mode: int, submode: int, w: np.ndarray, f: np.ndarray, f_norm: float,
        innov: np.ndarray, row: int,
    ) -> tuple[int, int]:
        """Gated gravity-direction update (thesis eq. 4.13); in the air the specific force is first corrected
        for the centripetal term ``ω × (V, 0, 0)`` with the scaled IAS (thesis Section 4.3, ref. [42]).

        On the ground a specific force ``acc_norm_gate`` off ``g`` is skipped (``ACC_DYNAMIC``). Returns
        ``(flags, next innovation row)``.
        """
        ground = mode in (M_GROUND, M_LANDED)
        if ground and abs(f_norm / par.gravity - 1.0) > par.acc_norm_gate:
            return F_ACC_DYNAMIC, row
        mekf = par.mekf
        x = s[st.X:st.X + 7]
        P = covariance_of(s, mekf)
        if ground:
            y = -f / f_norm
            sigma_a = par.sigma_acc_ground
            sensor = S_GRAVITY
        else:
            speed = 0.0
            ias_f = s[st.IAS_F]
            if not math.isnan(ias_f) and ias_f >= par.ias_min:
                speed = (s[st.XW + 2] if s[st.WIND_READY] != 0.0 else 1.0) * ias_f
            rate = w - x[4:7]
            corrected = np.empty(3)
            corrected[0] = -f[0]
            corrected[1] = rate[2] * speed - f[1]
            corrected[2] = -rate[1] * speed - f[2]
            y = corrected / math.sqrt(corrected @ corrected)
            sigma_a = par.sigma_acc_no_gps if mode == M_AIR_NO_GPS else par.sigma_acc_air
            sensor = S_AIRSPEED_GRAVITY
        recovery = (not math.isnan(s[st.REJECT_ACC])) and tk - s[st.REJECT_ACC] >= par.lockout_acc
        if recovery:
            inflate(P, x[:4], par.recovery, mekf)
        h, H4 = h_gravity(x[:4])
        nu = y - h
        R = (sigma_a * sigma_a) * _EYE3
        accepted, nis, ratio, S = update(x, P, H4, nu, R, par.gate_dof2, recovery, mekf)
        row = log_innovation(innov, row, tk, sensor, mode, submode, nu, S, nis, ratio, accepted, recovery)
        flags, s[st.REJECT_ACC] = after_attempt(accepted, recovery, s[st.REJECT_ACC], tk, F_REJECTED_ACC)
        return flags, row

    @jit
    def wind_predict(s: np.ndarray, par: Any, tk: float) -> None:
        """Random-walk time update of the wind / pitot-scale covariance since its last update (Section 4.5.1)."""
        if math.isnan(s[st.T_WIND]):
            return
        dtw = tk - s[st.T_WIND]
        s[st.PW] += par.wind_q_speed ** 2 * dtw
        s[st.PW + 4] += par.wind_q_direction ** 2 * dtw
        s[st.PW + 8] += par.wind_q_scale ** 2 * dtw
        s[st.T_WIND] = tk

    @jit
    def course_update(
        s: np.ndarray, par: Any, tk: float, mode: int, submode: int, v_n: float, v_e: float, sideslip_k: float,
        innov: np.ndarray, row: int,
    ) -> tuple[int, int, int]:
        """Gated yaw update from the air-relative GPS course (thesis eq. 4.16) with the wind estimate's σ added.

        Below ``course_min_speed`` of air-relative ground speed it is skipped (``GPS_LOW_SPEED``). Returns
        ``(flags, next innovation row, submode)``: submode A when the course was accepted.
        """
        xw = s[st.XW:st.XW + 3]
        Pw = s[st.PW:st.PW + 9].reshape((3, 3))
        use_wind = par.wind_correction and s[st.WIND_UPDATES] > 0.0
        wind_speed = xw[0] if use_wind else 0.0
        chi, d_norm, J_w = course(v_n, v_e, wind_speed, xw[1])
        if d_norm < par.course_min_speed:
            return F_GPS_LOW_SPEED, row, submode
        mekf = par.mekf
        x = s[st.X:st.X + 7]
        P = covariance_of(s, mekf)
        if par.use_sideslip and not math.isnan(sideslip_k):
            chi -= sideslip_k
        r_chi = par.sigma_course0 ** 2 + par.sigma_vel_h ** 2 / (d_norm * d_norm)
        if use_wind:
            r_chi += J_w @ np.ascontiguousarray(Pw[:2, :2]) @ J_w
        recovery = (not math.isnan(s[st.REJECT_COURSE])) and tk - s[st.REJECT_COURSE] >= par.lockout_course
        if recovery:
            inflate(P, x[:4], par.recovery, mekf)
        psi_hat, Hy = h_yaw(x[:4])
        nu = np.empty(1)
        nu[0] = wrap(chi - psi_hat)
        R = np.empty((1, 1))
        R[0, 0] = r_chi
        accepted, nis, ratio, S = update(x, P, Hy.reshape(1, 4), nu, R, par.gate_dof1, recovery, mekf)
        row = log_innovation(innov, row, tk, S_COURSE, mode, SUB_A, nu, S, nis, ratio, accepted, recovery)
        flags, s[st.REJECT_COURSE] = after_attempt(accepted, recovery, s[st.REJECT_COURSE], tk, F_REJECTED_COURSE)
        return flags, row, SUB_A if accepted else submode

    @jit
    def wind_update(
        s: np.ndarray, par: Any, tk: float, mode: int, submode: int, gps_vel_k: np.ndarray, innov: np.ndarray,
        row: int,
    ) -> tuple[int, int]:
        """Gated update of the wind speed, direction and pitot scale from ``|v_GPS − w| = k · IAS`` (Sec. 4.5.1).

        Needs a filtered IAS above ``ias_min`` and 3 m/s of ground speed. The air-relative speed includes the
        vertical GPS velocity (still air vertically): in a climb the horizontal wind triangle (thesis Fig. 4.3)
        is off by ``1 − cos γ`` and can lock onto a false wind. The test is the shared
        :func:`innovation_test`. Returns ``(flags, next innovation row)``.
        """
        ias_f = s[st.IAS_F]
        v_n, v_e = gps_vel_k[0], gps_vel_k[1]
        ground_speed = math.sqrt(v_n * v_n + v_e * v_e)
        if math.isnan(ias_f) or ias_f < par.ias_min or ground_speed < _WIND_MIN_GROUND_SPEED:
            return 0, row
        if math.isnan(s[st.T_WIND]):
            s[st.T_WIND] = tk
        xw = s[st.XW:st.XW + 3]
        Pw = s[st.PW:st.PW + 9].reshape((3, 3))
        cw, sw = math.cos(xw[1]), math.sin(xw[1])
        d_n = v_n - xw[0] * cw
        d_e = v_e - xw[0] * sw
        v_d = gps_vel_k[2] if math.isfinite(gps_vel_k[2]) else 0.0
        dn = math.sqrt(d_n * d_n + d_e * d_e + v_d * v_d)
        if not dn > 1e-6:
            return 0, row
        Hw = np.empty((1, 3))
        Hw[0, 0] = (d_n * cw + d_e * sw) / dn
        Hw[0, 1] = xw[0] * (d_e * cw - d_n * sw) / dn
        Hw[0, 2] = ias_f
        R_w = np.empty((1, 1))
        R_w[0, 0] = xw[2] * xw[2] * par.sigma_ias ** 2 + par.sigma_vel_h ** 2
        nu_w = np.empty(1)
        nu_w[0] = -(xw[2] * ias_f - dn)
        recovery = (not math.isnan(s[st.REJECT_WIND])) and tk - s[st.REJECT_WIND] >= par.lockout_course
        if recovery:
            Pw[0, 0] += 4.0
            Pw[1, 1] += (math.pi / 6.0) ** 2
            Pw[2, 2] += 0.0025
        PH = Pw @ np.ascontiguousarray(Hw.T)
        S_w, _, nis_w, ratio_w, accepted_w = innovation_test(Hw, PH, nu_w, R_w, par.gate_dof1, recovery)
        if accepted_w:
            Kw = PH[:, 0] / S_w[0, 0]
            xw += Kw * nu_w[0]
            Aw = np.eye(3) - np.outer(Kw, Hw[0])
            Pw[:, :] = Aw @ Pw @ Aw.T + R_w[0, 0] * np.outer(Kw, Kw)
            Pw[:, :] = 0.5 * (Pw + Pw.T)
            if xw[0] < 0.0:
                xw[0] = -xw[0]
                xw[1] += math.pi
                Pw[0, 1] = -Pw[0, 1]
                Pw[1, 0] = -Pw[1, 0]
                Pw[0, 2] = -Pw[0, 2]
                Pw[2, 0] = -Pw[2, 0]
            xw[1] = wrap(xw[1])
            s[st.WIND_UPDATES] += 1.0
            chi_ground = math.atan2(v_e, v_n)
            s[st.SPREAD_C] += math.cos(chi_ground)
            s[st.SPREAD_S] += math.sin(chi_ground)
            spread = 1.0 - math.sqrt(s[st.SPREAD_C] ** 2 + s[st.SPREAD_S] ** 2) / s[st.WIND_UPDATES]
            ready = (
                s[st.WIND_UPDATES] >= par.wind_ready_updates
                and math.sqrt(Pw[0, 0]) <= par.wind_ready_sigma
                and spread >= par.wind_ready_spread
            )
            s[st.WIND_READY] = 1.0 if ready else 0.0
        flags, s[st.REJECT_WIND] = after_attempt(accepted_w, recovery, s[st.REJECT_WIND], tk, F_REJECTED_WIND)
        row = log_innovation(innov, row, tk, S_WIND, mode, submode, nu_w, S_w, nis_w, ratio_w, accepted_w,
                             recovery)
        return flags, row

    @jit
    def write_output(s: np.ndarray, par: Any, out: np.ndarray, submode: int, flags: int, n_innov: int) -> None:
        """Fill ``out`` from the state after the step (the estimate is NaN while mode 1 runs)."""
        mode = int(s[st.MODE])
        out[st.O_Q:st.O_COV + 19] = np.nan
        if mode != M_INIT:
            out[st.O_Q:st.O_Q + 4] = s[st.X:st.X + 4]
            out[st.O_BIAS:st.O_BIAS + 3] = s[st.X + 4:st.X + 7]
            store_covariance(out[st.O_COV:st.O_COV + 19], covariance_of(s, par.mekf), par.mekf)
        out[st.O_MODE] = mode
        out[st.O_SUBMODE] = submode
        out[st.O_FLAGS] = flags
        if s[st.WIND_UPDATES] > 0.0:
            out[st.O_WIND] = s[st.XW]
            out[st.O_WIND + 1] = s[st.XW + 1]
            out[st.O_WIND + 2] = s[st.XW + 2]
            out[st.O_WIND + 3] = math.sqrt(s[st.PW])
            out[st.O_WIND + 4] = math.sqrt(s[st.PW + 4])
            out[st.O_WIND + 5] = math.sqrt(s[st.PW + 8])
        else:
            out[st.O_WIND:st.O_WIND + 6] = np.nan
        out[st.O_READY] = s[st.WIND_READY]
        out[st.O_N_INNOV] = n_innov

    @jit
    def step(
        s: np.ndarray, par: Any, tk: float, gyro_k: np.ndarray, acc_k: np.ndarray, mag_k: np.ndarray,
        mag_new_k: bool, ias_k: float, throttle_k: float, sideslip_k: float, code_k: int, gps_vel_k: np.ndarray,
        force_k: int, out: np.ndarray, innov: np.ndarray,
    ) -> None:
        """Advance the state ``s`` by one IMU sample in place (thesis Sections 4.2-4.5).

        Parameters
        ----------
        s : (STATE_SIZE,) float array
            The filter state (:mod:`.state`), updated in place.
        par : FilterParameters
            The tuning.
        tk : float
            IMU time stamp, s.
        gyro_k, acc_k : (3,) float arrays
            Body rates (rad/s) and specific force (m/s²); non-finite values are flagged and not used.
        mag_k : (3,) float array
            Magnetometer reading attached to this step (any unit; NaN when none); the state's hard-iron offset
            is subtracted from it.
        mag_new_k : bool
            Whether ``mag_k`` is a new reading.
        ias_k, throttle_k, sideslip_k : float
            Held air data (m/s), throttle (0-1) and sideslip (rad); NaN when the log has none.
        code_k : int
            GPS code of the epoch attached to this step (:data:`GPS_NONE` when none).
        gps_vel_k : (3,) float array
            Its NED velocity, m/s.
        force_k : int
            Forced mode (0: automatic switching).
        out : (OUTPUT_SIZE,) float array
            Written with the step's output (:data:`~.state.OUTPUT_FIELDS`).
        innov : (4, 15) float array
            The step's innovation rows (``out[O_N_INNOV]`` of them).
        """
        k = int(s[st.STEP])
        s[st.STEP] = k + 1
        out[st.O_EVENT:st.O_EVENT + 4] = np.nan
        event = out[st.O_EVENT:st.O_EVENT + 4]
        if k == 0:
            s[st.T_FIRST] = tk
        dt = 0.0
        if not math.isnan(s[st.T_PREV]):
            dt = tk - s[st.T_PREV]
            if not dt > 0.0:
                write_output(s, par, out, SUB_NONE, F_TIME_NONMONOTONIC, 0)
                return
        s[st.T_PREV] = tk
        if mag_new_k:
            mag_k = mag_k - s[st.HARD_IRON:st.HARD_IRON + 3]

        w, sigma_g, flags, gyro_ok, f_norm, acc_ok, acc_saturated, m_norm, mag_ok = screen_sensors(
            s, par, tk, dt, gyro_k, acc_k, mag_k, mag_new_k)
        takeoff_condition = filter_airspeed(s, par, dt, ias_k, throttle_k, acc_k, acc_ok)
        code = code_k if par.use_gps else GPS_NONE
        if code == GPS_INVALID:
            flags |= F_GPS_INVALID
        elif code == GPS_STALE:
            flags |= F_GPS_STALE

        if int(s[st.MODE]) == M_INIT:
            flags |= initialise(s, par, tk, w, acc_k, f_norm, mag_k, m_norm, gyro_ok, acc_ok, mag_ok,
                                takeoff_condition, code, event)
            write_output(s, par, out, SUB_NONE, flags, 0)
            return

        mekf = par.mekf
        x = s[st.X:st.X + 7]
        P = covariance_of(s, mekf)
        last_gyro = s[st.LAST_GYRO:st.LAST_GYRO + 3]
        x_prev = x.copy()
        P_prev = P.copy()
        gyro_prev = last_gyro.copy()
        propagate(s, par, w, dt, sigma_g, k)

        ground_speed = math.sqrt(gps_vel_k[0] ** 2 + gps_vel_k[1] ** 2)
        mode = switch_mode(s, par, tk, code, ground_speed, takeoff_condition, force_k, event)

        # updates, in this order: magnetometer, then gravity or course and wind
        submode = SUB_B if mode == M_AIR_GPS else SUB_NONE
        row = 0
        if mag_new_k and mag_ok:
            attempt_flags, row = magnetometer_update(s, par, tk, mode, submode, mag_k, m_norm, innov, row)
            flags |= attempt_flags
        ground = mode in (M_GROUND, M_LANDED)
        gravity_mode = ground or mode == M_AIR_NO_GPS or (mode == M_AIR_GPS and par.air_gravity)
        if gravity_mode and acc_ok and not acc_saturated:
            attempt_flags, row = gravity_update(s, par, tk, mode, submode, w, acc_k, f_norm, innov, row)
            flags |= attempt_flags
        if mode == M_AIR_GPS and code == GPS_VALID:
            wind_predict(s, par, tk)
            attempt_flags, row, submode = course_update(s, par, tk, mode, submode, gps_vel_k[0], gps_vel_k[1],
                                                        sideslip_k, innov, row)
            flags |= attempt_flags
            attempt_flags, row = wind_update(s, par, tk, mode, submode, gps_vel_k, innov, row)
            flags |= attempt_flags

        # a step that produced a non-finite value is reverted (NUMERIC_FAULT)
        if not (math.isfinite(x.sum()) and math.isfinite(P.sum())):
            x[:] = x_prev
            P[:, :] = P_prev
            last_gyro[:] = gyro_prev
            flags |= F_NUMERIC_FAULT
        write_output(s, par, out, submode, flags, row)

    return SimpleNamespace(
        step=step,
        covariance_of=covariance_of,
        screen_sensors=screen_sensors,
        filter_airspeed=filter_airspeed,
        initialise=initialise,
        propagate=propagate,
        switch_mode=switch_mode,
        magnetometer_update=magnetometer_update,
        gravity_update=gravity_update,
        wind_predict=wind_predict,
        course_update=course_update,
        wind_update=wind_update,
        write_output=write_output,
        updates=updates,
        kernels=kernels,
    )
