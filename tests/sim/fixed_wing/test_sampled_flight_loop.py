"""The fast path of the closed loop (issue 13, "Claims that must hold"): the same record, bit for bit.

:func:`~uavtrack.sim.fixed_wing.flight.fly` records the JSBSim wrapper's raw read-out at 200 Hz and
converts it once after the flight (:class:`~uavtrack.sim.fixed_wing.aircraft_protocol.SampledAircraft`);
any other aircraft goes through the loop that builds the full state at every step. Both must give
the same record; so must the wrapper's conversions of a row and of many rows, and the helpers that
replace numpy calls at the control rate (``_clip``, ``_evolve``, the actuators' in-place update).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import fields, replace
from typing import Any

import numpy as np
import pytest
from scipy.linalg import expm

from uavtrack.design.controller import Controller
from uavtrack.errors import InvalidValueError
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.flight import SURFACE_LIMITS_RAD, JSBSimAircraft, SurfaceActuators, Turbulence
from uavtrack.models.flight.wind import steady_wind_ned
from uavtrack.sim.fixed_wing import FlightRecord, default_plan, fly
from uavtrack.sim.fixed_wing._scalar import clip as _clip
from uavtrack.sim.fixed_wing.aircraft_protocol import SampledAircraft
from uavtrack.sim.fixed_wing.autopilot import AutopilotMemory, _evolve
from uavtrack.sim.fixed_wing.loops import LongitudinalMemory


class _StatesOnly:
    """The wrapper behind the plain protocol only (no ``sample``): ``fly`` takes its per-step state loop."""

    def __init__(self, aircraft: JSBSimAircraft) -> None:
        self._aircraft = aircraft
        self.dt = aircraft.dt

    def reset_on_runway(self, heading_rad: float = 0.0) -> None:
        self._aircraft.reset_on_runway(heading_rad)

    def reset_trimmed(self, airspeed_mps: float = 17.0, altitude_m: float = 100.0, heading_rad: float = 0.0) -> Any:
        return self._aircraft.reset_trimmed(airspeed_mps, altitude_m, heading_rad)

    def command(self, aileron_rad: float, elevator_rad: float, rudder_rad: float, throttle: float,
                brake: float = 0.0) -> None:
        self._aircraft.command(aileron_rad, elevator_rad, rudder_rad, throttle, brake)

    def step(self, n: int = 1) -> None:
        self._aircraft.step(n)

    def state(self) -> Any:
        return self._aircraft.state()

    def get_property(self, name: str) -> float:
        return self._aircraft.get_property(name)

    @property
    def wind_ned(self) -> np.ndarray:
        return self._aircraft.wind_ned


@pytest.fixture(scope="module")
def controller() -> Controller:
    return CONFIGS["lq-tracker"]().controller()


def _aircraft() -> JSBSimAircraft:
    return JSBSimAircraft(seed=4, wind_ned=steady_wind_ned(6.0, 277.0), turbulence=Turbulence(severity=3))


def _same(a: Any, b: Any) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind == "f":
        return bool(np.array_equal(a.view(np.int64), b.view(np.int64)))  # bit for bit, NaN and -0.0 included
    return bool(np.array_equal(a, b))


def _assert_same_record(fast: FlightRecord, slow: FlightRecord) -> None:
    for field in fields(FlightRecord):
        value = getattr(fast, field.name)
        if isinstance(value, np.ndarray):
            assert _same(value, getattr(slow, field.name)), field.name
            assert not value.flags.writeable, field.name
    assert dict(fast.extra) == {} == dict(slow.extra)
    skip = {"realtime_factor"}
    for field in fields(fast.summary):
        if field.name not in skip:
            a, b = getattr(fast.summary, field.name), getattr(slow.summary, field.name)
            assert a == b or (a != a and b != b), field.name  # NaN: no touchdown
    assert fast.waypoints_reached == slow.waypoints_reached


def test_wrapper_takes_the_sampled_loop_and_the_plain_protocol_does_not() -> None:
    aircraft = JSBSimAircraft()
    assert isinstance(aircraft, SampledAircraft)
    assert not isinstance(_StatesOnly(aircraft), SampledAircraft)


def test_sampled_loop_records_what_the_state_loop_records(controller: Controller) -> None:
    """Stand, take-off and climb in wind and turbulence (timed out at 40 s): every array the same."""
    plan = replace(default_plan(), max_duration_s=40.0)
    fast = fly(_aircraft(), plan, controller)
    slow = fly(_StatesOnly(_aircraft()), plan, controller)
    assert fast.summary.status == "timeout" and fast.summary.lifted_off
    assert fast.t.size == slow.t.size == 8001
    _assert_same_record(fast, slow)
    assert np.ptp(fast.wind_ned[:, 0]) > 0.0  # the total wind (turbulence) is recorded, not the steady one


def test_sampled_loop_calls_the_estimate_hook_with_full_states(controller: Controller) -> None:
    plan = replace(default_plan(), max_duration_s=20.0, feedback="estimate")
    seen: list[tuple[float, float]] = []

    def hook(state: Any) -> float:
        seen.append((float(state.t), float(state.q_wxyz[0])))
        return float(state.euler[0])

    fast = fly(_aircraft(), plan, controller, phi_feedback=hook)
    calls = len(seen)
    slow = fly(_StatesOnly(_aircraft()), plan, controller, phi_feedback=hook)
    assert seen[:calls] == seen[calls:] and calls == (fast.t.size + 7) // 8
    _assert_same_record(fast, slow)


def test_both_loops_fly_the_same_on_the_onboard_filter(controller: Controller) -> None:
    """feedback = "estimate" with the on-board filter: the same record and the same filter track on both loops."""
    from uavtrack.sim.fixed_wing.onboard import OnboardEstimator

    plan = replace(default_plan(), max_duration_s=30.0, feedback="estimate")
    records = [fly(aircraft, plan, controller,
                   onboard=OnboardEstimator(aircraft.dt, noise=True, bias=True, wind=True, seed=5, backend="numpy"))
               for aircraft in (_aircraft(), _StatesOnly(_aircraft()))]
    fast, slow = records
    _assert_same_record(fast, slow)
    assert fast.onboard is not None and slow.onboard is not None
    for name in ("t", "euler", "bias", "valid", "mode", "flags"):
        np.testing.assert_array_equal(getattr(fast.onboard, name), getattr(slow.onboard, name), err_msg=name)
    np.testing.assert_array_equal(fast.estimate_held, slow.estimate_held)
    assert fast.onboard.valid[-1] and fast.summary.lifted_off  # the roll channel flew on the filter


def test_stack_samples_is_state_of_row_by_row() -> None:
    """The conversion of many rows at once equals that of each row (and ``state()`` is ``state_of(sample())``)."""
    aircraft = _aircraft()
    aircraft.reset_on_runway(0.3)
    rows, states = [], []
    for k in range(600):  # rolling, then turning hard on the ground: all fields move
        aircraft.command(0.2 * math.sin(k / 50.0), -0.1, 0.15 * math.cos(k / 30.0), 1.0 if k < 400 else 0.0,
                         0.0 if k < 400 else 1.0)
        aircraft.step()
        rows.append(aircraft.sample())
        states.append(aircraft.state())
    stacked = aircraft.stack_samples(rows)
    assert set(stacked) == {f.name for f in fields(states[0])} | {"wind_ned"}
    for field in fields(states[0]):
        one_by_one = [getattr(state, field.name) for state in states]
        assert _same(stacked[field.name], np.asarray(one_by_one)), field.name
        assert _same(np.asarray([getattr(aircraft.state_of(row), field.name) for row in rows]),
                     np.asarray(one_by_one)), field.name
    wind = [[aircraft.get_property(f"atmosphere/total-wind-{axis}-fps") for axis in ("north", "east", "down")]]
    assert _same(stacked["wind_ned"][-1:], np.asarray(wind) * 0.3048)
    assert aircraft.sample_time(rows[-1]) == states[-1].t
    assert aircraft.sample_airframe_contact(rows[-1]) is states[-1].airframe_contact


def test_quaternion_of_a_state_is_the_array_function_bit_for_bit(monkeypatch) -> None:
    """Both ways of the scalar quaternion (NumPy's cosines, and math's where the machine's NumPy uses the C
    library) give the array function's numbers."""
    from uavtrack.conventions import euler_to_quaternion
    from uavtrack.models.flight import jsbsim_aircraft

    rng = np.random.default_rng(7)
    angles = rng.uniform(-math.pi, math.pi, size=(2000, 3)) * np.array([1.0, 0.5, 1.0])
    whole = euler_to_quaternion(angles[:, 0].copy(), angles[:, 1].copy(), angles[:, 2].copy())
    scalars = np.array([euler_to_quaternion(*row) for row in angles.tolist()])
    for libm in sorted({False, jsbsim_aircraft._numpy_trig_is_libm()}):
        monkeypatch.setattr(jsbsim_aircraft, "_LIBM_TRIG", libm)
        one_by_one = np.array([jsbsim_aircraft._quaternion(*row) for row in angles.tolist()])
        assert _same(one_by_one, scalars), libm
        assert _same(one_by_one, whole), libm


def test_actuator_update_in_place_is_the_plain_expression() -> None:
    actuators = SurfaceActuators(dt=0.005, limits=SURFACE_LIMITS_RAD)
    wn, zeta = actuators.natural_frequency, actuators.damping
    augmented = np.zeros((3, 3))
    augmented[:2, :2] = [[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]]
    augmented[1, 2] = wn * wn
    discrete = expm(augmented * 0.005)
    Ad_T, Bd = discrete[:2, :2].T.copy(), discrete[:2, 2].copy()
    limits = np.asarray(SURFACE_LIMITS_RAD)
    rng = np.random.default_rng(3)
    state = np.zeros((3, 2))
    stopped = False
    for k in range(4000):
        if k % 8 == 0:
            command = rng.normal(scale=0.4, size=3)
            actuators.set_command(command)
            held = np.clip(command, -limits, limits)
            assert _same(actuators.command, held)
        assert _same(actuators.positions, np.clip(state[:, 0], -limits, limits))
        stopped = stopped or bool(np.any(np.abs(actuators.positions) == limits))
        state = state @ Ad_T + held[:, None] * Bd
        actuators.advance()
    assert stopped  # the mechanical stops were reached on the way


def test_command_fast_path_and_validated_path_agree() -> None:
    """Python floats skip the general conversions; numpy scalars and ints take them: same flight."""
    first, second = JSBSimAircraft(), JSBSimAircraft()
    for k in range(40):
        value = 0.3 * math.sin(k)
        first.command(value, -value, 0.5 * value, 0.75, 0.0)
        second.command(np.float64(value), np.float64(-value), np.float64(0.5 * value), np.float32(0.75), 0)
        first.step(5)
        second.step(5)
    assert _same(first.sample(), second.sample())
    with pytest.raises(InvalidValueError, match="throttle"):
        first.command(0.0, 0.0, 0.0, 1.5)
    with pytest.raises(InvalidValueError, match="brake"):
        first.command(0.0, 0.0, 0.0, 0.5, -0.1)
    with pytest.raises(InvalidValueError, match="rudder_rad"):
        first.command(0.0, 0.0, math.nan, 0.5)
    with pytest.raises(InvalidValueError, match="n must be a whole number"):
        first.step(True)


def test_clip_is_numpy_clip_bit_for_bit() -> None:
    values = [-0.0, 0.0, 1.0, -1.0, 0.5, -0.5, 2.0, 1e-300, -1e-300, math.inf, -math.inf, math.nan]
    for value, low, high in itertools.product(values, repeat=3):
        with np.errstate(invalid="ignore"):
            expected = float(np.clip(value, low, high))
        got = _clip(value, low, high)
        assert type(got) is float
        assert (math.isnan(expected) and math.isnan(got)) or (
            got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)), (value, low, high)


def test_evolve_is_replace_and_refuses_unknown_fields() -> None:
    memory = AutopilotMemory(phase=1, phase_since=0.5, waypoint=0, passed=(False,), leg_start=(0.0, 0.0),
                             leg_since=0.5, ground_altitude=0.1, lateral=None, longitudinal=LongitudinalMemory(),
                             phi_ref=0.0, applied=(0.0, 0.0), airborne_since=math.nan, lifted_off=False,
                             touchdown_time=math.nan, stop_time=math.nan)
    evolved = _evolve(memory, phase=2, phi_ref=0.25)
    expected = replace(memory, phase=2, phi_ref=0.25)
    assert type(evolved) is AutopilotMemory and evolved.phase == 2 and evolved.phi_ref == 0.25
    for field in fields(memory):
        a, b = getattr(evolved, field.name), getattr(expected, field.name)
        assert a is b or a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), field.name
    assert memory.phase == 1  # the original is untouched
    with pytest.raises(TypeError, match="no field"):
        _evolve(memory, phse=3)
    with pytest.raises(AttributeError):
        evolved.phase = 4  # type: ignore[misc]
