"""The whole-log loop of the multi-mode attitude EKF and the wind EKF (thesis Sections 4.2-4.5).

See docs/theory/attitude-filters.md.

One function runs a prepared log (the per-IMU-step arrays of :mod:`.samples`) from the first sample to
the last: mode-1 averaging, the Heun prediction, the mode switches, the gated updates with lockout
recovery, the wind / pitot-scale filter and the status flags. It is written in the NumPy subset that
numba compiles; :func:`build_filter` makes the NumPy and the compiled backends from the same source.

The tuning arrives as one float vector whose layout is given by the ``PAR_*`` indices below (filled by
:func:`uavtrack.estimation.attitude.runner.parameter_vector`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np

from .flags import EventReason, Mode, Sensor, StatusFlag, Submode
from .kernels import build_kernels

__all__ = ["INNOVATION_COLUMNS", "N_PARAMETERS", "build_filter"]

(
    PAR_INIT_S, PAR_STILL_GYRO, PAR_STILL_ACC, PAR_INIT_TIMEOUT, PAR_BIAS_PRIOR_P, PAR_BIAS_PRIOR_Q,
    PAR_BIAS_PRIOR_R, PAR_DECLINATION, PAR_SIGMA_GYRO, PAR_SIGMA_BIAS_RW, PAR_ESTIMATE_YAW_BIAS,
    PAR_SIGMA_MAG_GROUND, PAR_SIGMA_MAG_AIR, PAR_SIGMA_MAG_NO_GPS, PAR_MAG_GROUND_VECTOR,
    PAR_SIGMA_ACC_GROUND, PAR_SIGMA_ACC_NO_GPS, PAR_ACC_NORM_GATE, PAR_MAG_NORM_GATE, PAR_SIGMA_COURSE0,
    PAR_SIGMA_VEL_H, PAR_COURSE_MIN_SPEED, PAR_TAKEOFF_FX, PAR_TAKEOFF_THROTTLE, PAR_TAKEOFF_IAS,
    PAR_GPS_DWELL, PAR_GPS_REGAIN, PAR_LAND_SPEED, PAR_LAND_MIN_FLIGHT, PAR_IAS_MIN, PAR_IAS_TAU,
    PAR_GATE_DOF1, PAR_GATE_DOF2, PAR_LOCKOUT_ACC, PAR_LOCKOUT_MAG, PAR_LOCKOUT_COURSE, PAR_RECOVERY,
    PAR_P0_ATTITUDE, PAR_P0_BIAS, PAR_P0_BIAS_DEGRADED, PAR_WIND_CORRECTION, PAR_SIGMA_IAS,
    PAR_WIND_Q_SPEED, PAR_WIND_Q_DIRECTION, PAR_WIND_Q_SCALE, PAR_WIND_READY_UPDATES, PAR_WIND_READY_SIGMA,
    PAR_WIND_READY_SPREAD, PAR_DT_GAP, PAR_GYRO_RANGE, PAR_ACC_RANGE, PAR_SINGLE_MODE, PAR_USE_GPS,
    PAR_GRAVITY, PAR_USE_SIDESLIP, PAR_AIR_GRAVITY, PAR_SIGMA_ACC_AIR, PAR_MEKF,
    PAR_INIT_BIAS_FORCED, PAR_INIT_BIAS_P, PAR_INIT_BIAS_Q, PAR_INIT_BIAS_R,
    PAR_INIT_OFFSET_PHI, PAR_INIT_OFFSET_THETA, PAR_INIT_OFFSET_PSI,
) = range(65)
N_PARAMETERS = 65
"""Length of the parameter vector."""

INNOVATION_COLUMNS = (
    "t_s", "sensor", "mode", "submode", "dof", "nu_0", "nu_1", "nu_2", "s_0", "s_1", "s_2",
    "nis", "test_ratio", "accepted", "recovery",
)
"""Columns of the innovation log (docs/theory/attitude-filters.md, gating and NIS): one row per update attempt."""

_N_INNOVATION = len(INNOVATION_COLUMNS)
_MAX_EVENTS = 1024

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
F_RECOVERY = int(StatusFlag.RECOVERY)
F_NUMERIC_FAULT = int(StatusFlag.NUMERIC_FAULT)

M_INIT, M_GROUND, M_AIR_GPS, M_AIR_NO_GPS, M_LANDED = (int(m) for m in Mode)
SUB_NONE, SUB_A, SUB_B = (int(s) for s in Submode)
S_MAG_VECTOR, S_MAG_HEADING, S_GRAVITY, S_AIRSPEED_GRAVITY, S_COURSE, S_WIND = (int(s) for s in Sensor)
R_INIT_COMPLETE, R_INIT_DEGRADED, R_TAKEOFF, R_GPS_LOST, R_GPS_REGAINED, R_LANDING, R_FORCED = (
    int(r) for r in EventReason
)

GPS_NONE, GPS_VALID, GPS_INVALID, GPS_STALE = 0, 1, 2, 3
"""Per-step GPS codes of the prepared samples."""

_INVALID_GYRO_SIGMA = 0.1
_SATURATED_GYRO_SIGMA = 0.5
_MIN_STILL_TEST_S = 0.5
_HYGIENE_EVERY = 25
_EYE3 = np.eye(3)
_EYE4 = np.eye(4)
_EYE6 = np.eye(6)
_EYE7 = np.eye(7)


def build_filter(jit: Callable[[Callable[..., Any]], Callable[..., Any]]) -> SimpleNamespace:
    """Build the filter loop and its helpers with ``jit`` (identity or ``numba.njit``)."""
    kernels = build_kernels(jit)
    heun_step = kernels.heun_step
    h_vector = kernels.h_vector
    h_gravity = kernels.h_gravity
    h_yaw = kernels.h_yaw
    course = kernels.course
    euler_of = kernels.euler_of
    quaternion_of_euler = kernels.quaternion_of_euler
    level_heading = kernels.level_heading
    wrap = kernels.wrap
    inverse_small = kernels.inverse_small
    rotation_ned_to_body = kernels.rotation_ned_to_body
    quaternion_product = kernels.quaternion_product
    quaternion_conjugate = kernels.quaternion_conjugate
    xi_matrix = kernels.xi_matrix

    @jit
    def log_innovation(
        innov: np.ndarray, row: int, t: float, sensor: int, mode: int, submode: int, nu: np.ndarray,
        S: np.ndarray, nis: float, ratio: float, accepted: bool, recovery: bool,
    ) -> int:
        """Write one row of the innovation log; returns the next free row."""
        m = nu.shape[0]
        innov[row, 0] = t
        innov[row, 1] = sensor
        innov[row, 2] = mode
        innov[row, 3] = submode
        innov[row, 4] = 2.0 if m == 3 else 1.0
        for j in range(3):
            innov[row, 5 + j] = nu[j] if j < m else np.nan
            innov[row, 8 + j] = S[j, j] if j < m else np.nan
        innov[row, 11] = nis
        innov[row, 12] = ratio
        innov[row, 13] = 1.0 if accepted else 0.0
        innov[row, 14] = 1.0 if recovery else 0.0
        return row + 1

    @jit
    def after_attempt(accepted: bool, recovery: bool, rejected_since: float, t: float, rejected_flag: int
                      ) -> tuple[int, float]:
        """Flags of an update attempt and the new start of its continuous rejection (lockout recovery)."""
        flags = 0
        since = np.nan
        if not accepted:
            flags |= rejected_flag
            since = t if math.isnan(rejected_since) else rejected_since
        if recovery:
            flags |= F_RECOVERY
            since = np.nan
        return flags, since

    @jit
    def inflate_attitude(P: np.ndarray, q: np.ndarray, sigma: float) -> None:
        """Add ``sigma²`` per attitude axis mapped through ``½Ξ(q)`` (lockout recovery, initial covariance)."""
        half_xi = 0.5 * xi_matrix(q)
        P[:4, :4] += (sigma * sigma) * (half_xi @ half_xi.T)

    @jit
    def normalize_and_project(x: np.ndarray, P: np.ndarray) -> None:
        """Normalize q and project the quaternion block, ``P ← J P Jᵀ``, ``J = (I − q̂q̂ᵀ)/|q|`` (covariance hygiene)."""
        q = x[:4].copy()
        norm = math.sqrt(q @ q)
        q /= norm
        x[:4] = q
        J = (_EYE4 - q.reshape(4, 1) * q.reshape(1, 4)) / norm
        P[:4, :] = J @ P[:4, :]
        P[:, :4] = np.ascontiguousarray(P[:, :4]) @ J

    @jit
    def covariance_hygiene(P: np.ndarray, q: np.ndarray, fixed_yaw_bias: bool) -> None:
        """Floor the tangent eigenvalues at 1e-12 when ``P + blockdiag(q̂q̂ᵀ, ·)`` is not definite (hygiene)."""
        completed = P.copy()
        completed[:4, :4] += np.outer(q, q)
        if fixed_yaw_bias:
            completed[6, 6] += 1.0
        values, vectors = np.linalg.eigh(completed)
        if values.min() > 1e-12:
            return
        values = np.maximum(values, 1e-12)
        repaired = (vectors * values) @ vectors.T
        repaired[:4, :4] -= np.outer(q, q)
        if fixed_yaw_bias:
            repaired[6, :] = 0.0
            repaired[:, 6] = 0.0
        P[:, :] = 0.5 * (repaired + repaired.T)

    @jit
    def innovation_test(
        H: np.ndarray, PHt: np.ndarray, nu: np.ndarray, R: np.ndarray, gate: float, force: bool,
    ) -> tuple[Any, Any, float, float, bool]:
        """``S = H P Hᵀ + R``, its inverse, the NIS and the gate test; ``force`` accepts any finite ratio."""
        S = H @ PHt + R
        S_inv = inverse_small(S)
        nis = nu @ S_inv @ nu
        ratio = nis / gate
        accept = math.isfinite(ratio) and (ratio <= 1.0 or force)
        return S, S_inv, nis, ratio, accept

    @jit
    def gated_update(
        x: np.ndarray, P: np.ndarray, H4: np.ndarray, nu: np.ndarray, R: np.ndarray, gate: float, force: bool,
    ) -> tuple[bool, float, float, Any]:
        """Gated Joseph-form update of the additive state with a measurement of q only (thesis eq. 4.15).

        Returns ``(accepted, nis, test_ratio, S)``. With ``force`` the sample is applied whatever its
        test ratio (lockout recovery).
        """
        PHt = np.ascontiguousarray(P[:, :4]) @ np.ascontiguousarray(H4.T)
        S, S_inv, nis, ratio, accept = innovation_test(H4, np.ascontiguousarray(PHt[:4, :]), nu, R, gate, force)
        if not accept:
            return False, nis, ratio, S
        K = PHt @ S_inv
        x += K @ nu
        A = _EYE7.copy()
        A[:, :4] -= K @ H4
        P[:, :] = A @ P @ np.ascontiguousarray(A.T) + K @ R @ np.ascontiguousarray(K.T)
        normalize_and_project(x, P)
        P[:, :] = 0.5 * (P + P.T)
        return True, nis, ratio, S

    @jit
    def gated_update_mekf(
        x: np.ndarray, P: np.ndarray, H4: np.ndarray, nu: np.ndarray, R: np.ndarray, gate: float, force: bool,
    ) -> tuple[bool, float, float, Any]:
        """Gated Joseph-form update of the MEKF error state ``(δθ, δb)`` (MEKF variant), then the reset.

        ``H_θ = H_q · ½Ξ(q̂)``; after the update ``q̂ ← normalize(q̂ ⊗ (1, ½δθ))`` and ``b ← b + δb``.
        """
        H = np.zeros((H4.shape[0], 6))
        H[:, :3] = H4 @ (0.5 * xi_matrix(x[:4]))
        PHt = P @ np.ascontiguousarray(H.T)
        S, S_inv, nis, ratio, accept = innovation_test(H, PHt, nu, R, gate, force)
        if not accept:
            return False, nis, ratio, S
        K = PHt @ S_inv
        dx = K @ nu
        A = _EYE6 - K @ H
        P[:, :] = A @ P @ np.ascontiguousarray(A.T) + K @ R @ np.ascontiguousarray(K.T)
        P[:, :] = 0.5 * (P + P.T)
        half = np.empty(4)
        half[0] = 1.0
        half[1], half[2], half[3] = 0.5 * dx[0], 0.5 * dx[1], 0.5 * dx[2]
        q = quaternion_product(x[:4], half)
        x[:4] = q / math.sqrt(q @ q)
        x[4:] += dx[3:]
        return True, nis, ratio, S

    @jit
    def update(
        x: np.ndarray, P: np.ndarray, H4: np.ndarray, nu: np.ndarray, R: np.ndarray, gate: float, force: bool,
        mekf: bool,
    ) -> tuple[bool, float, float, Any]:
        """The gated update of the variant in use."""
        if mekf:
            return gated_update_mekf(x, P, H4, nu, R, gate, force)
        return gated_update(x, P, H4, nu, R, gate, force)

    @jit
    def inflate(P: np.ndarray, q: np.ndarray, sigma: float, mekf: bool) -> None:
        """Add ``sigma²`` per attitude axis (lockout recovery, P0)."""
        if mekf:
            for j in range(3):
                P[j, j] += sigma * sigma
        else:
            inflate_attitude(P, q, sigma)

    @jit
    def mekf_transition(q: np.ndarray, w_k: np.ndarray, w_k1: np.ndarray, dt: float) -> tuple[Any, Any, Any]:
        """MEKF transition of the error state ``(δθ, δb)`` over one Heun step (MEKF variant).

        Returns the normalized ``q̂_{k+1}``, ``F = [[R(Δq)ᵀ, G_θ], [0, I]]`` with ``Δq = q̂_k* ⊗ q̂_{k+1}`` and the
        exact ``G_θ = 2 Ξ(q̂_{k+1})ᵀ G_k / |q_{k+1}|``.
        """
        q1, _, G = heun_step(q, w_k, w_k1, dt)
        norm = math.sqrt(q1 @ q1)
        q_next = q1 / norm
        delta = quaternion_product(quaternion_conjugate(q), q_next)
        F = _EYE6.copy()
        F[:3, :3] = rotation_ned_to_body(delta)
        G_theta = 2.0 * (np.ascontiguousarray(xi_matrix(q_next).T) @ G) / norm
        F[:3, 3:] = G_theta
        return q_next, F, G_theta

    @jit
    def predict(
        x: np.ndarray, P: np.ndarray, w0: np.ndarray, w1: np.ndarray, dt: float, sigma_g: float, rw: float,
        estimate_yaw_bias: bool, mekf: bool,
    ) -> None:
        """Heun step of q̂ and the covariance prediction of either variant (thesis eq. 4.11)."""
        q_prev = x[:4].copy()
        b = x[4:7]
        if mekf:
            q_next, F, G_theta = mekf_transition(q_prev, w0 - b, w1 - b, dt)
            P[:, :] = F @ P @ np.ascontiguousarray(F.T)
            P[:3, :3] += (sigma_g * sigma_g) * (G_theta @ np.ascontiguousarray(G_theta.T))
            P[3, 3] += rw
            P[4, 4] += rw
            if estimate_yaw_bias:
                P[5, 5] += rw
            P[:, :] = 0.5 * (P + P.T)
            x[:4] = q_next
            return
        q1, Phi, G = heun_step(q_prev, w0 - b, w1 - b, dt)
        F = _EYE7.copy()
        F[:4, :4] = Phi
        F[:4, 4:] = G
        P[:, :] = F @ P @ np.ascontiguousarray(F.T)
        P[:4, :4] += (sigma_g * sigma_g) * (G @ np.ascontiguousarray(G.T))
        P[4, 4] += rw
        P[5, 5] += rw
        if estimate_yaw_bias:
            P[6, 6] += rw
        x[:4] = q1
        normalize_and_project(x, P)
        P[:, :] = 0.5 * (P + P.T)

    @jit
    def hygiene(P: np.ndarray, q: np.ndarray, fixed_yaw_bias: bool, mekf: bool) -> None:
        """Eigenvalue floor of the covariance of either variant (covariance hygiene)."""
        if not mekf:
            covariance_hygiene(P, q, fixed_yaw_bias)
            return
        completed = P.copy()
        if fixed_yaw_bias:
            completed[5, 5] += 1.0
        values, vectors = np.linalg.eigh(completed)
        if values.min() > 1e-12:
            return
        repaired = (vectors * np.maximum(values, 1e-12)) @ vectors.T
        if fixed_yaw_bias:
            repaired[5, :] = 0.0
            repaired[:, 5] = 0.0
        P[:, :] = 0.5 * (repaired + repaired.T)

    @jit
    def store_covariance(out: np.ndarray, P: np.ndarray, mekf: bool) -> None:
        """Keep the attitude block (4×4 additive, 3×3 MEKF, flattened) and the bias variances of one step.

        The σ in body axes are formed from these after the loop, vectorized (:func:`covariance_sigmas`).
        """
        if mekf:
            out[:9] = P[:3, :3].ravel()
            out[16], out[17], out[18] = P[3, 3], P[4, 4], P[5, 5]
        else:
            out[:16] = P[:4, :4].ravel()
            out[16], out[17], out[18] = P[4, 4], P[5, 5], P[6, 6]

    @jit
    def quaternion_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``R_nb(q) v`` (body to NED)."""
        return rotation_ned_to_body(q).T @ v

    @jit
    def filter_log(
        t: np.ndarray, gyro: np.ndarray, acc: np.ndarray, mag: np.ndarray, mag_new: np.ndarray,
        ias: np.ndarray, throttle: np.ndarray, sideslip: np.ndarray, gps_code: np.ndarray, gps_vel: np.ndarray,
        force_mode: np.ndarray, par: np.ndarray,
    ) -> tuple[Any, ...]:
        """Run the filter over every IMU step (thesis Sections 4.2-4.5; docs/theory/attitude-filters.md).

        Returns ``(q, bias, sigma, mode, submode, flags, wind, wind_ready, events, n_events, innovations,
        n_innovations, init_report)``; ``q``, ``bias`` and ``sigma`` are NaN until mode 1 ends.
        """
        n = t.shape[0]
        g0 = par[PAR_GRAVITY]
        q_out = np.full((n, 4), np.nan)
        b_out = np.full((n, 3), np.nan)
        sig_out = np.full((n, 19), np.nan)
        mode_out = np.zeros(n, dtype=np.int64)
        sub_out = np.zeros(n, dtype=np.int64)
        flag_out = np.zeros(n, dtype=np.int64)
        wind_out = np.full((n, 6), np.nan)
        ready_out = np.zeros(n, dtype=np.bool_)
        events = np.zeros((_MAX_EVENTS, 4))
        n_events = 0
        innov = np.full((3 * n + 4, _N_INNOVATION), np.nan)
        n_innov = 0
        init_report = np.full(16, np.nan)

        estimate_yaw_bias = par[PAR_ESTIMATE_YAW_BIAS] > 0.5
        single_mode = int(par[PAR_SINGLE_MODE])
        use_gps = par[PAR_USE_GPS] > 0.5
        gate1 = par[PAR_GATE_DOF1]
        gate2 = par[PAR_GATE_DOF2]

        mekf = par[PAR_MEKF] > 0.5
        n_err = 6 if mekf else 7
        bias0 = 3 if mekf else 4
        x = np.zeros(7)
        x[0] = 1.0
        P = np.zeros((n_err, n_err))
        xw = np.zeros(3)
        xw[0], xw[2] = 1.0, 1.0
        Pw = np.zeros((3, 3))
        Pw[0, 0], Pw[1, 1], Pw[2, 2] = 25.0, math.pi * math.pi, 0.01
        wind_updates = 0
        spread_c, spread_s = 0.0, 0.0
        wind_ready = False
        t_wind = np.nan
        h_n = np.zeros(3)
        m_ref_norm = 1.0

        mode = M_INIT
        last_gyro = np.zeros(3)
        have_gyro = False
        gyro_invalid_since = np.nan
        ias_f = np.nan
        t_prev = np.nan
        t_takeoff = np.nan
        t_last_gps = -np.inf
        regain_count = 0
        reject_mag = np.nan
        reject_acc = np.nan
        reject_course = np.nan
        reject_wind = np.nan

        # mode-1 running means and variances (Welford; thesis eq. 4.3 for the means)
        t_window = np.nan
        count = 0
        mean_g = np.zeros(3)
        m2_g = np.zeros(3)
        mean_a = np.zeros(3)
        m2_a = np.zeros(3)
        mean_m = np.zeros(3)
        best_score = np.inf
        best_g = np.zeros(3)
        best_a = np.zeros(3)
        best_m = np.zeros(3)
        all_count = 0
        all_dip_sine = 0.0
        all_norm = 0.0
        t_first = t[0] if n > 0 else 0.0

        for k in range(n):
            tk = t[k]
            flags = 0
            dt = 0.0
            if not math.isnan(t_prev):
                dt = tk - t_prev
                if not dt > 0.0:
                    flag_out[k] = F_TIME_NONMONOTONIC
                    mode_out[k] = mode
                    if k > 0:
                        q_out[k] = q_out[k - 1]
                        b_out[k] = b_out[k - 1]
                        sig_out[k] = sig_out[k - 1]
                        wind_out[k] = wind_out[k - 1]
                        ready_out[k] = ready_out[k - 1]
                    continue
            t_prev = tk

            # gyro sample: validity, saturation, gaps (bad-input rules)
            sigma_g = par[PAR_SIGMA_GYRO]
            w = gyro[k].copy()
            if math.isfinite(w[0]) and math.isfinite(w[1]) and math.isfinite(w[2]):
                gyro_invalid_since = np.nan
                limit = 0.98 * par[PAR_GYRO_RANGE]
                if max(abs(w[0]), abs(w[1]), abs(w[2])) >= limit:
                    w = np.minimum(np.maximum(w, -limit), limit)
                    sigma_g = _SATURATED_GYRO_SIGMA
                    flags |= F_SATURATED_GYRO
                gyro_ok = True
            else:
                w = last_gyro.copy()
                sigma_g = _INVALID_GYRO_SIGMA
                flags |= F_GYRO_INVALID
                if math.isnan(gyro_invalid_since):
                    gyro_invalid_since = tk
                if tk - gyro_invalid_since >= 1.0:
                    flags |= F_DEGRADED
                gyro_ok = False
            if dt > par[PAR_DT_GAP]:
                sigma_g = max(sigma_g, _INVALID_GYRO_SIGMA)
                flags |= F_TIME_GAP
            if not have_gyro:
                last_gyro = w.copy()
                have_gyro = gyro_ok

            f = acc[k]
            f_norm = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
            acc_ok = math.isfinite(f_norm) and f_norm > 0.0
            acc_saturated = False
            if not acc_ok:
                flags |= F_ACC_INVALID
            elif max(abs(f[0]), abs(f[1]), abs(f[2])) >= 0.98 * par[PAR_ACC_RANGE]:
                acc_saturated = True
                flags |= F_SATURATED_ACC
            mk = mag[k]
            m_norm = math.sqrt(mk[0] * mk[0] + mk[1] * mk[1] + mk[2] * mk[2])
            mag_ok = math.isfinite(m_norm) and m_norm > 0.0
            if mag_new[k] and not mag_ok:
                flags |= F_MAG_INVALID

            if not math.isnan(ias[k]):
                if math.isnan(ias_f):
                    ias_f = ias[k]
                else:
                    ias_f += (1.0 - math.exp(-dt / par[PAR_IAS_TAU])) * (ias[k] - ias_f)
            if math.isnan(throttle[k]):
                throttle_high = (not math.isnan(ias_f)) and ias_f >= par[PAR_TAKEOFF_IAS]
            else:
                throttle_high = throttle[k] > par[PAR_TAKEOFF_THROTTLE]
            takeoff_condition = acc_ok and f[0] > par[PAR_TAKEOFF_FX] and throttle_high

            code = gps_code[k] if use_gps else GPS_NONE
            if code == GPS_INVALID:
                flags |= F_GPS_INVALID
            elif code == GPS_STALE:
                flags |= F_GPS_STALE

            # ---------------- mode 1: initialization (thesis eqs. 4.3-4.5) ----------------
            if mode == M_INIT:
                usable = gyro_ok and acc_ok and mag_ok
                if usable and abs(f_norm / g0 - 1.0) <= par[PAR_ACC_NORM_GATE]:
                    all_count += 1
                    all_dip_sine += (-(f @ mk) / (f_norm * m_norm) - all_dip_sine) / all_count
                    all_norm += (m_norm - all_norm) / all_count
                if usable:
                    if count == 0:
                        t_window = tk
                    count += 1
                    dg = w - mean_g
                    mean_g += dg / count
                    m2_g += dg * (w - mean_g)
                    da = f - mean_a
                    mean_a += da / count
                    m2_a += da * (f - mean_a)
                    mean_m += (mk - mean_m) / count
                    if tk - t_window >= _MIN_STILL_TEST_S and count > 2:
                        std_g = math.sqrt(m2_g.max() / (count - 1))
                        std_a = math.sqrt(m2_a.max() / (count - 1))
                        score = max(std_g / par[PAR_STILL_GYRO], std_a / par[PAR_STILL_ACC])
                        if score < best_score:
                            best_score = score
                            best_g[:] = mean_g
                            best_a[:] = mean_a
                            best_m[:] = mean_m
                        if score > 1.0:
                            flags |= F_INIT_RESTART
                            count = 0
                            mean_g[:] = 0.0
                            m2_g[:] = 0.0
                            mean_a[:] = 0.0
                            m2_a[:] = 0.0
                            mean_m[:] = 0.0
                complete = count > 0 and tk - t_window >= par[PAR_INIT_S]
                timeout = tk - t_first >= par[PAR_INIT_TIMEOUT]
                degraded = (not complete) and (timeout or takeoff_condition) and best_score < np.inf
                if complete or degraded:
                    if degraded:
                        mean_g[:] = best_g
                        mean_a[:] = best_a
                        mean_m[:] = best_m
                        flags |= F_INIT_DEGRADED
                    phi0 = math.atan2(-mean_a[1], -mean_a[2])
                    theta0 = math.atan2(mean_a[0], math.sqrt(mean_a[1] * mean_a[1] + mean_a[2] * mean_a[2]))
                    psi0 = wrap(level_heading(mean_m, phi0, theta0) + par[PAR_DECLINATION])
                    x[:4] = quaternion_of_euler(phi0, theta0, psi0)
                    P[:, :] = 0.0
                    inflate(P, x[:4], par[PAR_P0_ATTITUDE], mekf)
                    if degraded:
                        x[4] = par[PAR_BIAS_PRIOR_P]
                        x[5] = par[PAR_BIAS_PRIOR_Q]
                        x[6] = par[PAR_BIAS_PRIOR_R]
                        estimate_yaw_bias = True
                        p0b = par[PAR_P0_BIAS_DEGRADED]
                    else:
                        x[4:] = mean_g
                        p0b = par[PAR_P0_BIAS]
                    if par[PAR_INIT_BIAS_FORCED] > 0.5:
                        x[4] = par[PAR_INIT_BIAS_P]
                        x[5] = par[PAR_INIT_BIAS_Q]
                        x[6] = par[PAR_INIT_BIAS_R]
                    for j in range(3):
                        P[bias0 + j, bias0 + j] = p0b * p0b
                    if not estimate_yaw_bias:
                        P[bias0 + 2, bias0 + 2] = 0.0
                    h_n = quaternion_rotate(x[:4], mean_m / math.sqrt(mean_m @ mean_m))
                    m_ref_norm = math.sqrt(mean_m @ mean_m)
                    # the thesis' init-offset test (Section 4.4.1): the state starts with a given attitude error; the
                    # field reference above keeps the mode-1 attitude, so only the estimate is wrong
                    if (par[PAR_INIT_OFFSET_PHI] != 0.0 or par[PAR_INIT_OFFSET_THETA] != 0.0
                            or par[PAR_INIT_OFFSET_PSI] != 0.0):
                        x[:4] = quaternion_of_euler(phi0 + par[PAR_INIT_OFFSET_PHI],
                                                    theta0 + par[PAR_INIT_OFFSET_THETA],
                                                    wrap(psi0 + par[PAR_INIT_OFFSET_PSI]))
                    if degraded:
                        # the quietest window of a handled start is not still: take the dip (the angle
                        # between the gravity direction and the field, which needs no attitude) and the
                        # field magnitude from every usable mode-1 sample instead
                        sine = min(1.0, max(-1.0, all_dip_sine))
                        cosine = math.sqrt(1.0 - sine * sine)
                        h_n[0] = cosine * math.cos(par[PAR_DECLINATION])
                        h_n[1] = cosine * math.sin(par[PAR_DECLINATION])
                        h_n[2] = sine
                        m_ref_norm = all_norm
                    last_gyro = w.copy()
                    init_report[0] = t_window if complete else np.nan
                    init_report[1] = tk
                    init_report[2] = 1.0 if degraded else 0.0
                    init_report[3], init_report[4], init_report[5] = phi0, theta0, psi0
                    init_report[6:9] = x[4:7]
                    init_report[9:12] = h_n
                    init_report[12] = m_ref_norm
                    init_report[13] = best_score
                    if single_mode > 0:
                        new_mode = single_mode
                    elif degraded and takeoff_condition:
                        new_mode = M_AIR_GPS
                        t_takeoff = tk
                    else:
                        new_mode = M_GROUND
                    events[n_events, 0], events[n_events, 1], events[n_events, 2] = tk, mode, new_mode
                    events[n_events, 3] = R_INIT_DEGRADED if degraded else R_INIT_COMPLETE
                    n_events += 1
                    mode = new_mode
                    if mode == M_AIR_GPS and code == GPS_VALID:
                        t_last_gps = tk
                mode_out[k] = M_INIT if mode == M_INIT else mode
                flag_out[k] = flags
                if mode == M_INIT:
                    continue
                q_out[k] = x[:4]
                b_out[k] = x[4:]
                # the σ of the initial belief, as on every later step (σ is NaN only while mode 1 runs)
                store_covariance(sig_out[k], P, mekf)
                continue

            # ---------------- prediction (thesis eqs. 4.8-4.11) ----------------
            b = x[4:7].copy()
            q_prev = x[:4].copy()
            P_prev = P.copy()
            gyro_prev = last_gyro.copy()
            rw = par[PAR_SIGMA_BIAS_RW] * par[PAR_SIGMA_BIAS_RW] * dt
            predict(x, P, last_gyro, w, dt, sigma_g, rw, estimate_yaw_bias, mekf)
            last_gyro = w.copy()
            if k % _HYGIENE_EVERY == 0 and math.isfinite(P.sum()):
                hygiene(P, x[:4], not estimate_yaw_bias, mekf)

            # ---------------- mode switching (thesis Section 4.2) ----------------
            new_mode = mode
            reason = 0
            ground_speed = math.sqrt(gps_vel[k, 0] ** 2 + gps_vel[k, 1] ** 2)
            if force_mode[k] > 0:
                new_mode = int(force_mode[k])
                reason = R_FORCED
                if new_mode == M_AIR_GPS and mode != M_AIR_GPS and mode != M_AIR_NO_GPS:
                    t_takeoff = tk
            elif single_mode > 0:
                new_mode = mode
            elif mode == M_GROUND and takeoff_condition:
                new_mode = M_AIR_GPS
                reason = R_TAKEOFF
                t_takeoff = tk
            elif mode == M_AIR_GPS:
                if code == GPS_VALID:
                    if ground_speed < par[PAR_LAND_SPEED] and tk - t_takeoff > par[PAR_LAND_MIN_FLIGHT]:
                        new_mode = M_LANDED
                        reason = R_LANDING
                elif tk - max(t_last_gps, t_takeoff) > par[PAR_GPS_DWELL]:
                    new_mode = M_AIR_NO_GPS
                    reason = R_GPS_LOST
            elif mode == M_AIR_NO_GPS and code == GPS_VALID:
                regain_count += 1
                if regain_count >= int(par[PAR_GPS_REGAIN]):
                    new_mode = M_AIR_GPS
                    reason = R_GPS_REGAINED
            if code == GPS_VALID:
                t_last_gps = tk
            if new_mode != mode:
                if n_events < _MAX_EVENTS:
                    events[n_events, 0], events[n_events, 1], events[n_events, 2] = tk, mode, new_mode
                    events[n_events, 3] = reason
                    n_events += 1
                regain_count = 0
                mode = new_mode
                # a lockout needs continuous rejection within one mode: the updates change model at a
                # switch, and a sensor unused since (ground gravity before take-off, say) is not locked out
                reject_mag = np.nan
                reject_acc = np.nan
                reject_course = np.nan
                reject_wind = np.nan

            # ---------------- updates (order: mag, then acc or course) ----------------
            submode = SUB_B if mode == M_AIR_GPS else SUB_NONE
            q = x[:4]
            ground = mode in (M_GROUND, M_LANDED)
            if mag_new[k] and mag_ok:
                if abs(m_norm / m_ref_norm - 1.0) > par[PAR_MAG_NORM_GATE]:
                    flags |= F_MAG_DISTURBED
                else:
                    recovery = (not math.isnan(reject_mag)) and tk - reject_mag >= par[PAR_LOCKOUT_MAG]
                    if recovery:
                        inflate(P, x[:4], par[PAR_RECOVERY], mekf)
                    if ground and par[PAR_MAG_GROUND_VECTOR] < 0.5:
                        eul = euler_of(x[:4])
                        psi_m = level_heading(mk, eul[0], eul[1]) + math.atan2(h_n[1], h_n[0])
                        psi_hat, Hy = h_yaw(x[:4])
                        horizontal = math.sqrt(h_n[0] * h_n[0] + h_n[1] * h_n[1])
                        sigma_psi = par[PAR_SIGMA_MAG_GROUND] / max(horizontal, 1e-3)
                        nu = np.empty(1)
                        nu[0] = wrap(psi_m - psi_hat)
                        R = np.empty((1, 1))
                        R[0, 0] = sigma_psi * sigma_psi
                        H4 = Hy.reshape(1, 4)
                        accepted, nis, ratio, S = update(x, P, H4, nu, R, gate1, recovery, mekf)
                        sensor = S_MAG_HEADING
                    else:
                        if ground:
                            sigma_m = par[PAR_SIGMA_MAG_GROUND]
                        elif mode == M_AIR_NO_GPS:
                            sigma_m = par[PAR_SIGMA_MAG_NO_GPS]
                        else:
                            sigma_m = par[PAR_SIGMA_MAG_AIR]
                        h, H4 = h_vector(x[:4], h_n)
                        nu = mk / m_norm - h
                        R = (sigma_m * sigma_m) * _EYE3
                        accepted, nis, ratio, S = update(x, P, H4, nu, R, gate2, recovery, mekf)
                        sensor = S_MAG_VECTOR
                    n_innov = log_innovation(innov, n_innov, tk, sensor, mode, submode, nu, S, nis, ratio,
                                             accepted, recovery)
                    attempt_flags, reject_mag = after_attempt(accepted, recovery, reject_mag, tk, F_REJECTED_MAG)
                    flags |= attempt_flags

            gravity_mode = ground or mode == M_AIR_NO_GPS or (mode == M_AIR_GPS and par[PAR_AIR_GRAVITY] > 0.5)
            if gravity_mode and acc_ok and not acc_saturated:
                if ground and abs(f_norm / g0 - 1.0) > par[PAR_ACC_NORM_GATE]:
                    flags |= F_ACC_DYNAMIC
                else:
                    if ground:
                        y = -f / f_norm
                        sigma_a = par[PAR_SIGMA_ACC_GROUND]
                        sensor = S_GRAVITY
                    else:
                        speed = 0.0
                        if not math.isnan(ias_f) and ias_f >= par[PAR_IAS_MIN]:
                            speed = (xw[2] if wind_ready else 1.0) * ias_f
                        rate = w - x[4:7]
                        corrected = np.empty(3)
                        corrected[0] = -f[0]
                        corrected[1] = rate[2] * speed - f[1]
                        corrected[2] = -rate[1] * speed - f[2]
                        y = corrected / math.sqrt(corrected @ corrected)
                        sigma_a = par[PAR_SIGMA_ACC_NO_GPS] if mode == M_AIR_NO_GPS else par[PAR_SIGMA_ACC_AIR]
                        sensor = S_AIRSPEED_GRAVITY
                    recovery = (not math.isnan(reject_acc)) and tk - reject_acc >= par[PAR_LOCKOUT_ACC]
                    if recovery:
                        inflate(P, x[:4], par[PAR_RECOVERY], mekf)
                    h, H4 = h_gravity(x[:4])
                    nu = y - h
                    R = (sigma_a * sigma_a) * _EYE3
                    accepted, nis, ratio, S = update(x, P, H4, nu, R, gate2, recovery, mekf)
                    n_innov = log_innovation(innov, n_innov, tk, sensor, mode, submode, nu, S, nis, ratio,
                                             accepted, recovery)
                    attempt_flags, reject_acc = after_attempt(accepted, recovery, reject_acc, tk, F_REJECTED_ACC)
                    flags |= attempt_flags

            if mode == M_AIR_GPS and code == GPS_VALID:
                v_n, v_e = gps_vel[k, 0], gps_vel[k, 1]
                if not math.isnan(t_wind):
                    dtw = tk - t_wind
                    Pw[0, 0] += par[PAR_WIND_Q_SPEED] ** 2 * dtw
                    Pw[1, 1] += par[PAR_WIND_Q_DIRECTION] ** 2 * dtw
                    Pw[2, 2] += par[PAR_WIND_Q_SCALE] ** 2 * dtw
                    t_wind = tk
                use_wind = par[PAR_WIND_CORRECTION] > 0.5 and wind_updates > 0
                wind_speed = xw[0] if use_wind else 0.0
                chi, d_norm, J_w = course(v_n, v_e, wind_speed, xw[1])
                if d_norm < par[PAR_COURSE_MIN_SPEED]:
                    flags |= F_GPS_LOW_SPEED
                else:
                    if par[PAR_USE_SIDESLIP] > 0.5 and not math.isnan(sideslip[k]):
                        chi -= sideslip[k]
                    r_chi = par[PAR_SIGMA_COURSE0] ** 2 + par[PAR_SIGMA_VEL_H] ** 2 / (d_norm * d_norm)
                    if use_wind:
                        r_chi += J_w @ np.ascontiguousarray(Pw[:2, :2]) @ J_w
                    recovery = (not math.isnan(reject_course)) and tk - reject_course >= par[PAR_LOCKOUT_COURSE]
                    if recovery:
                        inflate(P, x[:4], par[PAR_RECOVERY], mekf)
                    psi_hat, Hy = h_yaw(x[:4])
                    nu = np.empty(1)
                    nu[0] = wrap(chi - psi_hat)
                    R = np.empty((1, 1))
                    R[0, 0] = r_chi
                    accepted, nis, ratio, S = update(x, P, Hy.reshape(1, 4), nu, R, gate1, recovery, mekf)
                    n_innov = log_innovation(innov, n_innov, tk, S_COURSE, mode, SUB_A, nu, S, nis, ratio,
                                             accepted, recovery)
                    attempt_flags, reject_course = after_attempt(accepted, recovery, reject_course, tk,
                                                                 F_REJECTED_COURSE)
                    flags |= attempt_flags
                    if accepted:
                        submode = SUB_A

                # wind / pitot-scale filter (thesis Section 4.5.1, ref. [15])
                ground_speed_ok = ground_speed >= 3.0
                if (not math.isnan(ias_f)) and ias_f >= par[PAR_IAS_MIN] and ground_speed_ok:
                    if math.isnan(t_wind):
                        t_wind = tk
                    cw, sw = math.cos(xw[1]), math.sin(xw[1])
                    d_n = v_n - xw[0] * cw
                    d_e = v_e - xw[0] * sw
                    # the air-relative speed includes the vertical velocity (still air vertically): in a climb
                    # the horizontal wind triangle (thesis Fig. 4.3) is off by 1 - cos(gamma) and can lock onto a false
                    # wind
                    v_d = gps_vel[k, 2] if math.isfinite(gps_vel[k, 2]) else 0.0
                    dn = math.sqrt(d_n * d_n + d_e * d_e + v_d * v_d)
                    if dn > 1e-6:
                        Hw = np.empty(3)
                        Hw[0] = (d_n * cw + d_e * sw) / dn
                        Hw[1] = xw[0] * (d_e * cw - d_n * sw) / dn
                        Hw[2] = ias_f
                        r_w = xw[2] * xw[2] * par[PAR_SIGMA_IAS] ** 2 + par[PAR_SIGMA_VEL_H] ** 2
                        residual = -(xw[2] * ias_f - dn)
                        recovery = (not math.isnan(reject_wind)) and tk - reject_wind >= par[PAR_LOCKOUT_COURSE]
                        if recovery:
                            Pw[0, 0] += 4.0
                            Pw[1, 1] += (math.pi / 6.0) ** 2
                            Pw[2, 2] += 0.0025
                        PH = Pw @ Hw
                        s_w = Hw @ PH + r_w
                        nis_w = residual * residual / s_w
                        ratio_w = nis_w / gate1
                        accepted_w = ratio_w <= 1.0 or recovery
                        if accepted_w:
                            Kw = PH / s_w
                            xw += Kw * residual
                            Aw = np.eye(3) - np.outer(Kw, Hw)
                            Pw[:, :] = Aw @ Pw @ Aw.T + r_w * np.outer(Kw, Kw)
                            Pw[:, :] = 0.5 * (Pw + Pw.T)
                            if xw[0] < 0.0:
                                xw[0] = -xw[0]
                                xw[1] += math.pi
                                Pw[0, 1] = -Pw[0, 1]
                                Pw[1, 0] = -Pw[1, 0]
                                Pw[0, 2] = -Pw[0, 2]
                                Pw[2, 0] = -Pw[2, 0]
                            xw[1] = wrap(xw[1])
                            wind_updates += 1
                            chi_ground = math.atan2(v_e, v_n)
                            spread_c += math.cos(chi_ground)
                            spread_s += math.sin(chi_ground)
                            spread = 1.0 - math.sqrt(spread_c * spread_c + spread_s * spread_s) / wind_updates
                            wind_ready = (
                                wind_updates >= par[PAR_WIND_READY_UPDATES]
                                and math.sqrt(Pw[0, 0]) <= par[PAR_WIND_READY_SIGMA]
                                and spread >= par[PAR_WIND_READY_SPREAD]
                            )
                        attempt_flags, reject_wind = after_attempt(accepted_w, recovery, reject_wind, tk,
                                                                   F_REJECTED_WIND)
                        flags |= attempt_flags
                        nu_w = np.empty(1)
                        nu_w[0] = residual
                        S_w = np.empty((1, 1))
                        S_w[0, 0] = s_w
                        n_innov = log_innovation(innov, n_innov, tk, S_WIND, mode, submode, nu_w, S_w, nis_w,
                                                 ratio_w, accepted_w, recovery)

            # a step that produced a non-finite value is reverted (NUMERIC_FAULT)
            if not (math.isfinite(x.sum()) and math.isfinite(P.sum())):
                x[:4] = q_prev
                x[4:] = b
                P[:, :] = P_prev
                last_gyro = gyro_prev
                flags |= F_NUMERIC_FAULT

            q = x[:4]
            q_out[k] = q
            b_out[k] = x[4:]
            store_covariance(sig_out[k], P, mekf)
            mode_out[k] = mode
            sub_out[k] = submode
            flag_out[k] = flags
            if wind_updates > 0:
                wind_out[k, 0], wind_out[k, 1], wind_out[k, 2] = xw[0], xw[1], xw[2]
                wind_out[k, 3] = math.sqrt(Pw[0, 0])
                wind_out[k, 4] = math.sqrt(Pw[1, 1])
                wind_out[k, 5] = math.sqrt(Pw[2, 2])
            ready_out[k] = wind_ready

        return (q_out, b_out, sig_out, mode_out, sub_out, flag_out, wind_out, ready_out, events[:n_events],
                n_events, innov[:n_innov], n_innov, init_report)

    return SimpleNamespace(
        filter_log=filter_log,
        gated_update=gated_update,
        gated_update_mekf=gated_update_mekf,
        mekf_transition=mekf_transition,
        kernels=kernels,
    )
