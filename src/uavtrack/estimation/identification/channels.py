"""The lateral channels of a flight log on one time base (docs/theory/identification.md, data).

Identification needs the roll and yaw rates, the roll angle, the sideslip (when measured), the airspeed
and the aileron and rudder commands, on the IMU's time base. :func:`lateral_channels` takes them from a
:class:`~uavtrack.estimation.logs.types.FlightLog`:

* ``p``, ``r``: the gyro's x and z axes (a constant gyro bias is a per-segment offset of the fit);
* ``phi``, ``theta``: the log's reference attitude (Thor: the onboard GPS/INS filter; a ``uavtrack fly``
  log: the truth) at the nearest sample;
* ``beta``: the sideslip vane (``air.aos``), ``airspeed`` the air data (``air.speed``), interpolated;
* the surfaces, in the package's signs (``delta_a > 0`` rolls right, ``delta_r > 0`` is trailing edge
  left), by the first rule of :data:`SURFACE_RULES` whose channels the log has.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ...conventions import quaternion_to_euler
from ...errors import InvalidValueError, LogFormatError
from ..logs.types import FlightLog

__all__ = ["SURFACE_RULES", "LateralChannels", "lateral_channels"]


@dataclass(frozen=True)
class SurfaceRule:
    """How a log's extras give ``delta_a`` and ``delta_r`` [rad, package signs]."""

    name: str
    channels: tuple[str, ...]
    combine: Callable[[dict[str, FloatArray]], tuple[FloatArray, FloatArray]]
    note: str


SURFACE_RULES: tuple[SurfaceRule, ...] = (
    SurfaceRule("package", ("delta_a", "delta_r"), lambda c: (c["delta_a"], c["delta_r"]),
                "delta_a, delta_r as logged (package signs)"),
    SurfaceRule("uavtrack-fly", ("command_aileron", "command_rudder"),
                lambda c: (c["command_aileron"], c["command_rudder"]),
                "command_aileron, command_rudder of uavtrack fly (the actuator commands, package signs)"),
    SurfaceRule("umn-thor", ("da_l", "da_r", "dr"), lambda c: ((c["da_l"] - c["da_r"]) / 2.0, c["dr"]),
                "delta_a = (da_l - da_r) / 2 (UMN's aileron sign flipped), delta_r = dr"),
)
"""The surface rules, tried in order."""


@dataclass(frozen=True)
class LateralChannels:
    """Lateral channels on one uniform time base; every array has shape (N,).

    Attributes
    ----------
    t : ndarray
        Times [s] (uniform step ``dt``).
    dt : float
        Sample time [s].
    p, r, phi, theta : ndarray
        Body rates [rad/s] and attitude angles [rad].
    airspeed : ndarray
        Air data speed [m/s].
    beta, alpha : ndarray or None
        Sideslip and angle of attack [rad] when the log has them.
    delta_a, delta_r : ndarray
        Surface commands [rad], package signs.
    surface_rule : str
        The :data:`SURFACE_RULES` note of the surfaces.
    """

    t: FloatArray
    dt: float
    p: FloatArray
    r: FloatArray
    phi: FloatArray
    theta: FloatArray
    airspeed: FloatArray
    beta: FloatArray | None
    alpha: FloatArray | None
    delta_a: FloatArray
    delta_r: FloatArray
    surface_rule: str

    @property
    def commands(self) -> FloatArray:
        """``[delta_a, delta_r]`` (N, 2)."""
        return np.column_stack([self.delta_a, self.delta_r])

    def indices(self, t0: float, t1: float) -> tuple[int, int]:
        """The sample range ``[start, stop)`` of ``t0 <= t <= t1``."""
        return int(np.searchsorted(self.t, t0, side="left")), int(np.searchsorted(self.t, t1, side="right"))


def _on(t: FloatArray, source_t: FloatArray, value: FloatArray) -> FloatArray:
    """``value`` (on ``source_t``) at times ``t``: the same array when the bases agree, else interpolated."""
    if source_t.shape == t.shape and np.array_equal(source_t, t):
        return np.asarray(value, dtype=float)
    if source_t.size < 2:
        return np.full(t.shape, np.nan)
    out = np.interp(t, source_t, value, left=np.nan, right=np.nan)
    return np.asarray(out)


def _nearest(t: FloatArray, source_t: FloatArray, values: FloatArray, valid: np.ndarray) -> FloatArray:
    right = np.clip(np.searchsorted(source_t, t), 0, source_t.size - 1)
    left = np.clip(right - 1, 0, source_t.size - 1)
    nearest = np.where(np.abs(source_t[left] - t) <= np.abs(source_t[right] - t), left, right)
    out = np.asarray(values, dtype=float)[nearest].copy()
    out[~np.asarray(valid)[nearest]] = np.nan
    return out


def lateral_channels(log: FlightLog) -> LateralChannels:
    """The lateral channels of ``log`` on its IMU time base.

    Raises
    ------
    LogFormatError
        No surface channels (naming the rules tried), no reference attitude, no air data, or a
        non-uniform IMU time base.
    """
    t = np.asarray(log.imu.t, dtype=float)
    if t.size < 3:
        raise LogFormatError(f"the log has {t.size} IMU samples; identification needs a flight")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not (dt > 0 and np.all(np.abs(steps - dt) <= 0.01 * dt)):
        raise LogFormatError(f"imu.t: identification needs a uniform time base; steps range "
                             f"{steps.min():.6g} to {steps.max():.6g} s")
    rule = next((r for r in SURFACE_RULES if all(name in log.extras for name in r.channels)), None)
    if rule is None:
        tried = "; ".join(" + ".join(r.channels) for r in SURFACE_RULES)
        raise LogFormatError(f"the log has no surface channels (identification needs the aileron and rudder; "
                             f"looked for: {tried})")
    raw = {name: _on(t, log.extras[name].t, np.ravel(log.extras[name].value)) for name in rule.channels}
    delta_a, delta_r = rule.combine(raw)
    if log.reference is None or log.reference.t.size == 0:
        raise LogFormatError("the log has no reference attitude (identification needs the roll angle phi)")
    euler = quaternion_to_euler(log.reference.q_wxyz)
    phi = _nearest(t, log.reference.t, euler[:, 0], log.reference.valid)
    theta = _nearest(t, log.reference.t, euler[:, 1], log.reference.valid)
    if log.air is None:
        raise LogFormatError("the log has no air data (identification needs the airspeed)")
    air = log.air
    beta = None if air.aos is None else _on(t, air.t, air.aos)
    alpha = None if air.aoa is None else _on(t, air.t, air.aoa)
    return LateralChannels(
        t=t, dt=dt, p=np.asarray(log.imu.gyro[:, 0], dtype=float), r=np.asarray(log.imu.gyro[:, 2], dtype=float),
        phi=phi, theta=theta, airspeed=_on(t, air.t, air.speed), beta=beta, alpha=alpha,
        delta_a=np.asarray(delta_a, dtype=float), delta_r=np.asarray(delta_r, dtype=float), surface_rule=rule.note)


def used_channels(channels: LateralChannels, sideslip: bool) -> dict[str, FloatArray]:
    """The channels a fit reads, by name (``beta`` only with ``sideslip``)."""
    used = {"p": channels.p, "r": channels.r, "phi": channels.phi, "airspeed": channels.airspeed,
            "delta_a": channels.delta_a, "delta_r": channels.delta_r}
    if sideslip:
        if channels.beta is None:
            raise InvalidValueError("a 4-state fit needs the sideslip (air.aos)")
        used["beta"] = channels.beta
    return used
