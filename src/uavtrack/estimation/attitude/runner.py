"""Whole-log runner of the multi-mode attitude EKF and of the ref. [42] baseline (thesis Sections 4.2-4.5).

See docs/theory/attitude-filters.md (whole-log runner, the ref. [42] preset).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from functools import cache
from types import SimpleNamespace
from typing import Any, Literal, get_args

import numpy as np
from scipy.stats import chi2, norm

from uavtrack.conventions import DEG, STANDARD_GRAVITY, quaternion_to_euler
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.logs.types import FlightLog

from . import loop as lp
from .config import AttitudeEKFConfig
from .result import AttitudeResult, WindTrack, event_tuple, innovation_array
from .samples import PreparedSamples, prepare_samples

__all__ = [
    "BACKENDS",
    "Backend",
    "available_backends",
    "check_backend",
    "parameter_vector",
    "run_attitude_ekf",
    "run_prepared",
    "run_ref42",
]

Backend = Literal["auto", "numpy", "numba"]
"""Name of a filter backend: ``"numpy"``, ``"numba"`` (compiled) or ``"auto"`` (chosen by log length)."""

BACKENDS: tuple[Backend, ...] = get_args(Backend)
"""Every :data:`Backend` name, in the order ``("auto", "numpy", "numba")``."""


def check_backend(value: object, name: str = "backend") -> Backend:
    """``value`` as a :data:`Backend`, for a string that comes from outside (an option, a config file).

    Parameters
    ----------
    value : object
        The candidate; must be one of :data:`BACKENDS`.
    name : str
        The argument or option named in the error message (e.g. ``"--backend"``).

    Returns
    -------
    Backend
        ``value`` itself, now typed.

    Raises
    ------
    InvalidValueError
        ``value`` is not a backend name; the message names ``name`` and the allowed values.

    Examples
    --------
    >>> check_backend("numpy")
    'numpy'
    >>> check_backend("gpu", "--backend")
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: --backend: expected 'auto', 'numpy' or 'numba', found 'gpu'
    """
    for backend in BACKENDS:
        if value == backend and isinstance(value, str):
            return backend
    raise InvalidValueError(f"{name}: expected 'auto', 'numpy' or 'numba', found {value!r}")


def _identity(function: Callable[..., Any]) -> Callable[..., Any]:
    return function


@cache
def _numpy_filter() -> SimpleNamespace:
    return lp.build_filter(_identity)


@cache
def _numba_filter() -> SimpleNamespace:
    import numba

    return lp.build_filter(numba.njit(cache=False, nogil=True))


def available_backends() -> dict[str, str | None]:
    """Backends and why one is missing: ``{"numpy": None, "numba": None or reason}``."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return {"numpy": None, "numba": "numba is not installed (pip install 'uavtrack[fast]')"}
    return {"numpy": None, "numba": None}


AUTO_NUMBA_STEPS = 400_000
"""``backend="auto"`` compiles with numba only for logs of more steps than this: compiling takes about 40 s,
which the NumPy backend (about 120 µs per step) spends on 400,000 steps; a process that has compiled once
uses numba for every length."""


def _filter(backend: Backend, steps: int) -> tuple[SimpleNamespace, str]:
    backend = check_backend(backend)
    missing = available_backends()["numba"]
    if backend == "numba" and missing:
        raise InvalidValueError(f"backend='numba': {missing}")
    compiled = _numba_filter.cache_info().currsize > 0
    if backend == "numba" or (backend == "auto" and missing is None and (steps > AUTO_NUMBA_STEPS or compiled)):
        return _numba_filter(), "numba"
    return _numpy_filter(), "numpy"


def _gate(cfg: AttitudeEKFConfig, dof: int) -> float:
    probability = cfg.gate_probability
    if cfg.gate_sigma is not None:
        probability = 2.0 * norm.cdf(cfg.gate_sigma) - 1.0
    return float(chi2.ppf(probability, dof))


def parameter_vector(cfg: AttitudeEKFConfig, log: FlightLog | None = None) -> np.ndarray:
    """The loop's parameter vector for ``cfg`` (layout: the ``PAR_*`` indices of :mod:`.loop`).

    Sensor ranges come from ``log.meta`` (``gyro_range`` rad/s, ``accel_range`` m/s²) unless ``cfg`` sets
    them; an unknown range disables the saturation checks.
    """
    meta = log.meta if log is not None else {}
    ref42 = cfg.preset == "ref42"
    par = np.zeros(lp.N_PARAMETERS)
    gyro_range = cfg.gyro_range if cfg.gyro_range is not None else meta.get("gyro_range")
    accel_range = cfg.accel_range if cfg.accel_range is not None else meta.get("accel_range")
    values = {
        lp.PAR_INIT_S: cfg.init_s,
        lp.PAR_STILL_GYRO: cfg.still_gyro_std,
        lp.PAR_STILL_ACC: cfg.still_acc_std,
        lp.PAR_INIT_TIMEOUT: cfg.init_timeout_s,
        lp.PAR_BIAS_PRIOR_P: cfg.gyro_bias_prior[0],
        lp.PAR_BIAS_PRIOR_Q: cfg.gyro_bias_prior[1],
        lp.PAR_BIAS_PRIOR_R: cfg.gyro_bias_prior[2],
        lp.PAR_DECLINATION: cfg.declination_deg * DEG,
        lp.PAR_SIGMA_GYRO: cfg.sigma_gyro,
        lp.PAR_SIGMA_BIAS_RW: cfg.sigma_bias_rw,
        lp.PAR_ESTIMATE_YAW_BIAS: float(cfg.yaw_bias == "estimate" or ref42),
        lp.PAR_SIGMA_MAG_GROUND: cfg.sigma_mag_ground,
        lp.PAR_SIGMA_MAG_AIR: cfg.sigma_mag_air,
        lp.PAR_SIGMA_MAG_NO_GPS: cfg.ref42_sigma_mag if ref42 else cfg.sigma_mag_no_gps,
        lp.PAR_MAG_GROUND_VECTOR: float(cfg.mag_ground == "vector"),
        lp.PAR_SIGMA_ACC_GROUND: cfg.sigma_acc_ground,
        lp.PAR_SIGMA_ACC_NO_GPS: cfg.ref42_sigma_acc if ref42 else cfg.sigma_acc_no_gps,
        lp.PAR_ACC_NORM_GATE: cfg.acc_norm_gate,
        lp.PAR_MAG_NORM_GATE: cfg.mag_norm_gate,
        lp.PAR_SIGMA_COURSE0: cfg.sigma_course0_deg * DEG,
        lp.PAR_SIGMA_VEL_H: cfg.sigma_vel_h,
        lp.PAR_COURSE_MIN_SPEED: cfg.course_min_speed,
        lp.PAR_TAKEOFF_FX: cfg.takeoff_fx,
        lp.PAR_TAKEOFF_THROTTLE: cfg.takeoff_throttle,
        lp.PAR_TAKEOFF_IAS: cfg.takeoff_ias,
        lp.PAR_GPS_DWELL: cfg.gps_dwell_s,
        lp.PAR_GPS_REGAIN: cfg.gps_regain_epochs,
        lp.PAR_LAND_SPEED: cfg.land_speed,
        lp.PAR_LAND_MIN_FLIGHT: cfg.land_min_flight_s,
        lp.PAR_IAS_MIN: cfg.ias_min,
        lp.PAR_IAS_TAU: cfg.ias_tau,
        lp.PAR_GATE_DOF1: _gate(cfg, 1),
        lp.PAR_GATE_DOF2: _gate(cfg, 2),
        lp.PAR_LOCKOUT_ACC: cfg.lockout_acc_s,
        lp.PAR_LOCKOUT_MAG: cfg.lockout_mag_s,
        lp.PAR_LOCKOUT_COURSE: cfg.lockout_course_s,
        lp.PAR_RECOVERY: cfg.recovery_deg * DEG,
        lp.PAR_P0_ATTITUDE: cfg.p0_attitude_deg * DEG,
        lp.PAR_P0_BIAS: cfg.p0_bias,
        lp.PAR_P0_BIAS_DEGRADED: cfg.p0_bias_degraded,
        lp.PAR_WIND_CORRECTION: float(cfg.wind_correction),
        lp.PAR_SIGMA_IAS: cfg.sigma_ias,
        lp.PAR_WIND_Q_SPEED: cfg.wind_q_speed,
        lp.PAR_WIND_Q_DIRECTION: cfg.wind_q_direction_deg * DEG,
        lp.PAR_WIND_Q_SCALE: cfg.wind_q_scale,
        lp.PAR_WIND_READY_UPDATES: cfg.wind_ready_updates,
        lp.PAR_WIND_READY_SIGMA: cfg.wind_ready_sigma,
        lp.PAR_WIND_READY_SPREAD: cfg.wind_ready_spread,
        lp.PAR_DT_GAP: cfg.dt_gap,
        lp.PAR_GYRO_RANGE: math.inf if gyro_range is None else float(gyro_range),
        lp.PAR_ACC_RANGE: math.inf if accel_range is None else float(accel_range),
        lp.PAR_SINGLE_MODE: float(lp.M_AIR_NO_GPS) if ref42 else 0.0,
        lp.PAR_USE_GPS: 0.0 if ref42 else 1.0,
        lp.PAR_GRAVITY: STANDARD_GRAVITY,
        lp.PAR_USE_SIDESLIP: float(cfg.use_sideslip),
        lp.PAR_AIR_GRAVITY: float(cfg.air_gravity and not ref42),
        lp.PAR_SIGMA_ACC_AIR: cfg.sigma_acc_air,
        lp.PAR_MEKF: float(cfg.variant == "mekf"),
        lp.PAR_INIT_BIAS_FORCED: float(cfg.init_bias is not None),
        lp.PAR_INIT_OFFSET_PHI: cfg.init_offset_deg[0] * DEG,
        lp.PAR_INIT_OFFSET_THETA: cfg.init_offset_deg[1] * DEG,
        lp.PAR_INIT_OFFSET_PSI: cfg.init_offset_deg[2] * DEG,
    }
    if cfg.init_bias is not None:
        values[lp.PAR_INIT_BIAS_P], values[lp.PAR_INIT_BIAS_Q], values[lp.PAR_INIT_BIAS_R] = cfg.init_bias
    for index, value in values.items():
        par[index] = value
    return par


def covariance_sigmas(q_wxyz: np.ndarray, covariance: np.ndarray, *, mekf: bool) -> np.ndarray:
    """Attitude σ in body axes and bias σ ``(N, 6)`` from the loop's stored covariance blocks ``(N, 19)``.

    Additive variant: ``P_θ = 4 Ξ(q)ᵀ P_qq Ξ(q)`` (``δq = ½Ξ(q) δθ``); MEKF: the error-state diagonal.
    """
    n = q_wxyz.shape[0]
    if mekf:
        attitude = np.einsum("nii->ni", covariance[:, :9].reshape(n, 3, 3))
    else:
        q0, q1, q2, q3 = (q_wxyz[:, i] for i in range(4))
        xi = np.stack([
            np.stack([-q1, -q2, -q3], axis=-1), np.stack([q0, -q3, q2], axis=-1),
            np.stack([q3, q0, -q1], axis=-1), np.stack([-q2, q1, q0], axis=-1),
        ], axis=1)
        p_qq = covariance[:, :16].reshape(n, 4, 4)
        attitude = 4.0 * np.einsum("nai,nab,nbi->ni", xi, p_qq, xi)
    variances = np.concatenate([attitude, covariance[:, 16:19]], axis=1)
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.maximum(variances, 0.0))


def run_prepared(
    samples: PreparedSamples,
    cfg: AttitudeEKFConfig,
    par: np.ndarray,
    *,
    backend: Backend = "auto",
    label: str = "uavtrack",
) -> AttitudeResult:
    """Run the loop on prepared samples (used by the benchmark to time the filter alone)."""
    filt, used = _filter(backend, samples.t.size)
    # the loop detects and reverts a step that turns non-finite (NUMERIC_FAULT): the floating-point
    # warnings of such a step are expected on the NumPy backend, as the compiled one raises none
    with np.errstate(all="ignore"), warnings.catch_warnings():
        # numba's advice on small non-contiguous products, printed while it compiles, is not for the user
        warnings.filterwarnings("ignore", message=".*is faster on contiguous arrays.*")
        out = filt.filter_log(
            samples.t, samples.gyro, samples.accel, samples.mag, samples.mag_new, samples.ias, samples.throttle,
            samples.sideslip, samples.gps_code, samples.gps_vel, samples.force_mode, par,
        )
    q, bias, covariance, mode, submode, flags, wind, ready, events, _, innovations, _, init = out
    sigma = covariance_sigmas(q, covariance, mekf=cfg.variant == "mekf")
    init_report = {
        "window_start_s": float(init[0]),
        "t_end_s": float(init[1]),
        "degraded": bool(init[2] > 0.5) if np.isfinite(init[2]) else None,
        "euler0_deg": [float(v / DEG) for v in init[3:6]],
        "bias0": [float(v) for v in init[6:9]],
        "field_ned": [float(v) for v in init[9:12]],
        "field_norm": float(init[12]),
        "dip_deg": float(np.degrees(np.arcsin(np.clip(init[11], -1, 1)))) if np.isfinite(init[11]) else None,
        "quietest_score": float(init[13]),
    }
    return AttitudeResult(
        label=label,
        t=samples.t,
        q_wxyz=q,
        euler=quaternion_to_euler(q),
        bias=bias,
        sigma=sigma,
        mode=mode,
        submode=submode,
        flags=flags,
        wind=WindTrack(wind[:, 0], wind[:, 1], wind[:, 2], wind[:, 3:6], ready) if cfg.preset != "ref42" else None,
        events=event_tuple(events),
        innovations=innovation_array(innovations),
        init=init_report,
        backend=used,
        config=cfg.model_dump(),
    )


def run_attitude_ekf(
    log: FlightLog,
    cfg: AttitudeEKFConfig | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    force_modes: Sequence[tuple[float, int]] | None = None,
    drop_gps: Sequence[tuple[float, float]] | None = None,
    strict: bool = False,
    backend: Backend = "auto",
) -> AttitudeResult:
    """Run the multi-mode attitude EKF over a whole log (thesis Chapter 4; docs/theory/attitude-filters.md).

    Parameters
    ----------
    log : FlightLog
        A log from one of the readers of :mod:`uavtrack.estimation.logs` (or the generators): IMU ``t`` (N,),
        ``gyro`` and ``accel`` (N, 3) in rad/s and m/s² (specific force), magnetometer ``field`` (M, 3), GPS
        ``vel_ned`` (K, 3) one row per epoch, and optional air data and throttle, each on its own time base.
    cfg : AttitudeEKFConfig, optional
        Tuning and options; the defaults of ``AttitudeEKFConfig()`` when omitted.
    t_start, t_end : float, optional
        Window of IMU time stamps to run, in s.
    force_modes : sequence of (float, int) pairs, optional
        ``(t_s, mode)``: replays a mode schedule (test hook; mode 0 returns to automatic switching).
    drop_gps : sequence of (float, float) pairs, optional
        ``(t0, t1)`` in s: removes the GPS epochs in these intervals (target T8).
    strict : bool, default False
        Raise :class:`~uavtrack.errors.LogFormatError` on non-increasing time stamps instead of dropping them.
    backend : {"auto", "numpy", "numba"}
        "auto" uses numba when it is installed and the log is long (see ``AUTO_NUMBA_STEPS``), NumPy otherwise.

    Returns
    -------
    AttitudeResult
        Per kept IMU step (N'): ``t`` (N',), ``q_wxyz`` (N', 4), ``euler`` and ``bias`` (N', 3), ``sigma`` (N', 6),
        ``mode``, ``submode`` and ``flags`` (N',); the wind track, the mode events, one innovation row per
        update attempt and the mode-1 report.

    Raises
    ------
    InvalidValueError
        ``log`` is not a :class:`FlightLog`, or ``backend`` is unknown or not installed.
    LogFormatError
        With ``strict``, an IMU time stamp that does not increase.

    Examples
    --------
    Fifteen seconds standing still at roll 2°, pitch −3°, heading 30°, with seeded sensor noise: mode 1
    averages the first 10 s, then the ground mode tracks the attitude.

    >>> import numpy as np
    >>> from uavtrack.estimation.attitude import run_attitude_ekf
    >>> from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log
    >>> from uavtrack.sim.logs.kinematic_profiles import still
    >>> log = generate_log(still(15.0, np.radians([2.0, -3.0, 30.0])), noise=SensorNoise(),
    ...                    rng=np.random.default_rng(0))
    >>> result = run_attitude_ekf(log, backend="numpy")
    >>> [(event.t, event.from_mode, event.to_mode, event.reason) for event in result.events]
    [(10.0, 1, 2, 'init_complete')]
    >>> np.degrees(result.euler[-1]).round().tolist()  # roll, pitch, yaw at the end, deg
    [2.0, -3.0, 30.0]
    """
    cfg = cfg or AttitudeEKFConfig()
    if not isinstance(log, FlightLog):
        raise InvalidValueError(f"log: expected a FlightLog, found {type(log).__name__}")
    samples = prepare_samples(
        log, gps_delay_s=cfg.gps_delay_s, t_start=t_start, t_end=t_end, drop_gps=drop_gps,
        force_modes=force_modes, strict=strict,
    )
    label = "ref42" if cfg.preset == "ref42" else "uavtrack"
    return run_prepared(samples, cfg, parameter_vector(cfg, log), backend=backend, label=label)


def run_ref42(
    log: FlightLog,
    cfg: AttitudeEKFConfig | None = None,
    *,
    t_start: float | None = None,
    t_end: float | None = None,
    force_modes: Sequence[tuple[float, int]] | None = None,
    drop_gps: Sequence[tuple[float, float]] | None = None,
    strict: bool = False,
    backend: Backend = "auto",
) -> AttitudeResult:
    """The thesis' ref. [42] gravity-assumption acc/mag EKF on the same engine (thesis Section 4.5).

    The arguments are those of :func:`run_attitude_ekf`; ``cfg`` is run with ``preset="ref42"``.
    """
    base = cfg or AttitudeEKFConfig()
    return run_attitude_ekf(log, base.model_copy(update={"preset": "ref42"}), t_start=t_start, t_end=t_end,
                            force_modes=force_modes, drop_gps=drop_gps, strict=strict, backend=backend)
