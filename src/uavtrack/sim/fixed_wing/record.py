"""The record of a nonlinear flight and its summary (docs/theory/nonlinear-flight.md, output
and checks).

:class:`FlightRecord` holds every field of the aircraft's state at the integration rate (200 Hz),
the commands sent, the autopilot's phase and roll reference, and a :class:`FlightSummary` with the
keys of ``flight.json``. :func:`summarize` computes the summary from the arrays alone (pure), so a
test can check it on hand-made arrays.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..._types import FloatArray
from ...status import RunStatus
from .plan import FlightPlan

if TYPE_CHECKING:
    from .onboard import OnboardTrack

__all__ = [
    "COMMAND_NAMES",
    "LIFTOFF_MIN_S",
    "SINK_WINDOW_S",
    "STOP_SPEED_MPS",
    "FlightRecord",
    "FlightSummary",
    "summarize",
]

COMMAND_NAMES = ("aileron", "elevator", "rudder", "throttle", "brake")
"""Columns of :attr:`FlightRecord.commands` (surfaces in rad, package signs; throttle and brake 0..1)."""
LIFTOFF_MIN_S = 1.0
"""All wheels off this long counts as lifted off."""
SINK_WINDOW_S = 1.0
"""The window before the first wheel contact in which the sink rate is taken."""
STOP_SPEED_MPS = 0.1
"""Ground speed below which the aircraft counts as stopped."""

STATUS_COMPLETED = RunStatus.COMPLETED
"""Alias of :attr:`uavtrack.status.RunStatus.COMPLETED` (kept for old imports)."""
STATUS_CRASHED = RunStatus.CRASHED
"""Alias of :attr:`uavtrack.status.RunStatus.CRASHED` (kept for old imports)."""
STATUS_TIMEOUT = RunStatus.TIMEOUT
"""Alias of :attr:`uavtrack.status.RunStatus.TIMEOUT` (kept for old imports)."""


@dataclass(frozen=True)
class FlightSummary:
    """The keys of ``flight.json`` (docs/theory/nonlinear-flight.md, output).

    Attributes
    ----------
    lifted_off : bool
        All wheels off the ground for at least 1 s.
    landed : bool
        Back on all wheels after lift-off, with no other part of the airframe touching after lift-off.
    stopped : bool
        Ground speed below 0.1 m/s at the end of the final standing period.
    max_sink_rate_mps : float
        Largest descent rate in the second before the first wheel contact after lift-off (``nan``
        without a touchdown).
    waypoints_passed, waypoints_total : int
        Waypoints passed within their radius, and the plan's count.
    liftoff_s, touchdown_s, stop_s : float or None
        Event times [s]: all wheels off (the start of the first 1-s airborne stretch), the first wheel
        contact after it, and the first time after touchdown the ground speed drops below 0.1 m/s.
    realtime_factor : float
        Simulated time over the wall time of the flight loop.
    duration_s : float
        Simulated time [s].
    status : RunStatus
        ``COMPLETED`` (``"completed"``), ``CRASHED`` (``"crashed"``: an airframe part other than the wheels
        touched the ground) or ``TIMEOUT`` (``"timeout"``); written to ``flight.json`` as the plain string.
    reason : str
        Why the flight ended early (empty when completed).
    """

    lifted_off: bool
    landed: bool
    stopped: bool
    max_sink_rate_mps: float
    waypoints_passed: int
    waypoints_total: int
    liftoff_s: float | None
    touchdown_s: float | None
    stop_s: float | None
    realtime_factor: float
    duration_s: float
    status: RunStatus = RunStatus.COMPLETED
    reason: str = ""

    @property
    def events(self) -> dict[str, float]:
        """The events that happened, ``{"liftoff": s, "touchdown": s, "stop": s}``."""
        pairs = (("liftoff", self.liftoff_s), ("touchdown", self.touchdown_s), ("stop", self.stop_s))
        return {name: float(value) for name, value in pairs if value is not None}

    @property
    def completed(self) -> bool:
        """The plan's checks all hold (docs/theory/nonlinear-flight.md, checks), sink-rate limit aside."""
        return (self.lifted_off and self.landed and self.stopped
                and self.waypoints_passed == self.waypoints_total and self.status == RunStatus.COMPLETED)

    def to_json(self) -> dict[str, Any]:
        """The keys of ``flight.json`` as plain JSON types (what :func:`json.dumps` writes).

        Returns
        -------
        dict
            Every attribute (``status`` as its string; a ``nan`` sink rate becomes ``None``) and the
            ``events`` table.

        Examples
        --------
        >>> import json, math
        >>> s = FlightSummary(lifted_off=False, landed=False, stopped=False, max_sink_rate_mps=math.nan,
        ...                   waypoints_passed=0, waypoints_total=3, liftoff_s=None, touchdown_s=None, stop_s=None,
        ...                   realtime_factor=10.0, duration_s=2.0)
        >>> data = s.to_json()
        >>> data["max_sink_rate_mps"], data["events"], data["status"]
        (None, {}, 'completed')
        >>> json.loads(json.dumps(data)) == data
        True
        """
        out: dict[str, Any] = asdict(self)
        if not math.isfinite(out["max_sink_rate_mps"]):
            out["max_sink_rate_mps"] = None
        out["status"] = RunStatus(self.status).value
        out["events"] = self.events
        return out

    def as_dict(self) -> dict[str, Any]:
        """Deprecated name of :meth:`to_json`."""
        warnings.warn("FlightSummary.as_dict() is deprecated; use to_json()", DeprecationWarning, stacklevel=2)
        return self.to_json()


def summarize(t: FloatArray, vel_ned: FloatArray, wheels_on_ground: NDArray[np.bool_],
              airframe_contact: NDArray[np.bool_], *, waypoints_passed: int, waypoints_total: int,
              wall_s: float, status: RunStatus = RunStatus.COMPLETED, reason: str = "") -> FlightSummary:
    """The :class:`FlightSummary` of the arrays of a flight (pure; module docstring).

    Parameters
    ----------
    t : (T,)
        Uniform sample times [s].
    vel_ned : (T, 3)
        Velocity [m/s].
    wheels_on_ground : (T, w)
        Contact flag of each wheel.
    airframe_contact : (T,)
        Any non-wheel contact point touching.
    waypoints_passed, waypoints_total
        From the autopilot and the plan.
    wall_s
        Wall time of the flight loop [s].
    """
    t = np.asarray(t, dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    ground = np.asarray(wheels_on_ground, dtype=bool).reshape(t.size, -1)
    any_wheel: NDArray[np.bool_] = np.asarray(ground.any(axis=1), dtype=bool)
    airborne: NDArray[np.bool_] = np.logical_not(any_wheel)
    need = max(1, int(round(LIFTOFF_MIN_S / dt))) if dt > 0 else 1
    liftoff_index = _first_run(airborne, need)
    lifted_off = liftoff_index is not None
    touchdown_index = None
    if liftoff_index is not None:
        after = np.flatnonzero(any_wheel[liftoff_index:])
        touchdown_index = int(liftoff_index + after[0]) if after.size else None
    sink = math.nan
    if touchdown_index is not None:
        window = max(1, int(round(SINK_WINDOW_S / dt)))
        start = max(0, touchdown_index - window)
        sink = float(np.max(np.asarray(vel_ned)[start:touchdown_index + 1, 2]))
    ground_speed = np.hypot(np.asarray(vel_ned)[:, 0], np.asarray(vel_ned)[:, 1])
    stop_index = None
    if touchdown_index is not None:
        slow = np.flatnonzero(ground_speed[touchdown_index:] < STOP_SPEED_MPS)
        stop_index = int(touchdown_index + slow[0]) if slow.size else None
    contact = np.asarray(airframe_contact, dtype=bool)
    clean = liftoff_index is not None and not bool(np.any(contact[liftoff_index:]))
    landed = touchdown_index is not None and clean and bool(ground[-1].all())
    stopped = touchdown_index is not None and bool(ground_speed[-1] < STOP_SPEED_MPS)
    duration = float(t[-1] - t[0]) if t.size else 0.0
    realtime = duration / wall_s if wall_s > 0 else math.inf

    def at(index: int | None) -> float | None:
        return None if index is None else float(t[index])

    return FlightSummary(lifted_off=lifted_off, landed=landed, stopped=stopped, max_sink_rate_mps=sink,
                         waypoints_passed=int(waypoints_passed), waypoints_total=int(waypoints_total),
                         liftoff_s=at(liftoff_index), touchdown_s=at(touchdown_index), stop_s=at(stop_index),
                         realtime_factor=float(realtime), duration_s=duration, status=RunStatus(status), reason=reason)


def _first_run(flags: NDArray[np.bool_], length: int) -> int | None:
    """Start index of the first run of at least ``length`` consecutive ``True`` values."""
    run = 0
    padded = np.concatenate([[False], flags, [False]]).astype(np.int8)
    edges = np.diff(padded)
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    for start, end in zip(starts, ends, strict=True):
        run = int(end - start)
        if run >= length:
            return int(start)
    return None


@dataclass(frozen=True, eq=False)
class FlightRecord:
    """Everything a nonlinear flight produced, at the integration rate (docs/theory/nonlinear-flight.md, output).

    Attributes
    ----------
    t : (T,)
        Time [s], uniform at the JSBSim step (1/200 s).
    pos_ned, vel_ned : (T, 3)
        Position about the runway origin [m] and ground velocity [m/s], NED.
    q_wxyz : (T, 4)
        Attitude quaternion body (FRD) to NED.
    euler : (T, 3)
        Roll, pitch, yaw [rad].
    omega_body : (T, 3)
        Body rates ``p, q, r`` [rad/s].
    specific_force_body : (T, 3)
        Specific force at the IMU [m/s^2], FRD.
    airspeed, alpha, beta : (T,)
        True airspeed [m/s], angle of attack and sideslip [rad].
    wheels_on_ground : (T, 3) bool
        Contact of each wheel (the wrapper's order).
    airframe_contact : (T,) bool
        Any other part of the airframe touching.
    surfaces : (T, k)
        Actual surface positions [rad] (the wrapper's order).
    throttle : (T,)
        Throttle the engine sees (0..1).
    wind_ned : (T, 3)
        Wind at the aircraft [m/s], the NED vector the air moves toward: JSBSim's total wind (steady
        wind plus turbulence) when the wrapper exposes it, else the wrapper's steady wind.
    commands : (T, 5)
        Commands held over each step, columns :data:`COMMAND_NAMES`.
    phase : (T,) int
        Index into :attr:`phase_names`.
    phase_names : tuple of str
        The autopilot's phase names.
    waypoint : (T,) int
        Index of the active waypoint.
    phi_ref : (T,)
        Roll reference of the roll controller [rad] (``nan`` on the ground).
    lateral_command : (T, 2)
        The roll controller's saturated command ``(delta_a, delta_r)`` before its 5-sample delay [rad].
    lateral_saturated : (T, 2) bool
        Where its demand reached the limits.
    summary : FlightSummary
        The ``flight.json`` keys.
    plan : FlightPlan
        The plan flown.
    controller : str
        Name of the roll controller.
    waypoints_reached : tuple of bool
        Per waypoint of the plan: passed within its radius (``False``: skipped after overshooting it).
    extra : mapping of str to array
        Further fields of the wrapper's state, stacked the same way.
    estimate_held : (T,) bool or None
        With ``feedback = "estimate"``: where the roll channel held the wings level because the on-board
        filter reported no attitude (its initialisation, a numeric fault); all False with the truth fed back.
    onboard : OnboardTrack or None
        With ``feedback = "estimate"`` and the on-board filter: its outputs at the IMU rate.
    identification_input : (T, 2) or None
        The identification manoeuvre's open-loop ``(delta_a, delta_r)`` [rad] held over each step: the part of
        ``commands``' aileron and rudder columns that the plan injected (zero outside the manoeuvre).
    identifying : (T,) bool or None
        Samples in an identification manoeuvre, from its first pulse to the end of the gap after its last
        sequence (:meth:`identification_windows`).
    """

    t: FloatArray
    pos_ned: FloatArray
    vel_ned: FloatArray
    q_wxyz: FloatArray
    euler: FloatArray
    omega_body: FloatArray
    specific_force_body: FloatArray
    airspeed: FloatArray
    alpha: FloatArray
    beta: FloatArray
    wheels_on_ground: NDArray[np.bool_]
    airframe_contact: NDArray[np.bool_]
    surfaces: FloatArray
    throttle: FloatArray
    wind_ned: FloatArray
    commands: FloatArray
    phase: NDArray[np.int_]
    phase_names: tuple[str, ...]
    waypoint: NDArray[np.int_]
    phi_ref: FloatArray
    lateral_command: FloatArray
    lateral_saturated: NDArray[np.bool_]
    summary: FlightSummary
    plan: FlightPlan
    controller: str
    waypoints_reached: tuple[bool, ...] = ()
    extra: Mapping[str, FloatArray] = field(default_factory=dict)
    estimate_held: NDArray[np.bool_] | None = None
    onboard: OnboardTrack | None = None
    identification_input: FloatArray | None = None
    identifying: NDArray[np.bool_] | None = None

    @property
    def on_ground(self) -> NDArray[np.bool_]:
        """Any wheel touching, ``(T,)``."""
        return np.asarray(self.wheels_on_ground.any(axis=1))

    @property
    def dt(self) -> float:
        """Record step [s]."""
        return float(self.t[1] - self.t[0])

    def command(self, name: str) -> FloatArray:
        """Column ``name`` of :attr:`commands` (one of :data:`COMMAND_NAMES`)."""
        return self.commands[:, COMMAND_NAMES.index(name)]

    def phase_mask(self, name: str) -> NDArray[np.bool_]:
        """Samples in phase ``name``."""
        return np.asarray(self.phase == self.phase_names.index(name))

    def identification_windows(self) -> tuple[tuple[float, float], ...]:
        """``(start, end)`` [s] of each identification manoeuvre flown, in order (one per identification leg).

        ``start`` is the first sample of the manoeuvre and ``end`` the first sample after it (the last
        sample where the flight ended inside it); empty without :attr:`identifying`.
        """
        if self.identifying is None or not np.any(self.identifying):
            return ()
        flags = np.concatenate([[False], np.asarray(self.identifying, dtype=bool), [False]]).astype(np.int8)
        edges = np.diff(flags)
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        last = self.t.size - 1
        return tuple((float(self.t[int(a)]), float(self.t[min(int(b), last)]))
                     for a, b in zip(starts, ends, strict=True))

    def identification_events(self) -> dict[str, float]:
        """``{"identification_start_1": s, "identification_end_1": s, ...}``: the times of
        :meth:`identification_windows`, numbered from 1 in flight order (the log's events)."""
        out: dict[str, float] = {}
        for i, (start, end) in enumerate(self.identification_windows(), start=1):
            out[f"identification_start_{i}"] = start
            out[f"identification_end_{i}"] = end
        return out

    def phase_times(self) -> dict[str, tuple[float, float]]:
        """``{phase: (first, last time)}`` of the phases that occurred."""
        out = {}
        for i, name in enumerate(self.phase_names):
            idx = np.flatnonzero(self.phase == i)
            if idx.size:
                out[name] = (float(self.t[idx[0]]), float(self.t[idx[-1]]))
        return out

