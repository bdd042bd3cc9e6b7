"""The 25 Hz autopilot of the nonlinear flight: phase logic around the roll channel and our loops.

docs/theory/nonlinear-flight.md (autopilot and flight plan): the roll channel is a ``design/`` lateral
controller (:class:`~uavtrack.sim.fixed_wing.lateral.LateralChannel`, with its 5-sample command
delay and saturation); pitch / altitude hold and airspeed hold are the loops of
:mod:`~uavtrack.sim.fixed_wing.loops`; guidance (:mod:`~uavtrack.sim.fixed_wing.guidance`) turns the
plan's waypoints into bounded roll commands (rate bounded at 40 deg/s, so that only the doublets
are steps). The roll controller's commands are deviations from the lateral trim (the linear
models are linearized about it), the longitudinal loops work about the longitudinal trim; both
come from the aircraft's own 17 m/s level trim (:func:`~uavtrack.sim.fixed_wing.flight.fly`).
The phases of the plan, in order:

``stand``
    Brakes on, throttle 0, for ``plan.stand_s``.
``takeoff``
    Take-off throttle, brakes off; the rudder (and the tail wheel it steers) holds the runway
    heading and centre line; ailerons neutral.
``climb``
    From the rotation speed (or when the wheels leave the ground): the roll channel takes over
    (bank bounded close to the ground), the pitch demand is bounded by ``climb_pitch_deg``, take-off
    throttle; guidance flies the first leg. Ends within 3 m of the leg's altitude.
``cruise`` / ``doublet``
    Waypoint legs at ``cruise_speed_mps``; on a leg with ``doublets`` the roll reference is the
    plan's doublet schedule (``+A`` then ``-A``) in its windows, counted from the time the aircraft
    is established on the leg, and the guidance's command elsewhere. On a leg with
    ``identification`` (phase ``cruise``) the plan's open-loop aileron and rudder sequences
    (:func:`identification_input`), counted from the same instant, are added to the surface commands
    the roll channel sends; the roll channel keeps flying the leg and works against them.
``approach``
    After the last waypoint: the straight final approach on the runway centre line, a linear glide
    path to the aim point, ``approach_speed_mps``, sink rate bounded by the plan's limit.
``flare``
    Below ``flare_height_m``: the sink-rate schedule ``hdot_ref = -max(flare_sink, h / tau)``
    (``tau`` continues the glide path's sink rate) on a tighter climb-rate loop plus a pitch
    schedule (a nose-up bias of 2 deg/s up to 4 deg), the airspeed held 2 m/s below the approach
    speed, bank bounded to 5 deg.
``rollout``
    From the first wheel contact after lift-off: throttle 0, rudder / tail-wheel heading hold (gains
    falling with the dynamic pressure, strong yaw-rate damping against ground loops), the roll
    channel holding the wings level, elevator up as the airspeed decays, brakes after
    ``brake_delay_s`` while both main wheels touch.
``final-stand``
    Once the ground speed is below :attr:`AutopilotGains.stop_speed`: full brakes, for
    ``plan.final_stand_s``; then ``done``.

:meth:`Autopilot.step` is a pure function of its frozen :class:`AutopilotMemory` and the
:class:`NavInput` of the sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from ...conventions import DEG, wrap_angle
from ...design.controller import Controller
from ...models.ultrastick import INPUT_LIMITS, RUDDER_LIMIT, SAMPLE_TIME
from ._scalar import clip as _clip
from .guidance import l1_roll_command, leg_geometry
from .lateral import LateralChannel, LateralMemory
from .loops import LongitudinalGains, LongitudinalMemory, LongitudinalTrim, longitudinal_step
from .plan import FlightPlan

__all__ = [
    "PHASES",
    "UMN_TRIM",
    "Autopilot",
    "AutopilotCommand",
    "AutopilotGains",
    "AutopilotMemory",
    "NavInput",
    "doublet_reference",
    "identification_input",
]

PHASES = ("stand", "takeoff", "climb", "cruise", "doublet", "approach", "flare", "rollout", "final-stand", "done")
"""Phase names; a record stores the index into this tuple."""
STAND, TAKEOFF, CLIMB, CRUISE, DOUBLET, APPROACH, FLARE, ROLLOUT, FINAL_STAND, DONE = range(len(PHASES))

UMN_TRIM = LongitudinalTrim(theta=0.05506, elevator=-0.0972, throttle=0.569)
"""UMN's 17 m/s level trim (docs/theory/ultrastick-model.md, data provenance), the loops' default operating
point."""
Vector3 = tuple[float, float, float]
LIFTOFF_CONFIRM_S = 1.0
"""All wheels off the ground this long counts as lifted off (docs/theory/nonlinear-flight.md, output)."""


class NavInput(NamedTuple):
    """What the autopilot measures at a control sample (truth by default; see ``feedback``).

    A named tuple of floats: it is built at every control sample.

    Attributes
    ----------
    t : float
        Time [s].
    position, velocity : (float, float, float)
        NED position about the runway origin [m] and velocity [m/s].
    euler : (float, float, float)
        Roll, pitch, yaw [rad].
    omega : (float, float, float)
        Body rates ``p, q, r`` [rad/s].
    airspeed : float
        True airspeed [m/s].
    wheels_on_ground : tuple of bool
        Contact of each wheel.
    phi_feedback : float or None
        Roll angle fed to the roll controller instead of ``euler[0]`` (an estimate), or ``None``.
    rate_feedback : (float, float) or None
        ``(p, r)`` fed to the roll controller instead of ``omega[0], omega[2]`` (the bias-corrected gyro),
        or ``None``.
    hold_level : bool
        The estimate is not available (the filter's initialisation, a numeric fault): the roll channel
        holds the wings level, its reference 0 and its measurement the level, still attitude
        (``phi = p = r = 0``), so that it commands no roll from what it cannot measure.
    """

    t: float
    position: Vector3
    velocity: Vector3
    euler: Vector3
    omega: Vector3
    airspeed: float
    wheels_on_ground: tuple[bool, ...]
    phi_feedback: float | None = None
    rate_feedback: tuple[float, float] | None = None
    hold_level: bool = False

    @property
    def on_ground(self) -> bool:
        """Any wheel touching."""
        return any(self.wheels_on_ground)

    @property
    def ground_speed(self) -> float:
        """Horizontal speed [m/s]."""
        return float(math.hypot(self.velocity[0], self.velocity[1]))


@dataclass(frozen=True)
class AutopilotGains:
    """Gains of the autopilot besides the roll controller (SI units, radians).

    Attributes
    ----------
    longitudinal : LongitudinalGains
        Altitude, pitch and airspeed loops.
    l1_distance : float
        Guidance look-ahead [m].
    roll_ref_rate : float
        Rate bound of the guidance's roll command [rad/s] (the doublet steps are not bounded).
    low_bank_height : float
        Height [m] below which the bank bound shrinks linearly (to 20 % at the ground).
    k_psi_ground, k_r_ground : float
        Runway heading hold: rudder per heading error [rad/rad] and per yaw rate [rad per rad/s].
    k_cross_ground : float
        Centre-line hold: heading correction per metre of cross-track error [rad/m].
    max_cross_correction : float
        Bound of that heading correction [rad].
    v_ground_gain : float
        Airspeed [m/s] above which the runway heading-hold gains fall as ``(v_ground_gain / V)^2``.
    takeoff_elevator : float
        Elevator during the take-off roll [rad].
    rollout_elevator : float
        Elevator at standstill in the roll-out (trailing edge up holds the tail down) [rad].
    rollout_brake : float
        Brake command in the roll-out (0..1), applied while both main wheels touch.
    stand_brake : float
        Brake command while standing (0..1).
    stop_speed : float
        Ground speed [m/s] below which the roll-out ends.
    flare_bank : float
        Bank bound in the flare [rad].
    flare_speed_drop : float
        The flare holds the approach speed less this [m/s] with the throttle (cut at touchdown).
    established_cross_m, established_track, established_bank : float
        A doublet leg's doublets start (``plan.doublet_lead_s`` later) once the aircraft is within
        this cross-track distance [m], track error [rad] and bank [rad] of the leg: doublets from
        straight and level flight.
    flare_pitch_rate, flare_pitch : float
        Pitch schedule of the flare: a nose-up bias on the pitch demand growing at this rate [rad/s]
        up to this bound [rad].
    """

    longitudinal: LongitudinalGains = field(default_factory=LongitudinalGains)
    l1_distance: float = 45.0
    roll_ref_rate: float = 40.0 * DEG
    low_bank_height: float = 20.0
    k_psi_ground: float = 1.0
    k_r_ground: float = 0.8
    k_cross_ground: float = 0.02
    max_cross_correction: float = 5.0 * DEG
    v_ground_gain: float = 8.0
    takeoff_elevator: float = 0.0
    rollout_elevator: float = -15.0 * DEG
    rollout_brake: float = 0.4
    stand_brake: float = 1.0
    stop_speed: float = 0.05
    flare_bank: float = 5.0 * DEG
    flare_speed_drop: float = 2.0
    established_cross_m: float = 10.0
    established_track: float = 5.0 * DEG
    established_bank: float = 5.0 * DEG
    flare_pitch_rate: float = 2.0 * DEG
    flare_pitch: float = 4.0 * DEG


@dataclass(frozen=True, eq=False)
class AutopilotMemory:
    """Everything the autopilot remembers between samples.

    Attributes
    ----------
    phase : int
        Index into :data:`PHASES`.
    phase_since : float
        Time the phase began [s].
    waypoint : int
        Index of the active waypoint (``len(plan.waypoints)`` once the route is done).
    passed : tuple of bool
        Waypoints passed within their radius.
    leg_start : tuple of float
        ``(north, east)`` where the active leg began [m].
    leg_since : float
        Time the active leg began [s].
    ground_altitude : float
        ``-position_down`` of the aircraft standing on its wheels (the zero of the height) [m].
    lateral : LateralMemory or None
        Roll channel memory while it is engaged.
    longitudinal : LongitudinalMemory
        Integrators of the longitudinal loops.
    phi_ref : float
        Last roll reference [rad] (the start of the guidance command's rate bound).
    applied : tuple of float
        ``(delta_a, delta_r)`` sent to the surfaces at the last sample [rad].
    airborne_since : float
        Time all wheels last left the ground (``nan`` on the ground) [s].
    lifted_off : bool
        All wheels were off for :data:`LIFTOFF_CONFIRM_S`.
    touchdown_time, stop_time : float
        Event times [s] (``nan`` until they happen).
    established_since : float
        Time the aircraft became established on the active leg (``nan`` until then): the clock of
        the leg's doublets.
    """

    phase: int
    phase_since: float
    waypoint: int
    passed: tuple[bool, ...]
    leg_start: tuple[float, float]
    leg_since: float
    ground_altitude: float
    lateral: LateralMemory | None
    longitudinal: LongitudinalMemory
    phi_ref: float
    applied: tuple[float, float]
    airborne_since: float
    lifted_off: bool
    touchdown_time: float
    stop_time: float
    established_since: float = math.nan

    @property
    def phase_name(self) -> str:
        """Name of the phase."""
        return PHASES[self.phase]

    @property
    def waypoints_passed(self) -> int:
        """Count of waypoints passed within their radius."""
        return int(sum(self.passed))


@dataclass(frozen=True, eq=False)
class AutopilotCommand:
    """Commands of one control sample (held for the next 8 JSBSim steps).

    Attributes
    ----------
    aileron, elevator, rudder : float
        Surface commands in the package's signs [rad].
    throttle, brake : float
        Normalized commands (0..1).
    phi_ref : float
        Roll reference given to the roll controller [rad] (``nan`` on the ground).
    lateral_command : (float, float)
        The roll controller's saturated command of this sample (before the delay) [rad]; zero on the ground.
    lateral_saturated : (bool, bool)
        Where its demand reached the limits.
    identification : (float, float)
        The identification manoeuvre's open-loop ``(delta_a, delta_r)`` added to ``aileron`` and ``rudder``
        at this sample [rad]; zero outside it.
    identifying : bool
        The sample lies in an identification manoeuvre (from its first pulse to the end of the gap after its
        last sequence).
    """

    aileron: float
    elevator: float
    rudder: float
    throttle: float
    brake: float
    phi_ref: float
    lateral_command: tuple[float, float]
    lateral_saturated: tuple[bool, bool]
    identification: tuple[float, float] = (0.0, 0.0)
    identifying: bool = False


_MEMORY_FIELDS = frozenset(AutopilotMemory.__dataclass_fields__)


def _evolve(memory: AutopilotMemory, **changes: object) -> AutopilotMemory:
    """``dataclasses.replace(memory, **changes)`` without its per-field bookkeeping (it runs at 25 Hz).

    :class:`AutopilotMemory` is frozen and has no ``__post_init__``, so a copy of its fields with
    the changes applied is the same object ``replace`` would build.
    """
    if not _MEMORY_FIELDS.issuperset(changes):
        raise TypeError(f"AutopilotMemory has no field(s) {sorted(set(changes) - _MEMORY_FIELDS)}")
    evolved = object.__new__(AutopilotMemory)
    evolved.__dict__.update(memory.__dict__, **changes)
    return evolved


def doublet_reference(time_on_leg: float, plan: FlightPlan) -> float | None:
    """Roll reference of the doublet schedule ``time_on_leg`` seconds into a doublet leg [rad].

    Doublet ``i`` starts at ``lead + i (2 hold + gap)``: ``+A`` for ``hold``, then ``-A`` for ``hold``.
    Returns ``None`` outside the doublet windows (the guidance flies the leg there).
    """
    hold, gap = plan.doublet_hold_s, plan.doublet_gap_s
    period = 2.0 * hold + gap
    for i in range(plan.doublet_count):
        start = plan.doublet_lead_s + i * period
        if start <= time_on_leg < start + hold:
            return plan.doublet_amplitude_deg * DEG
        if start + hold <= time_on_leg < start + 2.0 * hold:
            return -plan.doublet_amplitude_deg * DEG
    return None


def identification_input(time_on_leg: float, plan: FlightPlan) -> tuple[float, float] | None:
    """Open-loop ``(delta_a, delta_r)`` of the identification manoeuvre ``time_on_leg`` seconds into an
    identification leg [rad] (docs/theory/nonlinear-flight.md, identification manoeuvre).

    The manoeuvre starts at ``identification_lead_s`` and repeats ``identification_count`` times: the aileron
    sequence, ``identification_gap_s`` of quiet, the rudder sequence, the gap again. A sequence is the plan's
    pulses (:attr:`~uavtrack.sim.fixed_wing.plan.FlightPlan.identification_pulses`, e.g. ``+3T, -2T, +T, -T``)
    of the surface's amplitude. Returns ``(0, 0)`` in the gaps and ``None`` outside the manoeuvre.

    Examples
    --------
    >>> from uavtrack.sim.fixed_wing.plan import default_plan
    >>> plan = default_plan()  # 3-2-1-1 of T = 0.32 s, aileron 3 deg, rudder 2 deg, 3 s lead, 5 s gaps
    >>> [round(math.degrees(a), 6) for a in identification_input(3.0, plan)]
    [3.0, 0.0]
    >>> [round(math.degrees(a), 6) for a in identification_input(3.0 + 0.32 * 3.5, plan)]
    [-3.0, 0.0]
    >>> [round(math.degrees(a), 6) for a in identification_input(3.0 + 2.24 + 5.0 + 0.1, plan)]
    [0.0, 2.0]
    >>> identification_input(2.9, plan) is None
    True
    """
    t = time_on_leg - plan.identification_lead_s
    if t < 0.0 or t >= plan.identification_duration_s:
        return None
    pulse, sequence = plan.identification_pulse_s, plan.identification_sequence_s
    block = sequence + plan.identification_gap_s
    index = int(t // block)
    t -= index * block
    if t >= sequence:
        return (0.0, 0.0)
    start = 0.0
    value = 0.0
    for count in plan.identification_pulses:
        end = start + abs(count) * pulse
        if t < end:
            value = math.copysign(1.0, count)
            break
        start = end
    if index % 2 == 0:
        return (value * plan.identification_aileron_deg * DEG, 0.0)
    return (0.0, value * plan.identification_rudder_deg * DEG)


class Autopilot:
    """The autopilot of a flight plan around a lateral controller (module docstring).

    Parameters
    ----------
    plan
        The flight plan.
    controller
        The lateral controller of the roll channel.
    gains
        Autopilot gains (default :class:`AutopilotGains`).
    trim
        Operating point of the longitudinal loops (default :data:`UMN_TRIM`).
    lateral_trim
        ``(delta_a0, delta_r0)`` of the trimmed flight [rad]; the roll controller's commands are
        deviations from it (:class:`~uavtrack.sim.fixed_wing.lateral.LateralChannel`).
    dt
        Control sample time [s] (25 Hz, docs/theory/ultrastick-model.md: sampling).
    """

    def __init__(self, plan: FlightPlan, controller: Controller, *, gains: AutopilotGains | None = None,
                 trim: LongitudinalTrim = UMN_TRIM, lateral_trim: tuple[float, float] = (0.0, 0.0),
                 dt: float = SAMPLE_TIME) -> None:
        self.plan = plan
        self.lateral = LateralChannel(controller, limits=INPUT_LIMITS, trim=lateral_trim)
        self.gains = AutopilotGains() if gains is None else gains
        self.trim = trim
        self.dt = float(dt)
        self.runway_heading = plan.runway_heading_deg * DEG
        self.max_bank = plan.max_bank_deg * DEG
        self.climb_pitch = plan.climb_pitch_deg * DEG

    # ------------------------------------------------------------------ memory
    def initial_memory(self, nav: NavInput) -> AutopilotMemory:
        """Memory at the start of the plan, standing on the runway at ``nav``."""
        return AutopilotMemory(
            phase=STAND, phase_since=nav.t, waypoint=0, passed=(False,) * len(self.plan.waypoints),
            leg_start=(float(nav.position[0]), float(nav.position[1])), leg_since=nav.t,
            ground_altitude=-float(nav.position[2]), lateral=None, longitudinal=LongitudinalMemory(),
            phi_ref=0.0, applied=(0.0, 0.0), airborne_since=math.nan, lifted_off=False,
            touchdown_time=math.nan, stop_time=math.nan)

    # ------------------------------------------------------------------ step
    def step(self, memory: AutopilotMemory, nav: NavInput) -> tuple[AutopilotCommand, AutopilotMemory]:
        """Commands of this control sample and the next memory."""
        memory = self._track_contact(memory, nav)
        memory = self._transition(memory, nav)
        phase = memory.phase
        if phase in (STAND, FINAL_STAND, DONE):
            return self._standing(memory, nav)
        if phase == TAKEOFF:
            return self._takeoff(memory, nav)
        if phase == ROLLOUT:
            return self._rollout(memory, nav)
        return self._airborne(memory, nav)

    def height(self, memory: AutopilotMemory, nav: NavInput) -> float:
        """Height above the runway of the standing-on-wheels reference point [m]."""
        return -float(nav.position[2]) - memory.ground_altitude

    # ------------------------------------------------------------------ phase logic
    def _track_contact(self, memory: AutopilotMemory, nav: NavInput) -> AutopilotMemory:
        if nav.on_ground:
            return _evolve(memory, airborne_since=math.nan) if not math.isnan(memory.airborne_since) else memory
        since = nav.t if math.isnan(memory.airborne_since) else memory.airborne_since
        lifted = memory.lifted_off or (nav.t - since >= LIFTOFF_CONFIRM_S - 1e-9)
        if since is memory.airborne_since and lifted is memory.lifted_off:
            return memory  # nothing changed (the usual case in the air)
        return _evolve(memory, airborne_since=since, lifted_off=lifted)

    def _enter(self, memory: AutopilotMemory, phase: int, t: float, **changes: object) -> AutopilotMemory:
        return _evolve(memory, phase=phase, phase_since=t, **changes)

    def _transition(self, memory: AutopilotMemory, nav: NavInput) -> AutopilotMemory:
        plan, t, phase = self.plan, nav.t, memory.phase
        if phase == STAND:
            if t - memory.phase_since >= plan.stand_s - 1e-9:
                return self._enter(memory, TAKEOFF, t, leg_start=(float(nav.position[0]), float(nav.position[1])),
                                   leg_since=t)
            # the height reference follows the aircraft while it settles on its gear
            return _evolve(memory, ground_altitude=-float(nav.position[2]))
        if phase == TAKEOFF:
            if nav.airspeed >= plan.rotation_speed_mps or not nav.on_ground:
                lateral = self.lateral.initial_memory(memory.applied)
                return self._enter(memory, CLIMB, t, lateral=lateral, phi_ref=0.0)
            return memory
        if phase in (CLIMB, CRUISE, DOUBLET, APPROACH, FLARE):
            if memory.lifted_off and nav.on_ground:
                return self._enter(memory, ROLLOUT, t, touchdown_time=t)
            if phase in (CLIMB, CRUISE, DOUBLET):
                memory = self._advance_waypoint(memory, nav)
                if memory.waypoint >= len(plan.waypoints):
                    return self._enter(memory, APPROACH, t)
                target = plan.waypoints[memory.waypoint]
                if phase == CLIMB:
                    if memory.lifted_off and self.height(memory, nav) >= target.altitude_m - 3.0:
                        return self._enter(memory, CRUISE, t)
                    return memory
                if ((target.doublets or target.identification) and math.isnan(memory.established_since)
                        and self._established(memory, nav)):
                    memory = _evolve(memory, established_since=t)
                wanted = DOUBLET if (target.doublets and doublet_reference(t - memory.established_since, plan)
                                     is not None) else CRUISE
                return memory if wanted == phase else self._enter(memory, wanted, t)
            if phase == APPROACH and self.height(memory, nav) <= plan.flare_height_m:
                return self._enter(memory, FLARE, t)
            return memory
        if phase == ROLLOUT:
            if nav.ground_speed < self.gains.stop_speed and t - memory.phase_since > 1.0:
                return self._enter(memory, FINAL_STAND, t, stop_time=t)
            return memory
        if phase == FINAL_STAND and t - memory.phase_since >= plan.final_stand_s - 1e-9:
            return self._enter(memory, DONE, t)
        return memory

    def _advance_waypoint(self, memory: AutopilotMemory, nav: NavInput) -> AutopilotMemory:
        if memory.waypoint >= len(self.plan.waypoints):
            return memory
        target = self.plan.waypoints[memory.waypoint]
        position = (float(nav.position[0]), float(nav.position[1]))
        distance = math.hypot(target.north_m - position[0], target.east_m - position[1])
        reached = distance <= target.radius_m
        overshot = False
        if not reached and math.hypot(target.north_m - memory.leg_start[0], target.east_m - memory.leg_start[1]) > 1e-6:
            leg = leg_geometry(position, memory.leg_start, target.position)
            overshot = leg.along_m > leg.length_m + target.radius_m
        if not (reached or overshot):
            return memory
        passed = list(memory.passed)
        passed[memory.waypoint] = reached
        return _evolve(memory, waypoint=memory.waypoint + 1, passed=tuple(passed), leg_start=target.position,
                       leg_since=nav.t, established_since=math.nan)

    def _established(self, memory: AutopilotMemory, nav: NavInput) -> bool:
        """On the active leg: close to its line, tracking along it, wings nearly level."""
        g = self.gains
        target = self.plan.waypoints[memory.waypoint].position
        if math.hypot(target[0] - memory.leg_start[0], target[1] - memory.leg_start[1]) < 1e-6:
            return True
        leg = leg_geometry((float(nav.position[0]), float(nav.position[1])), memory.leg_start, target)
        course = math.atan2(float(nav.velocity[1]), float(nav.velocity[0]))
        track_error = wrap_angle(course - math.atan2(leg.direction[1], leg.direction[0]))
        return (abs(leg.cross_m) <= g.established_cross_m and abs(track_error) <= g.established_track
                and abs(float(nav.euler[0])) <= g.established_bank)

    # ------------------------------------------------------------------ phase laws
    def _ground_steering(self, nav: NavInput, heading: float) -> float:
        """Rudder (and tail wheel) holding ``heading`` and the runway centre line [rad]."""
        start = (0.0, 0.0)
        direction = (math.cos(self.runway_heading), math.sin(self.runway_heading))
        leg = leg_geometry((float(nav.position[0]), float(nav.position[1])), start,
                           (direction[0] * 1000.0, direction[1] * 1000.0))
        g = self.gains
        correction = _clip(g.k_cross_ground * leg.cross_m, -g.max_cross_correction, g.max_cross_correction)
        target = heading - correction
        # the rudder's yaw authority grows with the dynamic pressure: the gains fall as 1 / V^2 above v_ground_gain
        schedule = min(1.0, (g.v_ground_gain / max(nav.airspeed, 1e-3)) ** 2)
        # delta_r > 0 (trailing edge left) yaws the nose left: positive for a heading right of the target
        error = wrap_angle(float(nav.euler[2]) - target)
        rudder = schedule * (g.k_psi_ground * error + g.k_r_ground * float(nav.omega[2]))
        return _clip(rudder, -RUDDER_LIMIT, RUDDER_LIMIT)

    def _command(self, memory: AutopilotMemory, *, aileron: float, elevator: float, rudder: float, throttle: float,
                 brake: float, phi_ref: float = math.nan, lateral_command: tuple[float, float] = (0.0, 0.0),
                 lateral_saturated: tuple[bool, bool] = (False, False),
                 changes: dict[str, object] | None = None,
                 identification: tuple[float, float] | None = None) -> tuple[AutopilotCommand, AutopilotMemory]:
        """The command of this sample and the memory with ``applied`` (and ``changes``) set; ``identification``
        (the manoeuvre's input, already in ``aileron`` and ``rudder``) marks a sample of the manoeuvre."""
        if identification is None:
            command = AutopilotCommand(
                aileron=float(aileron), elevator=float(elevator), rudder=float(rudder), throttle=float(throttle),
                brake=float(brake), phi_ref=float(phi_ref),
                lateral_command=lateral_command, lateral_saturated=lateral_saturated)
        else:
            command = AutopilotCommand(
                aileron=float(aileron), elevator=float(elevator), rudder=float(rudder), throttle=float(throttle),
                brake=float(brake), phi_ref=float(phi_ref), lateral_command=lateral_command,
                lateral_saturated=lateral_saturated, identification=identification, identifying=True)
        return command, _evolve(memory, **(changes or {}), applied=(float(aileron), float(rudder)))

    def _standing(self, memory: AutopilotMemory, nav: NavInput) -> tuple[AutopilotCommand, AutopilotMemory]:
        return self._command(memory, aileron=0.0, elevator=0.0, rudder=0.0,
                             throttle=0.0, brake=self.gains.stand_brake)

    def _takeoff(self, memory: AutopilotMemory, nav: NavInput) -> tuple[AutopilotCommand, AutopilotMemory]:
        rudder = self._ground_steering(nav, self.runway_heading)
        return self._command(memory, aileron=0.0, elevator=self.gains.takeoff_elevator, rudder=rudder,
                             throttle=self.plan.takeoff_throttle, brake=0.0)

    def _rollout(self, memory: AutopilotMemory, nav: NavInput) -> tuple[AutopilotCommand, AutopilotMemory]:
        g = self.gains
        rudder = self._ground_steering(nav, self.runway_heading)
        # up elevator as the dynamic pressure decays (airspeed, so that a headwind does not lift it off again)
        slow = min(1.0, max(0.0, 1.0 - nav.airspeed / self.plan.rotation_speed_mps))
        elevator = g.rollout_elevator * slow
        mains_down = len(nav.wheels_on_ground) < 2 or (nav.wheels_on_ground[0] and nav.wheels_on_ground[1])
        braking = nav.t - memory.phase_since >= self.plan.brake_delay_s and mains_down
        brake = g.rollout_brake if braking else 0.0
        aileron = 0.0
        if memory.lateral is not None:
            # the roll channel keeps the wings level (phi_ref = 0) while the rudder steers on the runway
            p, r = self._rates_measured(nav)
            out, lateral = self.lateral.step(memory.lateral, p, r, self._phi_measured(nav), 0.0, 0.0)
            aileron = out.applied[0]
            memory = _evolve(memory, lateral=lateral)
        return self._command(memory, aileron=aileron, elevator=elevator, rudder=rudder, throttle=0.0, brake=brake)

    @staticmethod
    def _phi_measured(nav: NavInput) -> float:
        if nav.hold_level:
            return 0.0
        return float(nav.euler[0]) if nav.phi_feedback is None else float(nav.phi_feedback)

    @staticmethod
    def _rates_measured(nav: NavInput) -> tuple[float, float]:
        """``(p, r)`` of the roll channel: the truth, the fed-back gyro, or zero while the wings are held."""
        if nav.hold_level:
            return 0.0, 0.0
        if nav.rate_feedback is None:
            return float(nav.omega[0]), float(nav.omega[2])
        return float(nav.rate_feedback[0]), float(nav.rate_feedback[1])

    def _bank_limit(self, memory: AutopilotMemory, nav: NavInput) -> float:
        if memory.phase == FLARE:
            return self.gains.flare_bank
        fraction = min(1.0, max(0.2, self.height(memory, nav) / self.gains.low_bank_height))
        return self.max_bank * fraction

    def _roll_reference(self, memory: AutopilotMemory, nav: NavInput) -> tuple[float, float]:
        """``(phi_ref, phi_ref_next)`` for the roll channel; the guidance's command is rate bounded
        from the last reference (after a doublet, from its last value)."""
        plan = self.plan
        position = (float(nav.position[0]), float(nav.position[1]))
        velocity = (float(nav.velocity[0]), float(nav.velocity[1]))
        heading = float(nav.euler[2])
        if memory.phase in (APPROACH, FLARE):
            start, end = plan.approach_entry, plan.touchdown_point
        else:
            start, end = memory.leg_start, plan.waypoints[memory.waypoint].position
            if math.hypot(end[0] - start[0], end[1] - start[1]) < 1e-6:
                start = position
        if memory.phase == DOUBLET:
            t_leg = nav.t - memory.established_since
            now = doublet_reference(t_leg, plan)
            ahead = doublet_reference(t_leg + self.dt, plan)
            value = 0.0 if now is None else now
            return value, value if ahead is None else ahead
        limit = self._bank_limit(memory, nav)
        wanted = l1_roll_command(position, velocity, heading, start, end, l1_distance=self.gains.l1_distance,
                                 max_bank=limit)
        step = self.gains.roll_ref_rate * self.dt
        value = _clip(wanted, memory.phi_ref - step, memory.phi_ref + step)
        value = _clip(value, -limit, limit)
        return value, value

    def _airborne(self, memory: AutopilotMemory, nav: NavInput) -> tuple[AutopilotCommand, AutopilotMemory]:
        plan, g = self.plan, self.gains
        phase = memory.phase
        phi_ref, phi_next = (0.0, 0.0) if nav.hold_level else self._roll_reference(memory, nav)
        lateral = memory.lateral if memory.lateral is not None else self.lateral.initial_memory(memory.applied)
        p, r = self._rates_measured(nav)
        out, lateral = self.lateral.step(lateral, p, r, self._phi_measured(nav), phi_ref, phi_next)
        height = self.height(memory, nav)
        climb_rate = -float(nav.velocity[2])
        throttle_override: float | None = None
        theta_max: float | None = None
        climb_rate_ref: float | None = None
        climb_ff = 0.0
        theta_bias = 0.0
        max_sink = plan.sink_rate_limit_mps
        if phase in (APPROACH, FLARE):
            leg = leg_geometry((float(nav.position[0]), float(nav.position[1])), plan.approach_entry,
                               plan.touchdown_point)
            to_go = leg.length_m - leg.along_m
            fraction = min(1.0, max(0.0, to_go / plan.approach_length_m))
            altitude_ref = plan.approach_altitude_m * fraction
            slope = plan.approach_altitude_m / plan.approach_length_m
            if 0.0 < fraction < 1.0:
                climb_ff = -nav.ground_speed * slope
            speed_ref = plan.approach_speed_mps
            max_sink = 0.8 * plan.sink_rate_limit_mps
            if phase == FLARE:
                tau = plan.flare_height_m / max(plan.approach_speed_mps * slope, plan.flare_sink_rate_mps)
                climb_rate_ref = -max(plan.flare_sink_rate_mps, max(height, 0.0) / tau)
                speed_ref = plan.approach_speed_mps - g.flare_speed_drop
                theta_bias = min(g.flare_pitch_rate * (nav.t - memory.phase_since), g.flare_pitch)
                theta_max = self.climb_pitch
        else:
            altitude_ref = plan.waypoints[min(memory.waypoint, len(plan.waypoints) - 1)].altitude_m
            speed_ref = plan.cruise_speed_mps
            if phase == CLIMB:
                throttle_override = plan.takeoff_throttle
                theta_max = self.climb_pitch
        command, longitudinal = longitudinal_step(
            g.longitudinal, self.trim, memory.longitudinal, dt=self.dt, altitude=height, climb_rate=climb_rate,
            theta=float(nav.euler[1]), q=float(nav.omega[1]), airspeed=nav.airspeed, altitude_ref=altitude_ref,
            speed_ref=speed_ref, max_climb=plan.max_climb_rate_mps, max_sink=max_sink, climb_rate_ff=climb_ff,
            theta_max=theta_max, throttle_override=throttle_override, climb_rate_ref=climb_rate_ref,
            flare=phase == FLARE, theta_bias=theta_bias)
        aileron, rudder = out.applied
        injected = self._identification(memory, nav)
        if injected is not None:
            aileron, rudder = aileron + injected[0], rudder + injected[1]
        return self._command(memory, aileron=aileron, elevator=command.elevator,
                             rudder=rudder, throttle=command.throttle, brake=0.0, phi_ref=phi_ref,
                             lateral_command=out.command, lateral_saturated=out.saturated,
                             changes={"lateral": lateral, "longitudinal": longitudinal, "phi_ref": phi_ref},
                             identification=injected)

    def _identification(self, memory: AutopilotMemory, nav: NavInput) -> tuple[float, float] | None:
        """The identification manoeuvre's input at this sample, on an identification leg in ``cruise`` once
        established (``None`` elsewhere)."""
        waypoints = self.plan.waypoints
        if (memory.phase != CRUISE or math.isnan(memory.established_since) or memory.waypoint >= len(waypoints)
                or not waypoints[memory.waypoint].identification):
            return None
        return identification_input(nav.t - memory.established_since, self.plan)

