"""The attitude filter on board: in-flight sensors, the sample aligner and the filter step in the flight loop.

With ``feedback = "estimate"`` (docs/theory/nonlinear-flight.md, the estimator in the loop), the flight loop
hands the true state of every integration step that carries a sensor sample to :class:`OnboardEstimator`
(:meth:`~OnboardEstimator.observe`); the sensors (:class:`~uavtrack.models.flight.sensor_stream.OnboardSensors`)
sample at their own rates, a :class:`~uavtrack.estimation.attitude.aligner.SampleAligner` attaches the
magnetometer, GPS and air data to the IMU instants, and the attitude filter
(:class:`~uavtrack.estimation.attitude.AttitudeFilter`) steps once per IMU sample, before the control sample
of the same instant. At a control sample the roll channel gets :meth:`~OnboardEstimator.feedback`: φ from
the filter's output and ``p, r`` from the gyro minus the filter's bias estimate, or None while the filter
reports no attitude (mode 1, or a step with a numeric fault); the autopilot then holds the wings level.

The filter sees the throttle of the previous control sample (the command the engine runs on at that
instant); the sensors' noise is that of the post-flight sampling for the same seed and case, so the case
log written after the flight holds the readings the filter had (with the log's throttle channel shifted by
one integration step, the whole-log run equals the in-flight one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..._types import FloatArray
from ..._validation import readonly
from ...conventions import quaternion_to_euler
from ...estimation.attitude import AttitudeEKFConfig, AttitudeFilter, Calibration, Mode, StatusFlag
from ...estimation.attitude.aligner import SampleAligner
from ...estimation.attitude.runner import Backend
from ...estimation.attitude.state import O_BIAS, O_FLAGS, O_MODE, O_Q
from ...models.flight.sensor_stream import OnboardSensors
from ...models.flight.sensors import SensorConfig
from .aircraft_protocol import airspeed_of

__all__ = ["OnboardEstimator", "OnboardTrack", "RollFeedback"]


_INIT, _NUMERIC_FAULT = int(Mode.INIT), int(StatusFlag.NUMERIC_FAULT)
"""Mode 1 and the numeric-fault bit as plain ints (the enum operators cost more than the test, per sample)."""
_ABSENT = np.full(3, math.nan)
"""The step's input for a reading that did not arrive (the step never writes into its inputs)."""


class RollFeedback(NamedTuple):
    """What the roll channel measures at a control sample with the estimate fed back (rad, rad/s)."""

    phi: float
    p: float
    r: float


@dataclass(frozen=True, eq=False)
class OnboardTrack:
    """The filter's outputs during the flight, one row per IMU sample (arrays read-only).

    Attributes
    ----------
    t : (M,)
        IMU times [s].
    euler : (M, 3)
        The filter's roll, pitch, yaw [rad] (NaN while it reports no attitude).
    bias : (M, 3)
        Its gyro-bias estimate [rad/s] (NaN while it reports no attitude).
    valid : (M,) bool
        Whether it reported an attitude (mode 1 over, no numeric fault).
    mode, flags : (M,) int
        Mode and status word after the step.
    """

    t: FloatArray
    euler: FloatArray
    bias: FloatArray
    valid: np.ndarray
    mode: np.ndarray
    flags: np.ndarray


class OnboardEstimator:
    """In-flight sensors and the attitude filter, stepped by the flight loop (module docstring).

    Parameters
    ----------
    record_dt : float
        The integration step [s].
    sensors : SensorConfig or None
        Sensor rates, noise, bias, field, pitot scale and dropouts (defaults when None).
    noise, bias, wind : bool
        The estimator case's flags (thesis Section 4.5).
    seed, repetition : int
        The noise streams' seed and repetition.
    config : AttitudeEKFConfig or None
        The filter's tuning (defaults when None).
    backend : {"auto", "numpy", "numba"}
        The filter's backend.

    Examples
    --------
    Ten seconds standing level: mode 1 averages, so there is no feedback yet.

    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> onboard = OnboardEstimator(0.005, noise=False, bias=False, wind=False, seed=0, backend="numpy")
    >>> state = SimpleNamespace(t=0.0, q_wxyz=np.array([1.0, 0, 0, 0]), omega_body=np.zeros(3),
    ...                         specific_force_body=np.array([0, 0, -9.81]), airspeed_mps=0.0,
    ...                         pos_ned=np.zeros(3), vel_ned=np.zeros(3))
    >>> onboard.observe(0, state, throttle=0.0)
    >>> onboard.feedback() is None
    True
    """

    def __init__(self, record_dt: float, *, sensors: SensorConfig | None = None, noise: bool, bias: bool,
                 wind: bool, seed: int, repetition: int = 0, config: AttitudeEKFConfig | None = None,
                 backend: Backend = "auto") -> None:
        sensors = SensorConfig() if sensors is None else sensors
        cfg = config or AttitudeEKFConfig()
        self.sensors = OnboardSensors(record_dt, config=sensors, noise=noise, bias=bias, wind=wind, seed=seed,
                                      repetition=repetition)
        self.aligner = SampleAligner(cfg.gps_delay_s)
        # the simulated magnetometer has no hard iron; the declination is the simulated field's, known beforehand
        self.filter = AttitudeFilter(cfg, calibration=Calibration(declination_deg=sensors.declination_deg),
                                     backend=backend)
        self.sample_steps = (self.sensors.imu_step, self.sensors.gps_step)
        """Every how many integration steps the IMU and the GPS sample: :meth:`wants` is ``k`` divisible by either."""
        self._feedback: RollFeedback | None = None
        self._rows: list[tuple[float, ...]] = []

    def wants(self, k: int) -> bool:
        """Whether integration step ``k`` carries a sensor sample (IMU or GPS)."""
        imu_every, gps_every = self.sample_steps
        return k % imu_every == 0 or k % gps_every == 0

    def observe(self, k: int, state: Any, throttle: float) -> None:
        """The sensors' readings of step ``k`` from the true ``state``; an IMU sample steps the filter.

        ``throttle`` is the command held over the step (the previous control sample's). Every step that
        :meth:`wants` must be observed, in order.
        """
        t = float(state.t)
        imu, gps = self.sensors.read(k, t, state.q_wxyz, state.omega_body, state.specific_force_body,
                                     airspeed_of(state), state.pos_ned, state.vel_ned)
        aligner = self.aligner
        if gps is not None:
            aligner.add_gps(gps.t, gps.lat_deg, gps.lon_deg, gps.alt_m, gps.vel_ned, gps.fix)
        if imu is None:
            return
        # magnetometer, pitot and throttle are sampled with the IMU: attached to this instant (a new magnetometer
        # reading, the pitot's airspeed with no sideslip, the throttle held), the GPS epoch by its latency;
        # the readings are in the step's types already (fresh float arrays, a judged GPS code): the unchecked
        # entry, as a log replay uses
        gps_vel, code = aligner.attach_gps(t)
        raw = self.filter.update_raw(t, imu.gyro, imu.accel, imu.mag, True, imu.ias, float(throttle), math.nan,
                                     0 if gps_vel is None else code, _ABSENT if gps_vel is None else gps_vel, 0)
        values = raw.tolist()
        q0, q1, q2, q3 = values[O_Q:O_Q + 4]
        b_p, b_q, b_r = values[O_BIAS:O_BIAS + 3]
        mode, flags = int(values[O_MODE]), int(values[O_FLAGS])
        valid = mode != _INIT and not flags & _NUMERIC_FAULT
        self._rows.append((t, q0, q1, q2, q3, b_p, b_q, b_r, float(valid), float(mode), float(flags)))
        if valid:  # roll of the ZYX angles (uavtrack.conventions.quaternion_to_euler), one quaternion
            phi = math.atan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
            gyro = imu.gyro
            self._feedback = RollFeedback(phi, float(gyro[0]) - b_p, float(gyro[2]) - b_r)
        else:
            self._feedback = None

    def feedback(self) -> RollFeedback | None:
        """φ, p, r for the roll channel from the latest IMU sample, or None while there is no attitude."""
        return self._feedback

    def track(self) -> OnboardTrack:
        """The filter's outputs so far, one row per IMU sample."""
        rows = np.array(self._rows, dtype=float).reshape(-1, 11)
        valid = rows[:, 8] > 0.5
        euler = quaternion_to_euler(rows[:, 1:5])
        euler[~valid] = math.nan
        bias = rows[:, 5:8].copy()
        bias[~valid] = math.nan
        return OnboardTrack(t=readonly(rows[:, 0], float, copy=False), euler=readonly(euler, float, copy=False),
                            bias=readonly(bias, float, copy=False), valid=readonly(valid, bool, copy=False),
                            mode=readonly(rows[:, 9], int, copy=False), flags=readonly(rows[:, 10], int, copy=False))
