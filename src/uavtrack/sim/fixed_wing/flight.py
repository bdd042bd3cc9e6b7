"""Closed-loop flight of a plan: JSBSim at 200 Hz, the autopilot at 25 Hz (docs/theory/nonlinear-flight.md).

:func:`fly` puts the aircraft on the runway, runs the :class:`~uavtrack.sim.fixed_wing.autopilot.Autopilot`
every 8th integration step (25 Hz control on the 200 Hz integration, so the 50 Hz IMU, the 25 Hz
control and the 4 Hz GPS all fall on whole steps) and records every field of the aircraft's state at
every step, with the commands held over it. The flight ends after the final standing period, when
an airframe part other than the wheels touches the ground (``"crashed"``), or at the plan's
``max_duration_s`` (``"timeout"``).

By default the roll controller gets the true roll angle and rates, so every estimator case flies the same
trajectory, as in the thesis' HIL tests (Sec. 4.5). With ``feedback = "estimate"`` it flies on an
estimate: an :class:`~uavtrack.sim.fixed_wing.onboard.OnboardEstimator` (the in-flight sensors and the
attitude filter, stepped at every sensor sample before the control sample of the same instant) gives φ
and the bias-corrected ``p, r``, and while it reports no attitude the roll channel holds the wings level
(``NavInput.hold_level``; the record's ``estimate_held``); or, for a stand-in, a ``phi_feedback``
callable gives φ from the state at the control sample.
"""

from __future__ import annotations

import math
import time
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

import numpy as np

from ..._validation import readonly
from ...design.controller import Controller
from ...errors import InvalidValueError
from ...models.ultrastick import SAMPLE_TIME
from ...status import RunStatus
from .aircraft_protocol import FlightAircraft, SampledAircraft, airspeed_of
from .autopilot import DONE, PHASES, Autopilot, AutopilotGains, AutopilotMemory, NavInput
from .loops import LongitudinalTrim
from .onboard import OnboardEstimator, OnboardTrack
from .plan import FlightPlan
from .record import STATUS_COMPLETED, STATUS_CRASHED, STATUS_TIMEOUT, FlightRecord, summarize
from .trim import lateral_trim_of, trim_of

__all__ = ["PhiFeedback", "ProgressCallback", "fly", "nav_input"]

PhiFeedback = Callable[[Any], float]
"""Returns the roll angle [rad] fed to the roll controller, given the aircraft state at a control sample."""
ProgressCallback = Callable[[float, float], None]
"""Called as ``progress(t, max_duration_s)`` about once per simulated second."""

_RECORDED = ("pos_ned", "vel_ned", "q_wxyz", "euler", "omega_body", "specific_force_body", "airspeed", "alpha",
             "beta", "wheels_on_ground", "airframe_contact", "surfaces", "throttle")
_ALIASES = {"airspeed_mps": "airspeed", "alpha_rad": "alpha", "beta_rad": "beta", "surfaces_rad": "surfaces"}
"""The wrapper's state names (with units) -> the record's names."""


def _floats3(vector: Any) -> tuple[float, float, float]:
    x, y, z = np.asarray(vector, dtype=float).reshape(3).tolist()
    return (x, y, z)


def nav_input(state: Any, phi_feedback: float | None = None) -> NavInput:
    """The autopilot's :class:`NavInput` from a wrapper state (the truth)."""
    wheels = state.wheels_on_ground
    contacts = wheels if type(wheels) is tuple else np.atleast_1d(wheels)
    return NavInput(t=float(state.t), position=_floats3(state.pos_ned), velocity=_floats3(state.vel_ned),
                    euler=_floats3(state.euler), omega=_floats3(state.omega_body), airspeed=airspeed_of(state),
                    wheels_on_ground=tuple(bool(w) for w in contacts), phi_feedback=phi_feedback)


def _with_estimate(fields: Sequence[Any], onboard: OnboardEstimator) -> NavInput:
    """The :class:`NavInput` of the navigation fields ``(t, position, velocity, euler, omega, airspeed, wheels)``
    with the roll channel's measurement from the on-board filter (or the wings held level)."""
    t, position, velocity, euler, omega, airspeed, wheels = fields
    fed = onboard.feedback()
    if fed is None:
        return NavInput(t, position, velocity, euler, omega, airspeed, wheels, hold_level=True)
    return NavInput(t, position, velocity, euler, omega, airspeed, wheels, fed.phi, (fed.p, fed.r))


_TOTAL_WIND = ("atmosphere/total-wind-north-fps", "atmosphere/total-wind-east-fps", "atmosphere/total-wind-down-fps")
"""JSBSim's wind at the aircraft including turbulence (the NED vector the air moves toward, ft/s)."""
_FT = 0.3048


def _wind_reader(aircraft: Any) -> Callable[[], tuple[float, float, float]] | None:
    """Reader of the total wind [m/s] through the wrapper's ``get_property`` (``None`` without it)."""
    getter = getattr(aircraft, "get_property", None)
    if getter is None:
        return None
    try:
        for name in _TOTAL_WIND:
            getter(name)
    except Exception:  # a stand-in aircraft without these properties: the constant wind is recorded
        return None

    def read() -> tuple[float, float, float]:
        north, east, down = (float(getter(name)) * _FT for name in _TOTAL_WIND)
        return (north, east, down)

    return read


def _state_names(state: Any) -> tuple[str, ...]:
    if is_dataclass(state):
        return tuple(f.name for f in fields(state))
    return tuple(name for name in vars(state) if not name.startswith("_"))


def fly(aircraft: FlightAircraft, plan: FlightPlan, controller: Controller, *,
        progress: ProgressCallback | None = None, phi_feedback: PhiFeedback | None = None,
        onboard: OnboardEstimator | None = None, gains: AutopilotGains | None = None,
        trim: tuple[LongitudinalTrim, tuple[float, float]] | None = None) -> FlightRecord:
    """Fly ``plan`` with ``controller`` in the roll channel.

    Parameters
    ----------
    aircraft : FlightAircraft
        The 6-DOF aircraft (``models.flight`` JSBSim wrapper, e.g.
        :class:`~uavtrack.models.flight.JSBSimAircraft`) with a 200 Hz step (``dt`` must divide the 0.04 s
        control step); it is reset onto the runway at the plan's heading.
    plan : FlightPlan
        The flight plan (:func:`~uavtrack.sim.fixed_wing.plan.default_plan`).
    controller : Controller
        A lateral controller: measurement ``(3,)`` = ``(p, r, phi)`` [rad/s, rad/s, rad], reference
        ``(2,)`` = ``(phi_ref, 0)``, demand ``(2,)`` = ``(delta_a, delta_r)`` [rad].
    progress : callable or None
        Optional ``progress(t, max_duration_s)`` (two floats, seconds), called about once per simulated
        second.
    phi_feedback : callable or None
        With ``plan.feedback == "estimate"`` and no ``onboard``: the roll angle [rad] (a float) fed to the
        controller, from the state at the control sample. Ignored with ``"truth"``.
    onboard : OnboardEstimator or None
        With ``plan.feedback == "estimate"``: the in-flight sensors and attitude filter whose output the
        roll channel flies on (module docstring); its outputs are the record's ``onboard`` track. Ignored
        with ``"truth"``.
    gains : AutopilotGains or None
        Autopilot gains (default :class:`AutopilotGains`).
    trim : tuple (LongitudinalTrim, tuple of 2 floats) or None
        Operating point of the longitudinal loops and the lateral trim ``(delta_a0, delta_r0)`` [rad];
        default: the aircraft's own level trim at the plan's cruise speed
        (``aircraft.reset_trimmed``, before it is put on the runway).

    Returns
    -------
    FlightRecord
        The 200 Hz record (arrays ``(T,)`` or ``(T, k)``, e.g. ``pos_ned (T, 3)``, ``euler (T, 3)``) and its
        summary (``flight.json``).

    Raises
    ------
    InvalidValueError
        ``plan.feedback == "estimate"`` with neither ``onboard`` nor ``phi_feedback``, or an ``aircraft.dt``
        that does not divide the control step.

    Examples
    --------
    The first 3 s of the default plan with the LQ tracker in the roll channel (needs JSBSim, the ``[sim]``
    extra): the aircraft stands on the runway, tail-dragger nose-up, and the plan times out in its first
    phase:

    >>> import dataclasses
    >>> import numpy as np
    >>> from uavtrack.design import PolePlacement, design_lq_tracker
    >>> from uavtrack.models.flight import JSBSimAircraft
    >>> from uavtrack.models.ultrastick import INPUT_LIMITS, design_model
    >>> from uavtrack.sim.fixed_wing import default_plan, fly
    >>> tracker = design_lq_tracker(
    ...     design_model(), Q1=[0.003, 0, 0, 0, 0, 0, 0, 0], Q2=[8.0, 0.1], R=[7000.0, 130.0],
    ...     prestabilize=PolePlacement(poles=(0.22, 0.37, 0.45, 0.49, 0.55, 0.56, 0.79, 0.86)))
    >>> controller = tracker.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS)
    >>> plan = dataclasses.replace(default_plan(), max_duration_s=3.0)
    >>> record = fly(JSBSimAircraft(seed=0), plan, controller)
    >>> record.summary.status, record.summary.lifted_off
    (<RunStatus.TIMEOUT: 'timeout'>, False)
    >>> record.summary.reason
    'the plan did not finish within max_duration_s = 3 s (phase stand)'
    >>> bool(record.wheels_on_ground[-1].all()), bool(8.0 < np.rad2deg(record.euler[-1, 1]) < 11.0)
    (True, True)
    """
    if plan.feedback == "estimate" and phi_feedback is None and onboard is None:
        raise InvalidValueError("plan.feedback = 'estimate' needs an onboard estimator or a phi_feedback callable; "
                                "got neither")
    dt = float(aircraft.dt)
    ratio = SAMPLE_TIME / dt
    decimation = int(round(ratio))
    if decimation < 1 or abs(ratio - decimation) > 1e-9:
        raise InvalidValueError(
            f"aircraft.dt must divide the control step {SAMPLE_TIME} s into whole steps; got dt = {dt}")
    estimate = plan.feedback == "estimate"
    feedback = phi_feedback if estimate and onboard is None else None
    onboard = onboard if estimate else None
    if trim is None:
        point = aircraft.reset_trimmed(airspeed_mps=plan.cruise_speed_mps, altitude_m=100.0,
                                       heading_rad=plan.runway_heading_deg * math.pi / 180.0)
        trim = (trim_of(point, float(point.theta_rad)), lateral_trim_of(point))
    autopilot = Autopilot(plan, controller, gains=gains, trim=trim[0], lateral_trim=trim[1])
    aircraft.reset_on_runway(plan.runway_heading_deg * math.pi / 180.0)
    loop = _loop_on_samples if isinstance(aircraft, SampledAircraft) else _loop_on_states
    result = loop(aircraft, autopilot, plan, decimation, feedback, progress, onboard)
    return _record(result.times, result.rows, result.commands, result.controls, result.memory, plan, controller,
                   aircraft, result.wall_s, result.status, result.reason,
                   None if onboard is None else onboard.track())


Control = tuple[int, int, float, float, float, bool, bool, bool, float, float, bool]
"""What a record keeps of a control sample: phase, waypoint, ``phi_ref``, lateral command (2), saturated (2),
whether the roll channel held the wings level for want of an estimate, the identification manoeuvre's input (2)
and whether the sample lies in the manoeuvre."""


@dataclass(frozen=True, eq=False)
class _LoopResult:
    """What the 200 Hz loop collected, before it is stacked into a :class:`FlightRecord`."""

    times: Any
    rows: dict[str, Any]
    commands: Any
    """``(T, 5)`` held commands (rows or an array)."""
    controls: Any
    """``(T, 11)`` control records (rows or an array)."""
    memory: AutopilotMemory
    wall_s: float
    status: RunStatus
    reason: str


def _control_sample(autopilot: Autopilot, memory: AutopilotMemory, nav: NavInput
                    ) -> tuple[tuple[float, ...], Control, AutopilotMemory]:
    """One 25 Hz autopilot sample: the held commands, what the record keeps of it, the next memory."""
    command, memory = autopilot.step(memory, nav)
    held = (command.aileron, command.elevator, command.rudder, command.throttle, command.brake)
    (aileron, rudder), (aileron_saturated, rudder_saturated) = command.lateral_command, command.lateral_saturated
    injected_aileron, injected_rudder = command.identification
    control = (memory.phase, memory.waypoint, command.phi_ref, aileron, rudder, aileron_saturated, rudder_saturated,
               nav.hold_level, injected_aileron, injected_rudder, command.identifying)
    return held, control, memory


def _timeout_reason(plan: FlightPlan, memory: AutopilotMemory) -> str:
    return f"the plan did not finish within max_duration_s = {plan.max_duration_s:g} s (phase {PHASES[memory.phase]})"


_STANDING: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 1.0)
_NO_CONTROL: Control = (0, 0, math.nan, 0.0, 0.0, False, False, False, 0.0, 0.0, False)


def _loop_on_states(aircraft: FlightAircraft, autopilot: Autopilot, plan: FlightPlan, decimation: int,
                    feedback: PhiFeedback | None, progress: ProgressCallback | None,
                    onboard: OnboardEstimator | None = None) -> _LoopResult:
    """The loop on any aircraft of the protocol: its full state read and recorded at every step."""
    state = aircraft.state()
    names = _state_names(state)
    rows: dict[str, list[Any]] = {name: [] for name in names if name != "t"}
    times: list[float] = []
    command_rows: list[tuple[float, ...]] = []
    control_rows: list[Control] = []
    read_wind = _wind_reader(aircraft)
    winds: list[tuple[float, float, float]] = []
    memory: AutopilotMemory = autopilot.initial_memory(nav_input(state))
    status, reason = STATUS_COMPLETED, ""
    held, control = _STANDING, _NO_CONTROL
    next_progress = 0.0
    wall_start = time.perf_counter()
    k = 0
    while True:
        if onboard is not None and onboard.wants(k):
            onboard.observe(k, state, held[3])
        if k % decimation == 0:
            phi = None if feedback is None else float(feedback(state))
            nav = nav_input(state, phi)
            held, control, memory = _control_sample(autopilot, memory,
                                                    nav if onboard is None else _with_estimate(nav[:7], onboard))
            aircraft.command(*held)
        times.append(float(state.t))
        for name in rows:
            rows[name].append(getattr(state, name))
        command_rows.append(held)
        control_rows.append(control)
        if read_wind is not None:
            winds.append(read_wind())
        if memory.phase == DONE:
            break
        if bool(state.airframe_contact):
            status, reason = STATUS_CRASHED, f"an airframe part touched the ground at t = {state.t:.2f} s"
            break
        if state.t >= plan.max_duration_s:
            status, reason = STATUS_TIMEOUT, _timeout_reason(plan, memory)
            break
        if progress is not None and state.t >= next_progress:
            progress(float(state.t), plan.max_duration_s)
            next_progress += 1.0
        aircraft.step()
        state = aircraft.state()
        k += 1
    wall = time.perf_counter() - wall_start
    recorded: dict[str, Any] = dict(rows)
    if winds:
        recorded["wind_ned"] = winds
    return _LoopResult(times, recorded, command_rows, control_rows, memory, wall, status, reason)


def _loop_on_samples(aircraft: Any, autopilot: Autopilot, plan: FlightPlan, decimation: int,
                     feedback: PhiFeedback | None, progress: ProgressCallback | None,
                     onboard: OnboardEstimator | None = None) -> _LoopResult:
    """The same loop on a :class:`SampledAircraft`: raw rows recorded; at the control samples the
    navigation fields of the row, and the full state only for a ``phi_feedback`` hook.

    The rows are converted once after the flight (inside the timed loop: the real-time factor counts
    it), and the commands and control records, which change only at the control samples, are kept
    once per sample and repeated over its steps; the record equals that of :func:`_loop_on_states`
    value for value.
    """
    sample, sample_time, contact = aircraft.sample, aircraft.sample_time, aircraft.sample_airframe_contact
    state_of, navigation, command = aircraft.state_of, aircraft.sample_navigation, aircraft.command
    step_sample = aircraft.step_sample
    # what the in-flight sensors read of a row: the wrapper's lean read-out when it has one
    truth_of = getattr(aircraft, "sample_sensor_truth", state_of)
    # onboard.wants(k), inlined (it runs at every step): its IMU and GPS sample steps
    imu_every, gps_every = (0, 0) if onboard is None else onboard.sample_steps
    row = sample()
    state = state_of(row)
    width = len(row)
    samples = array("d")  # the rows end to end: no object per step is kept (nor tracked by the collector)
    command_rows: list[tuple[float, ...]] = []
    control_rows: list[Control] = []
    extend = samples.extend
    memory: AutopilotMemory = autopilot.initial_memory(nav_input(state))
    status, reason = STATUS_COMPLETED, ""
    held, control = _STANDING, _NO_CONTROL
    max_duration = plan.max_duration_s
    next_progress = 0.0
    wall_start = time.perf_counter()
    k = 0
    while True:
        if onboard is not None and (k % imu_every == 0 or k % gps_every == 0):
            onboard.observe(k, truth_of(row), held[3])
        if k % decimation == 0:
            if feedback is None:  # what nav_input(state_of(row)) holds, without the rest of the state
                fields = navigation(row)
                nav = NavInput(*fields) if onboard is None else _with_estimate(fields, onboard)
            else:
                state = state_of(row)
                nav = nav_input(state, float(feedback(state)))
            held, control, memory = _control_sample(autopilot, memory, nav)
            command(*held)
            command_rows.append(held)
            control_rows.append(control)
        extend(row)
        if memory.phase == DONE:
            break
        t = sample_time(row)
        if contact(row):
            status, reason = STATUS_CRASHED, f"an airframe part touched the ground at t = {t:.2f} s"
            break
        if t >= max_duration:
            status, reason = STATUS_TIMEOUT, _timeout_reason(plan, memory)
            break
        if progress is not None and t >= next_progress:
            progress(float(t), max_duration)
            next_progress += 1.0
        row = step_sample()
        k += 1
    count = len(samples) // width
    rows = dict(aircraft.stack_samples(np.frombuffer(samples, dtype=float).reshape(count, width)))
    commands = np.repeat(np.asarray(command_rows, dtype=float), decimation, axis=0)[:count]
    controls = np.repeat(np.asarray(control_rows, dtype=float), decimation, axis=0)[:count]
    wall = time.perf_counter() - wall_start
    times = rows.pop("t")
    return _LoopResult(times, rows, commands, controls, memory, wall, status, reason)


def _record(times: Any, rows: dict[str, Any], command_rows: Any, control_rows: Any, memory: AutopilotMemory,
            plan: FlightPlan, controller: Controller, aircraft: Any, wall: float, status: RunStatus,
            reason: str, onboard: OnboardTrack | None = None) -> FlightRecord:
    t = readonly(times, float, copy=False)
    stacked = {_ALIASES.get(name, name): readonly(values, bool if name in ("wheels_on_ground", "airframe_contact")
                                                  else float, copy=False)
               for name, values in rows.items()
               if _ALIASES.get(name, name) in _RECORDED or _numeric(values[0])}
    for name in _RECORDED:
        if name not in stacked:
            raise InvalidValueError(f"the aircraft state must have a field '{name}'; it has {sorted(rows)}")
    if "wind_ned" in stacked:
        wind = stacked.pop("wind_ned")
    else:
        constant = np.asarray(getattr(aircraft, "wind_ned", (0.0, 0.0, 0.0)), dtype=float)
        wind = readonly(np.tile(constant, (t.size, 1)), float, copy=False)
    control = np.asarray(control_rows, dtype=float)
    summary = summarize(t, stacked["vel_ned"], stacked["wheels_on_ground"], stacked["airframe_contact"],
                        waypoints_passed=memory.waypoints_passed, waypoints_total=len(plan.waypoints), wall_s=wall,
                        status=status, reason=reason)
    extra = {name: value for name, value in stacked.items() if name not in _RECORDED}
    return FlightRecord(
        t=t, pos_ned=stacked["pos_ned"], vel_ned=stacked["vel_ned"], q_wxyz=stacked["q_wxyz"],
        euler=stacked["euler"], omega_body=stacked["omega_body"], specific_force_body=stacked["specific_force_body"],
        airspeed=stacked["airspeed"], alpha=stacked["alpha"], beta=stacked["beta"],
        wheels_on_ground=stacked["wheels_on_ground"].reshape(t.size, -1),
        airframe_contact=stacked["airframe_contact"], surfaces=stacked["surfaces"].reshape(t.size, -1),
        throttle=stacked["throttle"], wind_ned=wind, commands=readonly(command_rows, float, copy=False),
        phase=readonly(control[:, 0], int, copy=False), phase_names=PHASES,
        waypoint=readonly(control[:, 1], int, copy=False), phi_ref=readonly(control[:, 2], float, copy=False),
        lateral_command=readonly(control[:, 3:5], float, copy=False),
        lateral_saturated=readonly(control[:, 5:7], bool, copy=False), summary=summary, plan=plan,
        controller=str(getattr(controller, "name", type(controller).__name__)), waypoints_reached=memory.passed,
        extra=extra, estimate_held=readonly(control[:, 7], bool, copy=False), onboard=onboard,
        identification_input=readonly(control[:, 8:10], float, copy=False),
        identifying=readonly(control[:, 10], bool, copy=False))


def _numeric(value: Any) -> bool:
    try:
        array = np.asarray(value)
    except Exception:  # pragma: no cover - exotic field types are left out
        return False
    return array.dtype.kind in "biuf"
