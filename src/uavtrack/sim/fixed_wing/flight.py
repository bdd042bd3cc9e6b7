"""Closed-loop flight of a plan: JSBSim at 200 Hz, the autopilot at 25 Hz (``flight-simulation.md``).

:func:`fly` puts the aircraft on the runway, runs the :class:`~uavtrack.sim.fixed_wing.autopilot.Autopilot`
every 8th integration step (25 Hz control on the 200 Hz integration, so the 50 Hz IMU, the 25 Hz
control and the 4 Hz GPS all fall on whole steps) and records every field of the aircraft's state at
every step, with the commands held over it. The flight ends after the final standing period, when
an airframe part other than the wheels touches the ground (``"crashed"``), or at the plan's
``max_duration_s`` (``"timeout"``).

``feedback = "estimate"``: a ``phi_feedback`` callable, given the state at a control sample, returns
the roll angle fed to the roll controller (an estimator's); by default the controller gets the true
roll angle, so every estimator case flies the same trajectory (``flight-simulation.md``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import fields, is_dataclass
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...design.controller import Controller
from ...errors import InvalidValueError
from ...models.ultrastick import SAMPLE_TIME
from .aircraft_protocol import FlightAircraft, airspeed_of
from .autopilot import DONE, PHASES, Autopilot, AutopilotGains, AutopilotMemory, NavInput
from .loops import LongitudinalTrim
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


def nav_input(state: Any, phi_feedback: float | None = None) -> NavInput:
    """The autopilot's :class:`NavInput` from a wrapper state (the truth)."""
    return NavInput(t=float(state.t), position=np.asarray(state.pos_ned, dtype=float),
                    velocity=np.asarray(state.vel_ned, dtype=float), euler=np.asarray(state.euler, dtype=float),
                    omega=np.asarray(state.omega_body, dtype=float), airspeed=airspeed_of(state),
                    wheels_on_ground=tuple(bool(w) for w in np.atleast_1d(state.wheels_on_ground)),
                    phi_feedback=phi_feedback)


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
        gains: AutopilotGains | None = None,
        trim: tuple[LongitudinalTrim, tuple[float, float]] | None = None) -> FlightRecord:
    """Fly ``plan`` with ``controller`` in the roll channel.

    Parameters
    ----------
    aircraft
        The 6-DOF aircraft (``models.flight`` JSBSim wrapper) with a 200 Hz step; it is reset onto the
        runway at the plan's heading.
    plan
        The flight plan (:func:`~uavtrack.sim.fixed_wing.plan.default_plan`).
    controller
        A lateral controller (measurement ``(p, r, phi)``, reference ``(phi_ref, 0)``).
    progress
        Optional ``progress(t, max_duration_s)``, called about once per simulated second.
    phi_feedback
        With ``plan.feedback == "estimate"``: the roll angle fed to the controller, from the state
        at the control sample. Ignored with ``"truth"``.
    gains
        Autopilot gains (default :class:`AutopilotGains`).
    trim
        Operating point of the longitudinal loops and the lateral trim ``(delta_a0, delta_r0)``;
        default: the aircraft's own level trim at the plan's cruise speed
        (``aircraft.reset_trimmed``, before it is put on the runway).

    Returns
    -------
    FlightRecord
        The 200 Hz record and its summary (``flight.json``).
    """
    if plan.feedback == "estimate" and phi_feedback is None:
        raise InvalidValueError("plan.feedback = 'estimate' needs a phi_feedback callable; got None")
    dt = float(aircraft.dt)
    ratio = SAMPLE_TIME / dt
    decimation = int(round(ratio))
    if decimation < 1 or abs(ratio - decimation) > 1e-9:
        raise InvalidValueError(
            f"aircraft.dt must divide the control step {SAMPLE_TIME} s into whole steps; got dt = {dt}")
    feedback = phi_feedback if plan.feedback == "estimate" else None
    if trim is None:
        point = aircraft.reset_trimmed(airspeed_mps=plan.cruise_speed_mps, altitude_m=100.0,
                                       heading_rad=plan.runway_heading_deg * math.pi / 180.0)
        trim = (trim_of(point, float(point.theta_rad)), lateral_trim_of(point))
    autopilot = Autopilot(plan, controller, gains=gains, trim=trim[0], lateral_trim=trim[1])
    aircraft.reset_on_runway(plan.runway_heading_deg * math.pi / 180.0)
    state = aircraft.state()
    names = _state_names(state)
    rows: dict[str, list[Any]] = {name: [] for name in names if name != "t"}
    times: list[float] = []
    command_rows: list[tuple[float, ...]] = []
    control_rows: list[tuple[int, int, float, float, float, bool, bool]] = []
    read_wind = _wind_reader(aircraft)
    winds: list[tuple[float, float, float]] = []
    memory: AutopilotMemory = autopilot.initial_memory(nav_input(state))
    status, reason = STATUS_COMPLETED, ""
    held: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 1.0)
    control: tuple[int, int, float, float, float, bool, bool] = (0, 0, math.nan, 0.0, 0.0, False, False)
    next_progress = 0.0
    wall_start = time.perf_counter()
    k = 0
    while True:
        if k % decimation == 0:
            phi = None if feedback is None else float(feedback(state))
            command, memory = autopilot.step(memory, nav_input(state, phi))
            held = (command.aileron, command.elevator, command.rudder, command.throttle, command.brake)
            control = (memory.phase, memory.waypoint, command.phi_ref, float(command.lateral_command[0]),
                       float(command.lateral_command[1]), bool(command.lateral_saturated[0]),
                       bool(command.lateral_saturated[1]))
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
            status, reason = STATUS_TIMEOUT, (f"the plan did not finish within max_duration_s = "
                                              f"{plan.max_duration_s:g} s (phase {PHASES[memory.phase]})")
            break
        if progress is not None and state.t >= next_progress:
            progress(float(state.t), plan.max_duration_s)
            next_progress += 1.0
        aircraft.step()
        state = aircraft.state()
        k += 1
    wall = time.perf_counter() - wall_start
    if winds:
        rows["wind_ned"] = winds
    return _record(times, rows, command_rows, control_rows, memory, plan, controller, aircraft, wall, status, reason)


def _stack(values: Any, dtype: Any = float) -> FloatArray:
    array = np.asarray(values, dtype=dtype)
    array.setflags(write=False)
    return array


def _record(times: list[float], rows: dict[str, list[Any]], command_rows: list[tuple[float, ...]],
            control_rows: list[tuple[int, int, float, float, float, bool, bool]], memory: AutopilotMemory,
            plan: FlightPlan, controller: Controller, aircraft: Any, wall: float, status: str,
            reason: str) -> FlightRecord:
    t = _stack(times)
    stacked = {_ALIASES.get(name, name): _stack(values, bool if name in ("wheels_on_ground", "airframe_contact")
                                                else float)
               for name, values in rows.items()
               if _ALIASES.get(name, name) in _RECORDED or _numeric(values[0])}
    for name in _RECORDED:
        if name not in stacked:
            raise InvalidValueError(f"the aircraft state must have a field '{name}'; it has {sorted(rows)}")
    if "wind_ned" in stacked:
        wind = stacked.pop("wind_ned")
    else:
        constant = np.asarray(getattr(aircraft, "wind_ned", (0.0, 0.0, 0.0)), dtype=float)
        wind = _stack(np.tile(constant, (t.size, 1)))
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
        throttle=stacked["throttle"], wind_ned=wind, commands=_stack(command_rows),
        phase=_stack(control[:, 0], int), phase_names=PHASES, waypoint=_stack(control[:, 1], int),
        phi_ref=_stack(control[:, 2]), lateral_command=_stack(control[:, 3:5]),
        lateral_saturated=_stack(control[:, 5:7], bool), summary=summary, plan=plan,
        controller=str(getattr(controller, "name", type(controller).__name__)), waypoints_reached=memory.passed,
        extra=extra)


def _numeric(value: Any) -> bool:
    try:
        array = np.asarray(value)
    except Exception:  # pragma: no cover - exotic field types are left out
        return False
    return array.dtype.kind in "biuf"
