"""Fly the plan once per wind setting and turn the flight into estimator-case logs (docs/theory/nonlinear-flight.md).

The thesis added noise and bias to recorded HIL data with one trajectory for all cases; so does this
module: :func:`fly_wind_setting` flies the plan once for NW and once for W (the autopilot is fed the true
attitude), and :func:`case_log` applies a case's sensor noise and bias to that flight's exact state.
With the estimate fed back, each case flies its own trajectory: :func:`fly_case` runs the case's sensors
and the attitude filter inside the flight loop (the case log of that flight then holds the readings the
filter had in flight).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ...design.controller import Controller
from ...errors import InvalidValueError
from ...estimation.attitude.runner import Backend
from ...estimation.logs.types import FlightLog, TimedChannel
from ...models.flight import JSBSimAircraft, Turbulence
from ...models.flight.sensors import FlightTruthRecord, SensorConfig
from ...models.flight.wind import steady_wind_ned
from ...sim.fixed_wing.flight import fly
from ...sim.fixed_wing.onboard import OnboardEstimator
from ...sim.fixed_wing.plan import FlightPlan
from ...sim.fixed_wing.record import FlightRecord
from ...sim.logs.flight_log import sensor_log
from ..config import CONFIGS
from .cases import EstimatorCase, parse_case

__all__ = ["IDENTIFICATION_CHANNELS", "FlightSetup", "case_log", "controller_of", "fly_case", "fly_wind_setting",
           "truth_record"]


@dataclass(frozen=True)
class FlightSetup:
    """What a flight depends on besides the case: plan, roll controller, seed, wind and sensors."""

    plan: FlightPlan
    controller: str = "lq-tracker"
    seed: int = 0
    wind_speed_mps: float = 6.0
    wind_from_deg: float = 277.0
    turbulence: Turbulence | None = None
    sensors: SensorConfig = field(default_factory=SensorConfig)

    def wind_ned(self, windy: bool) -> np.ndarray:
        """The steady wind of the W (``windy``) or NW setting, NED toward [m/s]."""
        return steady_wind_ned(self.wind_speed_mps if windy else 0.0, self.wind_from_deg)


def controller_of(name: str) -> Controller:
    """The tuned lateral controller with id ``name`` (the controller ids of ``uavtrack compare``)."""
    if name not in CONFIGS:
        raise InvalidValueError(f"controller must be one of {', '.join(CONFIGS)}; got {name!r}")
    return CONFIGS[name]().controller()


def fly_wind_setting(setup: FlightSetup, windy: bool, *, progress: Callable[[float, float], None] | None = None
                     ) -> FlightRecord:
    """Fly ``setup.plan`` in the NW or W setting (the truth feeds the autopilot, whatever the plan's feedback)."""
    aircraft = JSBSimAircraft(seed=setup.seed, wind_ned=setup.wind_ned(windy),
                              turbulence=setup.turbulence if windy else None)
    return fly(aircraft, replace(setup.plan, feedback="truth"), controller_of(setup.controller), progress=progress)


def fly_case(setup: FlightSetup, case: EstimatorCase | str, *, backend: Backend = "auto",
             progress: Callable[[float, float], None] | None = None) -> FlightRecord:
    """Fly ``setup.plan`` on the estimate: the case's sensors and the attitude filter in the loop.

    The sensors sample the case's noise and bias (its wind setting sets the flight's wind) with the seed of
    ``setup`` and repetition 0, the streams of :func:`case_log` for the same seed; the roll channel gets
    φ and the bias-corrected p, r from the filter (:mod:`uavtrack.sim.fixed_wing.onboard`).
    """
    parsed = parse_case(case)
    aircraft = JSBSimAircraft(seed=setup.seed, wind_ned=setup.wind_ned(parsed.wind),
                              turbulence=setup.turbulence if parsed.wind else None)
    onboard = OnboardEstimator(aircraft.dt, sensors=setup.sensors, noise=parsed.noise, bias=parsed.bias,
                               wind=parsed.wind, seed=setup.seed, backend=backend)
    return fly(aircraft, replace(setup.plan, feedback="estimate"), controller_of(setup.controller),
               progress=progress, onboard=onboard)


def truth_record(record: FlightRecord, origin: tuple[float, float, float] = (44.7260, -93.0750, 0.0), *,
                 sideslip: bool = False) -> FlightTruthRecord:
    """The exact state the sensor models need, from a flight record (200 Hz); with ``sideslip``, the true
    sideslip ``record.beta`` for the vane too."""
    return FlightTruthRecord(
        t=record.t, pos_ned=record.pos_ned, vel_ned=record.vel_ned, q_wxyz=record.q_wxyz,
        omega_body=record.omega_body, specific_force_body=record.specific_force_body, airspeed=record.airspeed,
        wind_ned=record.wind_ned, on_ground=record.on_ground, origin_lat_deg=origin[0], origin_lon_deg=origin[1],
        origin_alt_m=origin[2], beta=record.beta if sideslip else None)


IDENTIFICATION_CHANNELS = ("identification_aileron_rad", "identification_rudder_rad")
"""The log's extras of a plan with an identification manoeuvre: the injected ``delta_a``, ``delta_r`` [rad]."""

_IDENTIFICATION_NOTE = (
    "Identification manoeuvre: extras command_aileron and command_rudder are the surface commands sent to the "
    "actuators in rad, package signs (delta_a > 0 rolls right; delta_r > 0 is trailing edge left, yawing the nose "
    "left: Ndr < 0), the injected inputs included; identification_aileron_rad and identification_rudder_rad are "
    "the injected open-loop parts (the rest is the autopilot's own command); events identification_start_<n> / "
    "identification_end_<n> bound the manoeuvre of each identification leg.")
_VANE_NOTE = "air.aos is the sideslip vane's reading in rad (true sideslip asin(v_air / V_a) + bias + noise)."


def _command_channels(record: FlightRecord) -> dict[str, TimedChannel]:
    names = ("aileron", "elevator", "rudder", "throttle", "brake")
    channels = {f"command_{name}": TimedChannel(record.t, record.command(name)) for name in names}
    if record.plan.identifies and record.identification_input is not None:
        for j, name in enumerate(IDENTIFICATION_CHANNELS):
            channels[name] = TimedChannel(record.t, record.identification_input[:, j])
    return channels


def case_log(record: FlightRecord, case: EstimatorCase | str, *, seed: int, repetition: int = 0,
             sensors: SensorConfig | None = None, **sensor_changes: Any) -> FlightLog:
    """The log of one estimator case on a flight: its sensors with the case's noise and bias (thesis Section 4.5).

    ``sensor_changes`` override fields of ``sensors`` (for example ``pitot_scale=1.05`` or
    ``gyro_bias_step_s`` for B-late).
    """
    parsed = parse_case(case)
    config = replace(sensors or SensorConfig(), **sensor_changes)
    events = {**record.summary.events, **record.identification_events()}
    notes = f"plan flown with the {record.controller} roll channel"
    if record.plan.identifies:
        notes = f"{notes}. {_IDENTIFICATION_NOTE}"
    if config.vane:
        notes = f"{notes} {_VANE_NOTE}"
    return sensor_log(truth_record(record, sideslip=config.vane), **parsed.flags(), label=parsed.label, seed=seed,
                      repetition=repetition, config=config, throttle=record.command("throttle"),
                      commands=_command_channels(record), events=events, notes=notes)

