"""The tuning of one attitude-filter run as a typed record the compiled step reads (thesis Sections 4.2-4.5).

See docs/theory/attitude-filters.md (the step API).

:class:`FilterParameters` is a named tuple, so numba compiles attribute access to it like a struct field;
:func:`filter_parameters` fills it from an :class:`~uavtrack.estimation.attitude.config.AttitudeEKFConfig`
(angles in radians, the χ² gates from the gate probability, the sensor ranges of the log). A new parameter is
one field here and its value in :func:`filter_parameters`: the step reads it by name.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any, NamedTuple, get_type_hints

from scipy.stats import chi2, norm

from uavtrack.conventions import DEG, STANDARD_GRAVITY
from uavtrack.estimation.logs.types import FlightLog

from .config import AttitudeEKFConfig
from .flags import Mode

__all__ = ["FilterParameters", "filter_parameters"]


class FilterParameters(NamedTuple):
    """Every number the filter step reads, in SI units (rad, s, m/s); one record per run.

    The magnetic declination is not here: with the hard-iron offset it is the calibration, an input of the
    state (:func:`~.state.new_state_buffer`).

    The fields mirror :class:`~uavtrack.estimation.attitude.config.AttitudeEKFConfig` after the choices of the
    preset are applied (ref. [42]: one mode, no GPS, its own noises). ``gate_dof1`` and ``gate_dof2`` are the
    χ² gates of 1- and 2-degree-of-freedom innovations; ``gyro_range`` and ``acc_range`` are ``inf`` when
    unknown (no saturation check); ``single_mode`` is 0 for the multi-mode filter.
    """

    init_s: float
    still_gyro: float
    still_acc: float
    init_timeout: float
    bias_prior_p: float
    bias_prior_q: float
    bias_prior_r: float
    sigma_gyro: float
    sigma_bias_rw: float
    estimate_yaw_bias: bool
    sigma_mag_ground: float
    sigma_mag_air: float
    sigma_mag_no_gps: float
    mag_ground_vector: bool
    sigma_acc_ground: float
    sigma_acc_no_gps: float
    acc_norm_gate: float
    mag_norm_gate: float
    sigma_course0: float
    sigma_vel_h: float
    course_min_speed: float
    takeoff_fx: float
    takeoff_throttle: float
    takeoff_ias: float
    gps_dwell: float
    gps_regain: int
    land_speed: float
    land_min_flight: float
    ias_min: float
    ias_tau: float
    gate_dof1: float
    gate_dof2: float
    lockout_acc: float
    lockout_mag: float
    lockout_course: float
    recovery: float
    p0_attitude: float
    p0_bias: float
    p0_bias_degraded: float
    wind_correction: bool
    sigma_ias: float
    wind_q_speed: float
    wind_q_direction: float
    wind_q_scale: float
    wind_ready_updates: int
    wind_ready_sigma: float
    wind_ready_spread: float
    dt_gap: float
    gyro_range: float
    acc_range: float
    single_mode: int
    use_gps: bool
    gravity: float
    use_sideslip: bool
    air_gravity: bool
    sigma_acc_air: float
    mekf: bool
    init_bias_forced: bool
    init_bias_p: float
    init_bias_q: float
    init_bias_r: float
    init_offset_phi: float
    init_offset_theta: float
    init_offset_psi: float


def _gate(cfg: AttitudeEKFConfig, dof: int) -> float:
    probability = cfg.gate_probability
    if cfg.gate_sigma is not None:
        probability = 2.0 * norm.cdf(cfg.gate_sigma) - 1.0
    return float(chi2.ppf(probability, dof))


def _range(configured: float | None, meta: dict[str, Any], key: str) -> float:
    value = configured if configured is not None else meta.get(key)
    return math.inf if value is None else float(value)


def filter_parameters(cfg: AttitudeEKFConfig, log: FlightLog | None = None) -> FilterParameters:
    """The step's parameters for ``cfg`` (docs/theory/attitude-filters.md, defaults table).

    Parameters
    ----------
    cfg : AttitudeEKFConfig
        The validated configuration.
    log : FlightLog, optional
        Its ``meta`` gives the sensor ranges (``gyro_range`` rad/s, ``accel_range`` m/s²) unless ``cfg`` sets
        them; an unknown range disables the saturation checks.

    Returns
    -------
    FilterParameters
        The record; angles in rad, the gates as χ² quantiles.

    Examples
    --------
    >>> from uavtrack.estimation.attitude import AttitudeEKFConfig
    >>> par = filter_parameters(AttitudeEKFConfig())
    >>> round(par.gate_dof1, 2), round(par.gate_dof2, 2), par.single_mode, par.gyro_range
    (10.83, 13.82, 0, inf)
    >>> filter_parameters(AttitudeEKFConfig(preset="ref42")).use_gps
    False
    """
    meta = log.meta if log is not None else {}
    return _parameters(cfg, _range(cfg.gyro_range, meta, "gyro_range"), _range(cfg.accel_range, meta, "accel_range"))


@lru_cache(maxsize=64)
def _parameters(cfg: AttitudeEKFConfig, gyro_range: float, acc_range: float) -> FilterParameters:
    """The record of a (frozen, hashable) configuration and sensor ranges, made once: the χ² gates cost
    ~0.4 ms, which a caller of the functional step would otherwise pay per sample."""
    ref42 = cfg.preset == "ref42"
    init_bias = cfg.init_bias if cfg.init_bias is not None else (0.0, 0.0, 0.0)
    return _typed(FilterParameters(
        init_s=cfg.init_s,
        still_gyro=cfg.still_gyro_std,
        still_acc=cfg.still_acc_std,
        init_timeout=cfg.init_timeout_s,
        bias_prior_p=cfg.gyro_bias_prior[0],
        bias_prior_q=cfg.gyro_bias_prior[1],
        bias_prior_r=cfg.gyro_bias_prior[2],
        sigma_gyro=cfg.sigma_gyro,
        sigma_bias_rw=cfg.sigma_bias_rw,
        estimate_yaw_bias=cfg.yaw_bias == "estimate" or ref42,
        sigma_mag_ground=cfg.sigma_mag_ground,
        sigma_mag_air=cfg.sigma_mag_air,
        sigma_mag_no_gps=cfg.ref42_sigma_mag if ref42 else cfg.sigma_mag_no_gps,
        mag_ground_vector=cfg.mag_ground == "vector",
        sigma_acc_ground=cfg.sigma_acc_ground,
        sigma_acc_no_gps=cfg.ref42_sigma_acc if ref42 else cfg.sigma_acc_no_gps,
        acc_norm_gate=cfg.acc_norm_gate,
        mag_norm_gate=cfg.mag_norm_gate,
        sigma_course0=cfg.sigma_course0_deg * DEG,
        sigma_vel_h=cfg.sigma_vel_h,
        course_min_speed=cfg.course_min_speed,
        takeoff_fx=cfg.takeoff_fx,
        takeoff_throttle=cfg.takeoff_throttle,
        takeoff_ias=cfg.takeoff_ias,
        gps_dwell=cfg.gps_dwell_s,
        gps_regain=cfg.gps_regain_epochs,
        land_speed=cfg.land_speed,
        land_min_flight=cfg.land_min_flight_s,
        ias_min=cfg.ias_min,
        ias_tau=cfg.ias_tau,
        gate_dof1=_gate(cfg, 1),
        gate_dof2=_gate(cfg, 2),
        lockout_acc=cfg.lockout_acc_s,
        lockout_mag=cfg.lockout_mag_s,
        lockout_course=cfg.lockout_course_s,
        recovery=cfg.recovery_deg * DEG,
        p0_attitude=cfg.p0_attitude_deg * DEG,
        p0_bias=cfg.p0_bias,
        p0_bias_degraded=cfg.p0_bias_degraded,
        wind_correction=cfg.wind_correction,
        sigma_ias=cfg.sigma_ias,
        wind_q_speed=cfg.wind_q_speed,
        wind_q_direction=cfg.wind_q_direction_deg * DEG,
        wind_q_scale=cfg.wind_q_scale,
        wind_ready_updates=cfg.wind_ready_updates,
        wind_ready_sigma=cfg.wind_ready_sigma,
        wind_ready_spread=cfg.wind_ready_spread,
        dt_gap=cfg.dt_gap,
        gyro_range=gyro_range,
        acc_range=acc_range,
        single_mode=int(Mode.AIR_NO_GPS) if ref42 else 0,
        use_gps=not ref42,
        gravity=STANDARD_GRAVITY,
        use_sideslip=cfg.use_sideslip,
        air_gravity=cfg.air_gravity and not ref42,
        sigma_acc_air=cfg.sigma_acc_air,
        mekf=cfg.variant == "mekf",
        init_bias_forced=cfg.init_bias is not None,
        init_bias_p=float(init_bias[0]),
        init_bias_q=float(init_bias[1]),
        init_bias_r=float(init_bias[2]),
        init_offset_phi=cfg.init_offset_deg[0] * DEG,
        init_offset_theta=cfg.init_offset_deg[1] * DEG,
        init_offset_psi=cfg.init_offset_deg[2] * DEG,
    ))


def _typed(parameters: FilterParameters) -> FilterParameters:
    """Each field cast to its annotated type, so the compiled step sees one signature whatever the config held."""
    kinds = get_type_hints(FilterParameters)
    return FilterParameters(*(kinds[name](value) for name, value in zip(
        FilterParameters._fields, parameters, strict=True)))
