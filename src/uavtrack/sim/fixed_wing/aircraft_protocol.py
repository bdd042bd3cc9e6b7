"""What the closed loop needs from a 6-DOF aircraft (the JSBSim wrapper of ``models/flight``).

The loop in :mod:`~uavtrack.sim.fixed_wing.flight` and :mod:`~uavtrack.sim.fixed_wing.doublet` is written
against these protocols, so that ``sim`` does not import JSBSim at import time and tests can run
the loop logic on a stand-in aircraft.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

from ..._types import FloatArray

__all__ = ["FlightAircraft", "FlightState", "SampledAircraft", "airspeed_of"]


@runtime_checkable
class FlightState(Protocol):
    """One sample of the aircraft's exact state (docs/theory/nonlinear-flight.md, output: the truth)."""

    t: float
    pos_ned: FloatArray
    vel_ned: FloatArray
    q_wxyz: FloatArray
    euler: FloatArray
    omega_body: FloatArray
    specific_force_body: FloatArray
    airspeed_mps: float
    alpha_rad: float
    beta_rad: float
    wheels_on_ground: Any
    airframe_contact: bool
    surfaces_rad: FloatArray
    throttle: float


class FlightAircraft(Protocol):
    """The wrapper calls the loop makes (package signs: ``delta_a > 0`` rolls right, ``delta_r > 0`` yaws left)."""

    dt: float

    def reset_on_runway(self, heading_rad: float = 0.0) -> Any:
        """Place the aircraft at rest on the runway origin with ``heading_rad``."""
        ...

    def reset_trimmed(self, airspeed_mps: float = 17.0, altitude_m: float = 100.0, heading_rad: float = 0.0) -> Any:
        """Start in trimmed level flight; returns the trim point (``alpha``, ``elevator``, ``throttle``)."""
        ...

    def command(self, aileron_rad: float, elevator_rad: float, rudder_rad: float, throttle: float,
                brake: float = 0.0) -> None:
        """Set the held commands."""
        ...

    def step(self, n: int = 1) -> Any:
        """Advance ``n`` integration steps."""
        ...

    def state(self) -> Any:
        """The current :class:`FlightState`."""
        ...


@runtime_checkable
class SampledAircraft(Protocol):
    """An aircraft whose state can be read as a flat row and converted later (the JSBSim wrapper).

    The loop then records the raw rows at the integration rate and converts them once after the
    flight; it builds a full state only at the control samples. The records are those of the loop
    on :meth:`FlightAircraft.state` (the conversions are element-wise, the same as the state's).
    """

    def sample(self) -> Sequence[float]:
        """The raw read-out of the state now, one flat row."""
        ...

    def step_sample(self) -> Sequence[float]:
        """One integration step (as ``step()``), then the :meth:`sample` of the new state."""
        ...

    def sample_time(self, sample: Sequence[float]) -> float:
        """The state's ``t`` of a row [s]."""
        ...

    def sample_airframe_contact(self, sample: Sequence[float]) -> bool:
        """The state's ``airframe_contact`` of a row."""
        ...

    def state_of(self, sample: Sequence[float]) -> Any:
        """The :class:`FlightState` of a row."""
        ...

    def sample_navigation(self, sample: Sequence[float]) -> tuple[Any, ...]:
        """``(t, pos_ned, vel_ned, euler, omega_body, airspeed, wheels_on_ground)`` of a row, as its state has them."""
        ...

    def stack_samples(self, samples: Sequence[Sequence[float]]) -> Mapping[str, FloatArray]:
        """Every state field of the rows stacked along a first axis (``t`` included), and ``wind_ned`` ``(T, 3)``."""
        ...


def airspeed_of(state: Any) -> float:
    """True airspeed [m/s] of a wrapper state (``airspeed_mps``, or ``airspeed`` for a stand-in)."""
    return float(state.airspeed_mps if hasattr(state, "airspeed_mps") else state.airspeed)
