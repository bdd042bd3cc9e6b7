"""The autopilot's own longitudinal loops: altitude / climb-rate / pitch hold and airspeed hold.

docs/theory/nonlinear-flight.md (autopilot and flight plan) asks for pitch / altitude hold and airspeed
hold as simple loops of our own next to the ``design/`` roll controller. They are cascaded
proportional-integral loops, sampled at the control rate (docs/theory/ultrastick-model.md: sampling, 25 Hz):

- altitude -> climb-rate demand ``hdot_ref = sat(k_h (h_ref - h) + hdot_ff)``, bounded by the
  largest sink and climb rates (the sink bound is the plan's sink-rate limit on the approach);
- climb rate -> pitch demand ``theta_ref = theta_0 + k_hdot e + I``, ``e = hdot_ref - hdot``;
- pitch -> elevator ``delta_e = delta_e0 - k_theta (theta_ref - theta) + k_q q`` (elevator positive
  trailing edge down gives a nose-down moment, as JSBSim's convention and the UMN ``Cmde < 0``);
- airspeed -> throttle ``delta_t = delta_t0 + k_v e_v + I_v + k_t,hdot hdot_ref``.

Anti-windup by conditional integration: an integrator does not integrate in the direction that
drives its saturated output further into the limit, and every integrator is bounded
(:attr:`LongitudinalGains.integrator_limit_fraction` of the output range), so a test can check
that in trimmed flight no integrator reaches its bound. All functions are pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "LongitudinalCommand",
    "LongitudinalGains",
    "LongitudinalMemory",
    "LongitudinalTrim",
    "longitudinal_step",
    "pi_step",
]


def pi_step(integral: float, error: float, *, kp: float, ki: float, dt: float, offset: float,
            low: float, high: float, integral_limit: float) -> tuple[float, float, bool]:
    """One sample of a PI loop with conditional-integration anti-windup and a bounded integrator.

    Returns ``(output, integral_next, saturated)``: ``output = clip(offset + kp e + integral)``; the
    integrator is advanced by ``ki e dt`` unless the output is saturated and the error pushes it
    further out, then clipped to ``+-integral_limit``.
    """
    raw = offset + kp * error + integral
    output = min(high, max(low, raw))
    saturated = raw != output
    pushes_out = (raw > high and error > 0.0) or (raw < low and error < 0.0)
    if not pushes_out:
        integral = integral + ki * error * dt
    integral = min(integral_limit, max(-integral_limit, integral))
    return output, integral, saturated


@dataclass(frozen=True)
class LongitudinalGains:
    """Gains and limits of the longitudinal loops (SI units, radians).

    Attributes
    ----------
    k_h : float
        Altitude error to climb-rate demand [1/s].
    k_hdot, ki_hdot : float
        Climb-rate error to pitch demand [rad per m/s] and its integral gain [rad per m].
    k_hdot_flare : float
        The climb-rate gain in the flare (a tighter sink-rate hold close to the ground).
    k_theta, k_q : float
        Pitch error to elevator [rad/rad] and pitch-rate damping [rad per rad/s].
    k_v, ki_v : float
        Airspeed error to throttle [1 per m/s] and its integral gain [1 per m].
    k_throttle_climb : float
        Feed-forward of the climb-rate demand to the throttle [1 per m/s].
    theta_min, theta_max : float
        Bounds of the pitch demand [rad].
    elevator_limit : float
        Elevator deflection bound [rad] (the aircraft's surface limit).
    integrator_limit_fraction : float
        Integrator bound as a fraction of its output's half range.
    speed_protection : float
        Airspeed margin [m/s] below the demanded speed at which the climb-rate demand is cut
        (``hdot_ref`` reduced by ``k_speed_protection`` per m/s below the margin).
    k_speed_protection : float
        Climb-rate reduction per m/s of airspeed below the protection margin [1/s].
    """

    k_h: float = 0.25
    k_hdot: float = 0.06
    ki_hdot: float = 0.03
    k_hdot_flare: float = 0.12
    k_theta: float = 1.0
    k_q: float = 0.1
    k_v: float = 0.12
    ki_v: float = 0.05
    k_throttle_climb: float = 0.05
    theta_min: float = -15.0 * math.pi / 180.0
    theta_max: float = 20.0 * math.pi / 180.0
    elevator_limit: float = 25.0 * math.pi / 180.0
    integrator_limit_fraction: float = 0.6
    speed_protection: float = 3.0
    k_speed_protection: float = 1.0

    @property
    def climb_integral_limit(self) -> float:
        """Bound of the climb-rate loop's integrator [rad of pitch demand]."""
        return self.integrator_limit_fraction * 0.5 * (self.theta_max - self.theta_min)

    @property
    def speed_integral_limit(self) -> float:
        """Bound of the airspeed loop's integrator [throttle]."""
        return self.integrator_limit_fraction * 0.5


@dataclass(frozen=True)
class LongitudinalTrim:
    """Operating point the loops work about: pitch [rad], elevator [rad] and throttle [0, 1]."""

    theta: float = 0.0
    elevator: float = 0.0
    throttle: float = 0.5


@dataclass(frozen=True)
class LongitudinalMemory:
    """Integrator states of the climb-rate and airspeed loops."""

    climb_integral: float = 0.0
    speed_integral: float = 0.0


@dataclass(frozen=True)
class LongitudinalCommand:
    """Outputs of one sample of the longitudinal loops and the demands on the way."""

    elevator: float
    throttle: float
    hdot_ref: float
    theta_ref: float
    climb_saturated: bool
    speed_saturated: bool


def longitudinal_step(gains: LongitudinalGains, trim: LongitudinalTrim, memory: LongitudinalMemory, *,
                      dt: float, altitude: float, climb_rate: float, theta: float, q: float, airspeed: float,
                      altitude_ref: float, speed_ref: float, max_climb: float, max_sink: float,
                      climb_rate_ff: float = 0.0, theta_max: float | None = None,
                      throttle_override: float | None = None,
                      climb_rate_ref: float | None = None,
                      flare: bool = False, theta_bias: float = 0.0) -> tuple[LongitudinalCommand, LongitudinalMemory]:
    """One control sample of the altitude, pitch and airspeed loops (module docstring).

    Parameters
    ----------
    gains, trim, memory
        Loop gains, operating point and integrator states.
    dt
        Sample time [s].
    altitude, climb_rate, theta, q, airspeed
        Measured altitude above the runway [m], climb rate (``-v_down``) [m/s], pitch [rad],
        pitch rate [rad/s] and airspeed [m/s].
    altitude_ref, speed_ref
        Demanded altitude [m] and airspeed [m/s].
    max_climb, max_sink
        Bounds of the climb-rate demand [m/s] (both positive).
    climb_rate_ff
        Feed-forward climb rate added to the altitude loop's demand (a glide path) [m/s].
    theta_max
        Tighter upper pitch bound for this sample [rad] (rotation, flare).
    throttle_override
        Fixed throttle (take-off, climb, flare); the airspeed integrator then holds.
    climb_rate_ref
        Climb-rate demand that replaces the altitude loop (the flare's sink-rate schedule).
    flare
        Use :attr:`LongitudinalGains.k_hdot_flare` in the climb-rate loop.
    theta_bias
        Added to the pitch demand (the flare's pitch schedule) [rad].
    """
    hdot_ref = gains.k_h * (altitude_ref - altitude) + climb_rate_ff if climb_rate_ref is None else climb_rate_ref
    shortfall = (speed_ref - gains.speed_protection) - airspeed
    if shortfall > 0.0:
        hdot_ref -= gains.k_speed_protection * shortfall
    hdot_ref = min(max_climb, max(-max_sink, hdot_ref))
    upper = gains.theta_max if theta_max is None else min(theta_max, gains.theta_max)
    theta_ref, climb_integral, climb_saturated = pi_step(
        memory.climb_integral, hdot_ref - climb_rate, kp=gains.k_hdot_flare if flare else gains.k_hdot,
        ki=gains.ki_hdot, dt=dt, offset=trim.theta + theta_bias,
        low=gains.theta_min, high=upper,
        integral_limit=gains.climb_integral_limit)
    elevator = trim.elevator - gains.k_theta * (theta_ref - theta) + gains.k_q * q
    elevator = min(gains.elevator_limit, max(-gains.elevator_limit, elevator))
    if throttle_override is not None:
        throttle, speed_integral, speed_saturated = throttle_override, memory.speed_integral, False
    else:
        throttle, speed_integral, speed_saturated = pi_step(
            memory.speed_integral, speed_ref - airspeed, kp=gains.k_v, ki=gains.ki_v, dt=dt,
            offset=trim.throttle + gains.k_throttle_climb * hdot_ref, low=0.0, high=1.0,
            integral_limit=gains.speed_integral_limit)
    command = LongitudinalCommand(elevator, throttle, hdot_ref, theta_ref, climb_saturated, speed_saturated)
    return command, LongitudinalMemory(climb_integral, speed_integral)
