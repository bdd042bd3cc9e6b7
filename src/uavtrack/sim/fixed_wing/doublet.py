"""The roll-doublet scenario on the nonlinear 6-DOF aircraft (plant ``nonlinear``,
docs/theory/ultrastick-model.md).

:func:`fly_roll_doublet` trims the aircraft in level flight at 17 m/s, then flies the thesis' Fig. 2.3 scenario
(``phi_ref`` 0 until 5 s, +20 deg from 5 s, -20 deg from 32 s; 50 s at 25 Hz) with the lateral
controller under test on ``(p, r, phi)`` through the same loop as the linear truth plants
(saturation, 5-sample command delay; :class:`~uavtrack.sim.fixed_wing.lateral.LateralChannel`), while
our pitch / altitude and airspeed loops hold the trim altitude and speed. The result is a
:class:`~uavtrack.sim.linear.result.SimulationResult` shaped like :func:`uavtrack.sim.simulate`'s (``y`` =
``(p, r, phi)``, ``u`` the saturated ``(delta_a, delta_r)``), so that
:func:`uavtrack.analysis.metrics.roll_doublet_metrics` applies unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from ...design.controller import Controller
from ...errors import InvalidValueError
from ...models.ultrastick import SAMPLE_TIME, STATES
from ...status import RunStatus
from ..linear.result import SimulationResult
from ..linear.scenario import Scenario, roll_doublet
from .aircraft_protocol import FlightAircraft, airspeed_of
from .lateral import LateralChannel
from .loops import LongitudinalGains, LongitudinalMemory, longitudinal_step
from .trim import lateral_trim_of, trim_of

__all__ = ["DOUBLET_STATE_NAMES", "TRIM_AIRSPEED", "fly_roll_doublet"]

TRIM_AIRSPEED = 17.0
"""Airspeed of the trimmed level flight [m/s] (docs/theory/ultrastick-model.md: the 17 m/s operating point)."""
DOUBLET_ALTITUDE = 100.0
"""Altitude of the trimmed flight [m]."""
DOUBLET_STATE_NAMES = ("p", "r", "phi", "beta", "theta", "psi", "airspeed", "altitude")
"""Columns of the result's ``x``: rates [rad/s], angles [rad], airspeed [m/s], altitude [m]."""
DIVERGED_BANK = math.radians(80.0)
"""A run whose bank exceeds this is declared diverged."""


def fly_roll_doublet(aircraft: FlightAircraft, controller: Controller, scenario: Scenario | None = None, *,
                     gains: LongitudinalGains | None = None, altitude_m: float = DOUBLET_ALTITUDE,
                     airspeed_mps: float = TRIM_AIRSPEED) -> SimulationResult:
    """Fly the roll doublet with ``controller`` on the trimmed nonlinear aircraft (module docstring).

    Parameters
    ----------
    aircraft
        The 6-DOF aircraft; it is reset to trimmed level flight heading north.
    controller
        The lateral controller under test.
    scenario
        Reference sequence at 25 Hz (default :func:`uavtrack.sim.roll_doublet` with ``dt = 0.04``);
        disturbance columns are not applied (the nonlinear plant has its own).
    gains
        Longitudinal loop gains (default :class:`LongitudinalGains`).
    altitude_m, airspeed_mps
        Trim condition.

    Returns
    -------
    SimulationResult
        ``t, x`` (columns :data:`DOUBLET_STATE_NAMES`), ``y = (p, r, phi)``, ``u`` the saturated
        commands before the delay, ``saturated``, ``ref``, ``d`` (the scenario's, unapplied).
    """
    scenario = roll_doublet(dt=SAMPLE_TIME) if scenario is None else scenario
    dt = float(aircraft.dt)
    ratio = scenario.dt / dt
    decimation = int(round(ratio))
    if decimation < 1 or abs(ratio - decimation) > 1e-9:
        raise InvalidValueError(f"scenario.dt = {scenario.dt} must be a whole number of aircraft steps dt = {dt}")
    gains = LongitudinalGains() if gains is None else gains
    trim_point = aircraft.reset_trimmed(airspeed_mps=airspeed_mps, altitude_m=altitude_m, heading_rad=0.0)
    state = aircraft.state()
    trim = trim_of(trim_point, float(state.euler[1]))
    altitude_ref = -float(state.pos_ned[2])
    channel = LateralChannel(controller, trim=lateral_trim_of(trim_point))
    lateral = channel.initial_memory()
    longitudinal = LongitudinalMemory()
    T = scenario.steps
    ref = np.asarray(scenario.reference)
    ahead = np.vstack([ref[1:], ref[-1:]])
    xs = np.full((T, len(DOUBLET_STATE_NAMES)), np.nan)
    ys = np.full((T, 3), np.nan)
    us = np.full((T, 2), np.nan)
    sat = np.zeros((T, 2), dtype=bool)
    status, reason = RunStatus.OK, ""
    for k in range(T):
        p, q, r = (float(v) for v in state.omega_body)
        phi, theta, psi = (float(v) for v in state.euler)
        altitude = -float(state.pos_ned[2])
        airspeed = airspeed_of(state)
        xs[k] = (p, r, phi, float(getattr(state, "beta_rad", getattr(state, "beta", math.nan))), theta, psi,
                 airspeed, altitude)
        ys[k] = (p, r, phi)
        out, lateral = channel.step(lateral, p, r, phi, float(ref[k, 0]), float(ahead[k, 0]))
        us[k], sat[k] = out.command, out.saturated
        command, longitudinal = longitudinal_step(
            gains, trim, longitudinal, dt=scenario.dt, altitude=altitude, climb_rate=-float(state.vel_ned[2]),
            theta=theta, q=q, airspeed=airspeed, altitude_ref=altitude_ref, speed_ref=airspeed_mps,
            max_climb=2.5, max_sink=2.5)
        aircraft.command(float(out.applied[0]), command.elevator, float(out.applied[1]), command.throttle, 0.0)
        aircraft.step(decimation)
        state = aircraft.state()
        if not (np.all(np.isfinite(np.asarray(state.euler))) and abs(float(state.euler[0])) < DIVERGED_BANK):
            status = RunStatus.DIVERGED
            reason = f"bank left |phi| < {math.degrees(DIVERGED_BANK):.0f} deg at t = {(k + 1) * scenario.dt:.2f} s"
            break
    return SimulationResult(t=scenario.t, x=xs, y=ys, u=us, saturated=sat, ref=np.array(ref),
                            d=np.array(scenario.disturbance), status=status, reason=reason, output_names=STATES)
