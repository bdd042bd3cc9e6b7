"""Configuration of the multi-mode attitude EKF and the wind EKF (thesis Sections 4.4 and 4.5.1).

Every default is the value of the defaults table of docs/theory/attitude-filters.md; the unit is in the field
description.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["AttitudeEKFConfig"]


class AttitudeEKFConfig(BaseModel):
    """Tuning and options of :func:`uavtrack.estimation.attitude.run_attitude_ekf` (docs/theory/attitude-filters.md).

    ``preset="thesis"`` is the multi-mode filter of thesis Chapter 4; ``preset="ref42"`` is the thesis'
    ref. [42] baseline (thesis Section 4.5, Table 4.3): one airspeed-corrected acc/mag mode from the end of
    initialization to the end of the log, full-vector magnetometer, estimated yaw-rate bias, no GPS, constant
    noises ``ref42_sigma_mag`` and ``ref42_sigma_acc``.

    Examples
    --------
    >>> from uavtrack.estimation.attitude import AttitudeEKFConfig
    >>> cfg = AttitudeEKFConfig()
    >>> cfg.variant, cfg.preset, cfg.init_s, cfg.sigma_gyro
    ('additive', 'thesis', 10.0, 0.005)
    >>> cfg.model_copy(update={"preset": "ref42"}).preset  # the configuration is frozen: copy to change it
    'ref42'
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    variant: Literal["additive", "mekf"] = Field(default="additive", description="additive state or MEKF")
    preset: Literal["thesis", "ref42"] = "thesis"

    init_s: float = Field(default=10.0, gt=0, description="mode-1 averaging window, s")
    still_gyro_std: float = Field(default=0.02, gt=0, description="stillness limit of the gyro std, rad/s")
    still_acc_std: float = Field(default=0.2, gt=0, description="stillness limit of the accelerometer std, m/s^2")
    init_timeout_s: float = Field(default=120.0, gt=0, description="degraded initialization after this time, s")
    gyro_bias_prior: tuple[float, float, float] = (0.0, 0.0, 0.0)
    init_bias: tuple[float, float, float] | None = Field(
        default=None, description="force the bias estimate at the end of mode 1, rad/s (thesis Sec. 4.4.1 init-offset)")
    init_offset_deg: tuple[float, float, float] = Field(
        default=(0.0, 0.0, 0.0), description="add this roll, pitch, yaw error to the initial attitude, deg (test)")
    declination_deg: float = Field(default=0.0, ge=-180, le=180, description="magnetic declination, deg, positive east")

    sigma_gyro: float = Field(default=0.005, gt=0, description="gyro white noise per sample, rad/s")
    sigma_bias_rw: float = Field(default=1e-4, ge=0, description="gyro-bias random walk, rad/s/sqrt(s)")
    yaw_bias: Literal["fixed", "estimate"] = "fixed"
    sigma_mag_ground: float = Field(default=0.03, gt=0, description="magnetometer noise in modes 2/5, unit vector")
    sigma_mag_air: float = Field(default=0.015, gt=0, description="magnetometer noise in mode 3, unit vector")
    sigma_mag_no_gps: float = Field(default=0.015, gt=0, description="magnetometer noise in mode 4, unit vector")
    mag_ground: Literal["heading", "vector"] = "heading"
    sigma_acc_ground: float = Field(default=0.01, gt=0, description="gravity-direction noise in modes 2/5, unit vector")
    sigma_acc_no_gps: float = Field(default=0.10, gt=0, description="airspeed-corrected gravity noise in mode 4")
    air_gravity: bool = Field(default=False, description="also fuse the airspeed-corrected gravity in mode 3 (beyond)")
    sigma_acc_air: float = Field(default=0.2, gt=0, description="airspeed-corrected gravity noise in mode 3")
    acc_norm_gate: float = Field(default=0.3, gt=0, description="skip gravity updates when | |f|/g - 1 | exceeds this")
    mag_norm_gate: float = Field(default=0.3, gt=0, description="skip mag when |m| is this fraction off reference")
    sigma_course0_deg: float = Field(default=4.0, gt=0, description="GPS course noise floor, deg")
    sigma_vel_h: float = Field(default=0.3, gt=0, description="GPS horizontal velocity noise, m/s")
    course_min_speed: float = Field(default=3.0, ge=0, description="no course update below this air speed, m/s")

    takeoff_fx: float = Field(default=3.14, description="take-off longitudinal specific force, m/s^2 (+0.32 g)")
    takeoff_throttle: float = Field(default=0.8, description="take-off throttle (1 = full)")
    takeoff_ias: float = Field(default=8.0, gt=0, description="take-off IAS when the log has no throttle, m/s")
    gps_dwell_s: float = Field(default=3.0, gt=0, description="mode 3 -> 4 after this long without GPS, s")
    gps_regain_epochs: int = Field(default=1, ge=1, description="valid epochs needed for mode 4 -> 3")
    land_speed: float = Field(default=0.2, gt=0, description="landing ground speed, m/s")
    land_min_flight_s: float = Field(default=12.0, ge=0, description="minimum time since take-off before landing, s")
    ias_min: float = Field(default=8.0, ge=0, description="airspeed below which IAS is not used, m/s")
    ias_tau: float = Field(default=0.2, gt=0, description="time constant of the IAS low-pass filter, s")

    gate_probability: float = Field(default=0.999, gt=0, lt=1, description="chi-square gate probability")
    gate_sigma: float | None = Field(default=None, gt=0, description="gate in standard deviations instead (overrides)")
    lockout_acc_s: float = Field(default=2.0, gt=0)
    lockout_mag_s: float = Field(default=2.0, gt=0)
    lockout_course_s: float = Field(default=5.0, gt=0)
    recovery_deg: float = Field(default=10.0, gt=0, description="std added at a lockout recovery, deg/axis")
    p0_attitude_deg: float = Field(default=5.0, gt=0, description="initial attitude std, deg per axis")
    p0_bias: float = Field(default=0.01, gt=0, description="initial gyro-bias std, rad/s")
    p0_bias_degraded: float = Field(default=0.03, gt=0, description="gyro-bias std after a degraded init, rad/s")

    wind_correction: bool = True
    gps_delay_s: float = Field(default=0.0, ge=0, description="GPS samples are applied this much later, s")
    use_sideslip: bool = False
    sigma_ias: float = Field(default=1.0, gt=0, description="IAS noise of the wind filter, m/s")
    wind_q_speed: float = Field(default=0.05, ge=0, description="wind-speed random walk, m/s per sqrt(s)")
    wind_q_direction_deg: float = Field(default=1.0, ge=0, description="wind-direction random walk, deg per sqrt(s)")
    wind_q_scale: float = Field(default=1e-4, ge=0, description="pitot-scale random walk per sqrt(s)")
    wind_ready_updates: int = Field(default=30, ge=1)
    wind_ready_sigma: float = Field(default=1.0, gt=0, description="wind ready when sigma_VW is below this, m/s")
    wind_ready_spread: float = Field(default=0.2, ge=0, le=1, description="course spread 1 - |mean exp(i chi)| needed")

    dt_gap: float = Field(default=0.5, gt=0, description="a time step longer than this is a gap, s")
    gyro_range: float | None = Field(default=None, gt=0, description="gyro full scale, rad/s (None: unknown)")
    accel_range: float | None = Field(default=None, gt=0, description="accelerometer full scale, m/s^2 (None: unknown)")

    # ref. [42] noises, frozen from a grid search on Thor flight 75 (sigma_mag in {0.015, ..., 0.5} x sigma_acc in
    # {0.05, ..., 0.4}, best sum of roll/pitch/yaw RMS on 215-380 s, scored on 380-579 s: 1.42 / 1.17 / 2.63 deg).
    # Larger values keep improving the fit window: the filter then tends to plain gyro integration.
    ref42_sigma_mag: float = Field(default=0.5, gt=0, description="ref. [42] magnetometer noise, unit vector")
    ref42_sigma_acc: float = Field(default=0.4, gt=0, description="ref. [42] accelerometer noise, unit vector")

    def to_json(self) -> dict[str, Any]:
        """The configuration as plain JSON types (tuples become lists): what ``uavtrack estimate`` records.

        ``AttitudeEKFConfig(**config.to_json())`` rebuilds an equal configuration.

        Returns
        -------
        dict of str to JSON values
            Every field by name (numbers, strings, booleans, lists, ``None``).

        Examples
        --------
        >>> cfg = AttitudeEKFConfig(init_bias=(0.01, 0.0, 0.0))
        >>> data = cfg.to_json()
        >>> data["init_bias"], data["variant"]
        ([0.01, 0.0, 0.0], 'additive')
        >>> AttitudeEKFConfig(**data) == cfg
        True
        """
        return self.model_dump(mode="json")
