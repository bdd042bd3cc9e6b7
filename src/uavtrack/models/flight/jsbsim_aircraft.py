"""JSBSim 6-DOF flight of the Ultrastick 25e (docs/theory/nonlinear-flight.md, aircraft definition).

:class:`JSBSimAircraft` wraps ``jsbsim.FGFDMExec`` loaded with the packaged definition
(:mod:`uavtrack.models.flight.definition`). Everything it takes and returns is SI, radians, NED / FRD
and in the package's surface signs (docs/conventions.md; docs/theory/ultrastick-model.md, signs; thesis eq. 1.3):

- ``delta_a > 0`` gives a positive roll rate, ``delta_e > 0`` is trailing edge down (nose-down
  moment, ``Cmde < 0``), ``delta_r > 0`` is trailing edge left (negative yaw moment); throttle and
  brake are normalized to ``[0, 1]``.
- The surface actuators (2nd order, 4 Hz, damping 0.7, limits ±25° / ±25° / ±10°,
  docs/theory/ultrastick-model.md) run here in Python at the JSBSim step
  (:mod:`uavtrack.models.flight.actuators`); the XML maps their actual positions to the aerodynamic
  surfaces and steers the tail wheel with the rudder.
- Wind is the NED vector the air moves toward [m/s] (docs/theory/nonlinear-flight.md, sensors and
  environment); JSBSim gets it in ft/s.

The state is read through cached property nodes, one call per property (JSBSim has no call that
reads several): :meth:`JSBSimAircraft.sample` returns the raw row, :meth:`JSBSimAircraft.state_of`
converts one row and :meth:`JSBSimAircraft.stack_samples` many (the closed loop records rows at 200 Hz
and converts them after the flight); :meth:`JSBSimAircraft.state` is ``state_of(sample())``.

``jsbsim`` is the optional ``[sim]`` extra: it is imported when an aircraft is built, so that
``import uavtrack.models.flight`` works without it.
"""

from __future__ import annotations

import math
import operator
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np

from ..._types import FloatArray
from ..._validation import as_vector, finite_number, whole_number
from ...conventions import euler_to_quaternion, rotation_body_to_ned
from ...errors import InvalidValueError, TrimError, UavtrackError
from .actuators import SurfaceActuators
from .definition import AIRCRAFT_NAME, SURFACE_LIMITS_RAD, aircraft_paths

__all__ = ["AircraftState", "JSBSimAircraft", "SensorTruth", "TrimPoint", "Turbulence"]

FT = 0.3048
"""One foot in metres."""
_WGS84_A = 6378137.0
_WGS84_E2 = 6.69437999014e-3
_SURFACE_PROPERTIES = ("fcs/aileron-cmd-norm", "fcs/elevator-cmd-norm", "fcs/rudder-cmd-norm")
_ACTUAL_PROPERTIES = ("fcs/da-rad", "fcs/de-rad", "fcs/dr-rad")
_WHEELS = 3
_STRUCTURE_CONTACTS = 5
_SAMPLE_PROPERTIES = (
    "simulation/sim-time-sec", "position/lat-geod-rad", "position/long-gc-rad", "position/h-sl-meters",
    "velocities/v-north-fps", "velocities/v-east-fps", "velocities/v-down-fps",
    "attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
    "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
    "accelerations/a-pilot-x-ft_sec2", "accelerations/a-pilot-y-ft_sec2", "accelerations/a-pilot-z-ft_sec2",
    "velocities/vt-fps", "aero/alpha-rad", "aero/beta-rad", "fcs/throttle-cmd-norm",
    *_ACTUAL_PROPERTIES,
    *(f"gear/unit[{i}]/WOW" for i in range(_WHEELS)),
    *(f"contact/unit[{i}]/WOW" for i in range(_WHEELS, _WHEELS + _STRUCTURE_CONTACTS)),
    "atmosphere/total-wind-north-fps", "atmosphere/total-wind-east-fps", "atmosphere/total-wind-down-fps",
)
"""The JSBSim properties of one :meth:`JSBSimAircraft.sample`, in its order (JSBSim's units)."""
(_T, _LAT, _LON, _H, _VN, _VE, _VD, _PHI, _THETA, _PSI, _P, _Q, _R, _AX, _AY, _AZ, _VT, _ALPHA, _BETA,
 _THROTTLE) = range(20)
_SURFACES = slice(20, 20 + len(_ACTUAL_PROPERTIES))
_WOW = slice(_SURFACES.stop, _SURFACES.stop + _WHEELS)
_CONTACT_START = _WOW.stop
_CONTACT = slice(_CONTACT_START, _CONTACT_START + _STRUCTURE_CONTACTS)
_WIND = slice(_CONTACT.stop, _CONTACT.stop + 3)
assert _WIND.stop == len(_SAMPLE_PROPERTIES) and _SAMPLE_PROPERTIES[_THROTTLE] == "fcs/throttle-cmd-norm"
_TURBULENCE_TYPES = {"milspec": 3, "tustin": 4}
_STANDING_PITCH_GUESS_DEG = 9.4
"""Geometric nose-up attitude of the gear layout (mains and tail wheel on the ground), for the IC only."""
_STANDING_CG_HEIGHT_FT = 0.55
_SETTLE_S = 1.0
_MAX_SEED = 2**31 - 1


def _import_jsbsim() -> Any:
    try:
        import jsbsim
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "the nonlinear flight simulation needs the JSBSim package: install uavtrack[sim] "
            "(pip install 'uavtrack[sim]')"
        ) from exc
    return jsbsim


def _finite_in_range(name: str, value: object, low: float, high: float, unit: str = "") -> float:
    expected = f"{name} must be a finite number in [{low}, {high}]{unit}; got {value!r}"
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(expected) from exc
    if not math.isfinite(number) or not low <= number <= high:
        raise InvalidValueError(expected)
    return number


def _quaternion(phi: float, theta: float, psi: float) -> FloatArray:
    """:func:`~uavtrack.conventions.euler_to_quaternion` of one attitude: the same operations on scalars.

    NumPy's cosine and sine of the half angles (not :mod:`math`'s, which may round differently),
    then the products in the same order, so the quaternion is bitwise that of the array function.
    """
    return np.array(_quaternion_floats(phi, theta, psi))


def _numpy_trig_is_libm() -> bool:
    """Whether NumPy's float64 cosine and sine give :mod:`math`'s numbers on this machine.

    NumPy computes them with the C library, as :mod:`math` does, except on AVX-512 processors, where its
    loops are SVML's, which round differently in the last bit. Checked both ways: the loops NumPy dispatches
    to (``numpy.lib.introspect``) are below AVX-512, and a probe of 4,096 angles over [-pi, pi] agrees to the bit.
    """
    try:
        from numpy.lib.introspect import opt_func_info

        loops = opt_func_info(func_name="^(cos|sin)$", signature="float64")
        current = [target["current"] for name in ("cos", "sin") for target in loops[name].values()]
    except (ImportError, KeyError, TypeError):
        return False
    if any("AVX512" in target or "X86_V4" in target for target in current):
        return False
    probe = np.linspace(-math.pi, math.pi, 4096)
    return (np.cos(probe).tolist() == [math.cos(v) for v in probe.tolist()]
            and np.sin(probe).tolist() == [math.sin(v) for v in probe.tolist()])


_LIBM_TRIG = _numpy_trig_is_libm()
""":func:`_quaternion_floats` uses :mod:`math` (cheaper for three angles) when it gives NumPy's numbers."""


def _quaternion_floats(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """:func:`_quaternion` as four floats (the half angles halved as floats: the same numbers as the array's ``/ 2``;
    their cosines and sines NumPy's, by :mod:`math` where that gives the same bits)."""
    h_phi, h_theta, h_psi = phi / 2, theta / 2, psi / 2
    if _LIBM_TRIG:
        cr, cp, cy = math.cos(h_phi), math.cos(h_theta), math.cos(h_psi)
        sr, sp, sy = math.sin(h_phi), math.sin(h_theta), math.sin(h_psi)
    else:
        halves = np.array((h_phi, h_theta, h_psi))
        cr, cp, cy = np.cos(halves).tolist()
        sr, sp, sy = np.sin(halves).tolist()
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


@contextmanager
def _quiet_console() -> Iterator[None]:
    """Silence the C++ console (file descriptors 1 and 2) of JSBSim messages printed at any debug level."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for handle in (*saved, devnull):
            os.close(handle)


@dataclass(frozen=True)
class Turbulence:
    """JSBSim turbulence settings (docs/theory/nonlinear-flight.md, wind and turbulence).

    Parameters
    ----------
    kind : {"milspec", "tustin"}
        MIL-F-8785C / MIL-HDBK-1797 Dryden (``milspec``) or its Tustin form (``tustin``).
    severity : int
        JSBSim's probability-of-exceedance index 1..7 (3 moderate, 5 severe, 7 extreme).
    windspeed_at_20ft_mps : float
        Mean wind at 20 ft [m/s], which sets the low-altitude intensity.
    """

    kind: Literal["milspec", "tustin"] = "milspec"
    severity: int = 3
    windspeed_at_20ft_mps: float = 5.0

    def __post_init__(self) -> None:
        if self.kind not in _TURBULENCE_TYPES:
            raise InvalidValueError(f"turbulence kind must be one of {tuple(_TURBULENCE_TYPES)}; got {self.kind!r}")
        object.__setattr__(self, "severity", whole_number("turbulence severity", self.severity, minimum=1))
        if self.severity > 7:
            raise InvalidValueError(f"turbulence severity must be a whole number in [1, 7]; got {self.severity}")
        speed = _finite_in_range("turbulence windspeed_at_20ft_mps", self.windspeed_at_20ft_mps, 0.0, 50.0, " m/s")
        object.__setattr__(self, "windspeed_at_20ft_mps", speed)


Vector3 = tuple[float, float, float]
class SensorTruth(NamedTuple):
    """The true state the sensor models read at one step (the fields of :class:`AircraftState` they use)."""

    t: float
    pos_ned: Vector3
    vel_ned: Vector3
    q_wxyz: tuple[float, float, float, float]
    omega_body: Vector3
    specific_force_body: Vector3
    airspeed_mps: float


Navigation = tuple[float, Vector3, Vector3, Vector3, Vector3, float, tuple[bool, bool, bool]]
"""``(t, pos_ned, vel_ned, euler, omega_body, airspeed_mps, wheels_on_ground)`` of a state (:class:`AircraftState`),
the vectors as tuples of floats."""


@dataclass(frozen=True)
class TrimPoint:
    """A trimmed level flight found by JSBSim's full trim (all six accelerations zero).

    Angles in rad, airspeed TAS [m/s], altitude above the runway [m], surfaces in package signs.
    """

    airspeed_mps: float
    altitude_m: float
    alpha_rad: float
    beta_rad: float
    theta_rad: float
    phi_rad: float
    aileron_rad: float
    elevator_rad: float
    rudder_rad: float
    throttle: float


@dataclass(frozen=True)
class AircraftState:
    """One sample of the aircraft's true state (SI, rad, NED / FRD; package surface signs).

    Attributes
    ----------
    t : float
        Time since the last reset [s].
    pos_ned : ndarray (3,)
        CG position from the runway origin (north, east, down) [m]; down is minus the height above
        the runway altitude.
    vel_ned : ndarray (3,)
        Ground velocity [m/s].
    q_wxyz : ndarray (4,)
        Attitude quaternion body FRD to NED (Hamilton, scalar first).
    euler : ndarray (3,)
        Roll, pitch, yaw [rad] (ZYX).
    omega_body : ndarray (3,)
        Body rates p, q, r [rad/s] (relative to the earth).
    specific_force_body : ndarray (3,)
        Specific force at the IMU point [m/s^2] (JSBSim's pilot-point acceleration): standing level it
        reads about ``(g sin theta, 0, -g cos theta)``.
    airspeed_mps, alpha_rad, beta_rad : float
        True airspeed [m/s], angle of attack and sideslip [rad].
    wheels_on_ground : tuple of bool
        Left main, right main, tail wheel in contact.
    airframe_contact : bool
        Any non-wheel contact point (nose, wing tips, fin, belly) touching the ground.
    surfaces_rad : ndarray (3,)
        Actual ``(delta_a, delta_e, delta_r)`` after the actuators [rad].
    throttle : float
        Throttle position in ``[0, 1]``.
    """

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
    wheels_on_ground: tuple[bool, bool, bool]
    airframe_contact: bool
    surfaces_rad: FloatArray
    throttle: float

    @property
    def on_ground(self) -> bool:
        """Any wheel in contact with the ground."""
        return any(self.wheels_on_ground)


class JSBSimAircraft:
    """The Ultrastick 25e in JSBSim (docs/theory/nonlinear-flight.md, aircraft definition).

    Parameters
    ----------
    dt : float
        Integration step [s], in ``(0, 0.01]`` (default 1/200 s, so that 50 Hz IMU, 25 Hz control and
        4 Hz GPS fall on whole steps).
    seed : int
        Seed of JSBSim's ``simulation/randomseed`` and ``atmosphere/randomseed`` (turbulence).
    wind_ned : array_like (3,)
        Steady wind, the NED vector the air moves toward [m/s].
    turbulence : Turbulence or None
        JSBSim turbulence; ``None`` (default) for none.
    origin_lat_deg, origin_lon_deg : float
        Geodetic runway origin (the NED origin of :attr:`AircraftState.pos_ned`).
    runway_altitude_m : float
        Runway altitude above sea level [m].

    Notes
    -----
    The aircraft starts standing on the runway (:meth:`reset_on_runway` with heading 0). Commands
    set by :meth:`command` are held until the next call.
    """

    def __init__(
        self,
        *,
        dt: float = 1.0 / 200.0,
        seed: int = 0,
        wind_ned: Any = (0.0, 0.0, 0.0),
        turbulence: Turbulence | None = None,
        origin_lat_deg: float = 44.7260,
        origin_lon_deg: float = -93.0750,
        runway_altitude_m: float = 0.0,
    ) -> None:
        try:
            self.dt = _finite_in_range("dt", dt, 0.0, 0.01, " s")
        except InvalidValueError:
            self.dt = 0.0
        if self.dt <= 0.0:
            raise InvalidValueError(f"dt must be a finite number in (0, 0.01] s; got {dt!r}") from None
        self.seed = whole_number("seed", seed)
        if self.seed > _MAX_SEED:
            raise InvalidValueError(f"seed must be a whole number in [0, {_MAX_SEED}]; got {seed!r}")
        if turbulence is not None and not isinstance(turbulence, Turbulence):
            raise InvalidValueError(f"turbulence must be a Turbulence or None; got {turbulence!r}")
        self.turbulence = turbulence
        self.origin_lat_deg = _finite_in_range("origin_lat_deg", origin_lat_deg, -89.0, 89.0, " deg")
        self.origin_lon_deg = _finite_in_range("origin_lon_deg", origin_lon_deg, -180.0, 180.0, " deg")
        self.runway_altitude_m = _finite_in_range("runway_altitude_m", runway_altitude_m, -400.0, 8000.0, " m")
        self._wind = self._check_wind(wind_ned)

        self._jsbsim = _import_jsbsim()
        self._jsbsim.FGJSBBase().debug_lvl = 0
        self._actuators = SurfaceActuators(dt=self.dt, limits=SURFACE_LIMITS_RAD)
        self._surface_limits = np.asarray(SURFACE_LIMITS_RAD, dtype=float)
        self._advance = self._actuators.advance
        self._t0 = 0.0
        lat0 = math.radians(self.origin_lat_deg)
        self._lat0, self._lon0 = lat0, math.radians(self.origin_lon_deg)
        sin2 = math.sin(lat0) ** 2
        self._radius_north = _WGS84_A * (1.0 - _WGS84_E2) / (1.0 - _WGS84_E2 * sin2) ** 1.5
        self._radius_east = _WGS84_A / math.sqrt(1.0 - _WGS84_E2 * sin2) * math.cos(lat0)
        self.reset_on_runway(0.0)

    def _load(self) -> None:
        """Build a fresh ``FGFDMExec`` with the packaged aircraft (each reset starts from a clean IC)."""
        root, aircraft, engine = aircraft_paths()
        fdm = self._jsbsim.FGFDMExec(str(root), None)
        fdm.set_debug_level(0)
        fdm.set_aircraft_path(str(aircraft.relative_to(root)))
        fdm.set_engine_path(str(engine.relative_to(root)))
        fdm.set_systems_path(str((aircraft / AIRCRAFT_NAME).relative_to(root)))
        if not fdm.load_model(AIRCRAFT_NAME):  # pragma: no cover - the packaged model loads
            raise UavtrackError(f"JSBSim could not load the packaged aircraft {AIRCRAFT_NAME!r} from {root}")
        fdm.set_dt(self.dt)
        self._fdm = fdm
        self._run = fdm.run
        manager = fdm.get_property_manager()
        self._node = lambda name: manager.get_node(name, False)
        self._surface_setters = [self._node(name).set_double_value for name in _SURFACE_PROPERTIES]
        # the state's read-out: one cached node per property, read in the order of _SAMPLE_PROPERTIES
        self._sample_getters = [self._node(name).get_double_value for name in _SAMPLE_PROPERTIES]
        self._time_node = self._node("simulation/sim-time-sec")
        self._throttle_node = self._node("fcs/throttle-cmd-norm")
        self._brake_node = self._node("fcs/wheel-brake-cmd-norm")

    # --- set-up -------------------------------------------------------------------------------
    @staticmethod
    def _check_wind(wind_ned: Any) -> FloatArray:
        return as_vector("wind_ned", wind_ned, size=3, meaning="(north, east, down) in m/s")

    def _initial_wind(self) -> None:
        north, east, _ = self._wind / FT
        self._fdm["ic/vw-mag-fps"] = math.hypot(north, east)
        self._fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(east, north))  # JSBSim: direction toward

    def _apply_environment(self) -> None:
        """Seeds, wind and turbulence; after ``run_ic``, which resets the atmosphere from the IC."""
        fdm = self._fdm
        fdm["simulation/randomseed"] = self.seed
        fdm["atmosphere/randomseed"] = self.seed
        self._write_wind()
        if self.turbulence is None:
            fdm["atmosphere/turb-type"] = 0
        else:
            fdm["atmosphere/turb-type"] = _TURBULENCE_TYPES[self.turbulence.kind]
            fdm["atmosphere/turbulence/milspec/severity"] = self.turbulence.severity
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = self.turbulence.windspeed_at_20ft_mps / FT

    def _write_wind(self) -> None:
        north, east, down = self._wind / FT
        self._fdm["atmosphere/wind-north-fps"] = north
        self._fdm["atmosphere/wind-east-fps"] = east
        self._fdm["atmosphere/wind-down-fps"] = down

    def _initial_position(self) -> None:
        fdm = self._fdm
        fdm["ic/lat-geod-deg"] = self.origin_lat_deg
        fdm["ic/long-gc-deg"] = self.origin_lon_deg
        fdm["ic/terrain-elevation-ft"] = self.runway_altitude_m / FT
        for name in ("ic/phi-rad", "ic/beta-rad", "ic/p-rad_sec", "ic/q-rad_sec", "ic/r-rad_sec"):
            fdm[name] = 0.0

    def _initial_ground_velocity(self, forward_mps: float) -> None:
        """Body velocity relative to the ground (JSBSim keeps it when the IC wind changes)."""
        self._fdm["ic/u-fps"] = forward_mps / FT
        self._fdm["ic/v-fps"] = 0.0
        self._fdm["ic/w-fps"] = 0.0

    def _start(self, surfaces: FloatArray, throttle: float) -> None:
        fdm = self._fdm
        fdm["fcs/pitch-trim-cmd-norm"] = 0.0
        fdm["fcs/roll-trim-cmd-norm"] = 0.0
        fdm["fcs/yaw-trim-cmd-norm"] = 0.0
        self._actuators.reset(surfaces)
        self._write_surfaces()
        self._throttle_node.set_double_value(throttle)

    def reset_on_runway(self, heading_rad: float = 0.0) -> None:
        """Stand on the runway origin at ``heading_rad``, at rest, engine running at idle (throttle 0).

        At idle the electric motor is armed (JSBSim's engine running) and the propeller stands still.

        The aircraft is placed on its three wheels and settled for 1 s with the brakes on; the clock
        :attr:`AircraftState.t` then restarts at 0 and the brakes are released.
        """
        heading = finite_number("heading_rad", heading_rad, "rad")
        self._load()
        fdm = self._fdm
        self._initial_position()
        fdm["ic/h-agl-ft"] = _STANDING_CG_HEIGHT_FT
        fdm["ic/theta-deg"] = _STANDING_PITCH_GUESS_DEG
        self._initial_ground_velocity(0.0)
        fdm["ic/psi-true-rad"] = heading  # the IC's sideslip setter resets the heading: set it last
        self._initial_wind()
        self._start(np.zeros(3), 0.0)
        self._brake_node.set_double_value(1.0)
        fdm.run_ic()
        self._apply_environment()
        fdm["propulsion/set-running"] = -1
        self._t0 = 0.0
        self.step(max(1, round(_SETTLE_S / self.dt)))
        self._brake_node.set_double_value(0.0)
        self._t0 = self._time_node.get_double_value()

    def reset_trimmed(
        self, airspeed_mps: float = 17.0, altitude_m: float = 100.0, heading_rad: float = 0.0
    ) -> TrimPoint:
        """Start in trimmed, wings-level, straight and level flight (docs/theory/nonlinear-flight.md, flight plan).

        JSBSim's full trim adjusts angle of attack, elevator and throttle (the longitudinal trim)
        together with aileron, rudder and bank against the propeller torque. The trimmed commands are
        held (the actuators start at rest on them) until :meth:`command` changes them.

        Parameters
        ----------
        airspeed_mps : float
            True airspeed in [12, 30] m/s (the aircraft's envelope is 15-25 m/s).
        altitude_m : float
            Height above the runway in [5, 3000] m.
        heading_rad : float
            True heading [rad].

        Returns
        -------
        TrimPoint

        Raises
        ------
        TrimError
            If JSBSim finds no trim (e.g. the throttle or elevator saturates).
        """
        airspeed = _finite_in_range("airspeed_mps", airspeed_mps, 12.0, 30.0, " m/s")
        altitude = _finite_in_range("altitude_m", altitude_m, 5.0, 3000.0, " m")
        heading = finite_number("heading_rad", heading_rad, "rad")
        self._load()
        fdm = self._fdm
        self._initial_position()
        fdm["ic/h-agl-ft"] = altitude / FT
        fdm["ic/vt-fps"] = airspeed / FT  # trimmed in the air mass; the steady wind is added below
        fdm["ic/gamma-rad"] = 0.0
        fdm["ic/psi-true-rad"] = heading  # the IC's sideslip setter resets the heading: set it last
        self._start(np.zeros(3), 0.5)
        self._brake_node.set_double_value(0.0)
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        try:
            with _quiet_console():
                fdm["simulation/do_simple_trim"] = 1
        except self._jsbsim.TrimFailureError as exc:
            raise TrimError(
                f"JSBSim found no level trim at airspeed {airspeed} m/s and altitude {altitude} m; "
                "choose an airspeed inside the 15-25 m/s envelope"
            ) from exc
        surfaces = np.array([
            fdm["fcs/aileron-cmd-norm"] + fdm["fcs/roll-trim-cmd-norm"],
            fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"],
            fdm["fcs/rudder-cmd-norm"] + fdm["fcs/yaw-trim-cmd-norm"],
        ]) * np.asarray(SURFACE_LIMITS_RAD)
        throttle = float(fdm["fcs/throttle-cmd-norm"])
        if np.any(np.abs(surfaces) >= 0.999 * np.asarray(SURFACE_LIMITS_RAD)) or not 0.0 < throttle < 1.0:
            raise TrimError(
                f"the level trim at {airspeed} m/s saturates a control (surfaces {np.round(surfaces, 4)} rad, "
                f"throttle {throttle:.3f}); choose an airspeed inside the 15-25 m/s envelope"
            )
        trimmed = {name: float(fdm[name]) for name in (
            "aero/alpha-rad", "aero/beta-rad", "attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
            "velocities/u-aero-fps", "velocities/v-aero-fps", "velocities/w-aero-fps")}
        self._start(surfaces, throttle)
        self._restart_in_wind(trimmed)
        self._apply_environment()
        self._t0 = self._time_node.get_double_value()
        return TrimPoint(
            airspeed_mps=airspeed, altitude_m=altitude,
            alpha_rad=trimmed["aero/alpha-rad"], beta_rad=trimmed["aero/beta-rad"],
            theta_rad=trimmed["attitude/theta-rad"], phi_rad=trimmed["attitude/phi-rad"],
            aileron_rad=float(surfaces[0]), elevator_rad=float(surfaces[1]), rudder_rad=float(surfaces[2]),
            throttle=throttle,
        )

    def _restart_in_wind(self, trimmed: dict[str, float]) -> None:
        """Restart from the trimmed air-relative state with the steady wind added to the ground velocity.

        A uniform steady wind only moves the air mass, so the trim found in still air holds in it.
        """
        fdm = self._fdm
        phi, theta, psi = trimmed["attitude/phi-rad"], trimmed["attitude/theta-rad"], trimmed["attitude/psi-rad"]
        q_wxyz = euler_to_quaternion(phi, theta, psi)
        R_nb = rotation_body_to_ned(q_wxyz)
        air_body = np.array([trimmed["velocities/u-aero-fps"], trimmed["velocities/v-aero-fps"],
                             trimmed["velocities/w-aero-fps"]])
        ground_body = air_body + R_nb.T @ (self._wind / FT)
        fdm["ic/phi-rad"] = phi
        fdm["ic/theta-rad"] = theta
        fdm["ic/psi-true-rad"] = psi
        fdm["ic/u-fps"] = ground_body[0]
        fdm["ic/v-fps"] = ground_body[1]
        fdm["ic/w-fps"] = ground_body[2]
        self._initial_wind()
        fdm.run_ic()

    # --- inputs -------------------------------------------------------------------------------
    def command(
        self, aileron_rad: float, elevator_rad: float, rudder_rad: float, throttle: float, brake: float = 0.0
    ) -> None:
        """Set the held commands (package signs and limits; docs/theory/ultrastick-model.md).

        Surface commands beyond the limits (±25°, ±25°, ±10°) are saturated; the actuators move the
        surfaces toward them at the next :meth:`step`.

        Parameters
        ----------
        aileron_rad, elevator_rad, rudder_rad : float
            Surface commands [rad]; ``delta_a > 0`` rolls right, ``delta_e > 0`` pitches the nose down,
            ``delta_r > 0`` (trailing edge left) yaws the nose left.
        throttle : float
            In ``[0, 1]``.
        brake : float
            Wheel brakes of the two mains in ``[0, 1]``.
        """
        if (type(aileron_rad) is float and type(elevator_rad) is float and type(rudder_rad) is float
                and type(throttle) is float and type(brake) is float
                and math.isfinite(aileron_rad + elevator_rad + rudder_rad) and 0.0 <= throttle <= 1.0
                and 0.0 <= brake <= 1.0):
            # the loop's case (finite floats in range), checked without the general conversions below
            surfaces: Any = (aileron_rad, elevator_rad, rudder_rad)
            throttle_value, brake_value = throttle, brake
        else:
            surfaces = np.array([
                finite_number("aileron_rad", aileron_rad, "rad"),
                finite_number("elevator_rad", elevator_rad, "rad"),
                finite_number("rudder_rad", rudder_rad, "rad"),
            ])
            throttle_value = _finite_in_range("throttle", throttle, 0.0, 1.0)
            brake_value = _finite_in_range("brake", brake, 0.0, 1.0)
        self._actuators.set_command(surfaces)
        self._throttle_node.set_double_value(throttle_value)
        self._brake_node.set_double_value(brake_value)

    def set_wind(self, wind_ned: Any) -> None:
        """Set the steady wind, the NED vector the air moves toward [m/s] (shape (3,))."""
        self._wind = self._check_wind(wind_ned)
        self._write_wind()

    @property
    def wind_ned(self) -> FloatArray:
        """The steady wind [m/s] (NED vector the air moves toward), a copy."""
        return self._wind.copy()

    # --- time ---------------------------------------------------------------------------------
    def _write_surfaces(self) -> None:
        normalized = (self._actuators.positions / self._surface_limits).tolist()
        for setter, value in zip(self._surface_setters, normalized, strict=True):
            setter(value)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps of ``dt`` (actuators, then JSBSim, under the held commands)."""
        count = n if type(n) is int and n >= 1 else whole_number("n", n, minimum=1)
        write, run, advance = self._write_surfaces, self._run, self._advance
        for _ in range(count):
            write()
            run()
            advance()

    def step_sample(self) -> list[float]:
        """One :meth:`step`, then the :meth:`sample` of the new state (what a loop that records it calls)."""
        self._write_surfaces()
        self._run()
        self._advance()
        return list(map(operator.call, self._sample_getters))

    # --- outputs ------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Time since the last reset [s]."""
        return self._time_node.get_double_value() - self._t0

    def sample(self) -> list[float]:
        """The raw read-out of the state now: one value per property of the sample, JSBSim's units.

        The closed loop records these rows at the integration rate and converts them once, after
        the flight (:meth:`stack_samples`); :meth:`state_of` converts one row as :meth:`state` does.
        """
        return list(map(operator.call, self._sample_getters))

    def sample_time(self, sample: Sequence[float]) -> float:
        """:attr:`AircraftState.t` of a :meth:`sample` row [s]."""
        return sample[_T] - self._t0

    @staticmethod
    def sample_airframe_contact(sample: Sequence[float]) -> bool:
        """:attr:`AircraftState.airframe_contact` of a :meth:`sample` row."""
        first = _CONTACT_START  # the five contact points, spelled out: this runs at every step
        return (sample[first] > 0.5 or sample[first + 1] > 0.5 or sample[first + 2] > 0.5 or sample[first + 3] > 0.5
                or sample[first + 4] > 0.5)

    def state(self) -> AircraftState:
        """The true state now (:class:`AircraftState`)."""
        return self.state_of(self.sample())

    def sample_navigation(self, sample: Sequence[float]) -> Navigation:
        """The navigation fields of a :meth:`sample` row, as its :class:`AircraftState` has them.

        Returns
        -------
        tuple
            ``(t, pos_ned, vel_ned, euler, omega_body, airspeed_mps, wheels_on_ground)``, the vectors as
            tuples of floats (:meth:`state_of` builds the state's arrays from them, so the values are the same).
        """
        v = sample
        wheel = _WOW.start
        return (
            v[_T] - self._t0,
            ((v[_LAT] - self._lat0) * self._radius_north, (v[_LON] - self._lon0) * self._radius_east,
             -(v[_H] - self.runway_altitude_m)),
            (v[_VN] * FT, v[_VE] * FT, v[_VD] * FT),
            (v[_PHI], v[_THETA], v[_PSI]),
            (v[_P], v[_Q], v[_R]),
            v[_VT] * FT,
            (v[wheel] > 0.5, v[wheel + 1] > 0.5, v[wheel + 2] > 0.5),
        )

    def sample_sensor_truth(self, sample: Sequence[float]) -> SensorTruth:
        """What the sensor models read of a :meth:`sample` row, with the values of :meth:`state_of`.

        The in-flight sensors read this at every IMU and GPS step; it skips the state's other fields and
        arrays (the same conversions, so the values are those of the state).
        """
        v = sample
        t, pos, vel, _, omega, airspeed, _ = self.sample_navigation(v)
        return SensorTruth(t, pos, vel, _quaternion_floats(v[_PHI], v[_THETA], v[_PSI]), omega,
                           (v[_AX] * FT, v[_AY] * FT, v[_AZ] * FT), airspeed)

    def state_of(self, sample: Sequence[float]) -> AircraftState:
        """The :class:`AircraftState` of a :meth:`sample` row (taken since the last reset)."""
        v = sample
        t, pos, vel, euler, omega, airspeed, wheels = self.sample_navigation(v)
        return AircraftState(
            t=t,
            pos_ned=np.array(pos),
            vel_ned=np.array(vel),
            q_wxyz=_quaternion(v[_PHI], v[_THETA], v[_PSI]),
            euler=np.array(euler),
            omega_body=np.array(omega),
            specific_force_body=np.array([v[_AX] * FT, v[_AY] * FT, v[_AZ] * FT]),
            airspeed_mps=airspeed,
            alpha_rad=v[_ALPHA],
            beta_rad=v[_BETA],
            wheels_on_ground=wheels,
            airframe_contact=self.sample_airframe_contact(v),
            surfaces_rad=np.array(v[_SURFACES]),
            throttle=v[_THROTTLE],
        )

    def stack_samples(self, samples: Sequence[Sequence[float]]) -> dict[str, FloatArray]:
        """Every :class:`AircraftState` field of :meth:`sample` rows ``(T, n)``, stacked along the first axis.

        The same conversions as :meth:`state_of`, row by row (element-wise, so the values are those
        of the states one by one), plus ``wind_ned`` ``(T, 3)``: JSBSim's total wind at the aircraft
        (steady wind and turbulence, the NED vector the air moves toward) [m/s].

        Returns
        -------
        dict of str to ndarray
            ``t`` ``(T,)``, ``pos_ned``, ``vel_ned``, ``euler``, ``omega_body``, ``specific_force_body``,
            ``surfaces_rad``, ``wind_ned`` ``(T, 3)``, ``q_wxyz`` ``(T, 4)``, ``airspeed_mps``,
            ``alpha_rad``, ``beta_rad``, ``throttle`` ``(T,)``, ``wheels_on_ground`` ``(T, 3)`` bool and
            ``airframe_contact`` ``(T,)`` bool.
        """
        v = np.array(samples, dtype=float).reshape(-1, len(_SAMPLE_PROPERTIES))
        pos = np.empty((v.shape[0], 3))
        pos[:, 0] = (v[:, _LAT] - self._lat0) * self._radius_north
        pos[:, 1] = (v[:, _LON] - self._lon0) * self._radius_east
        pos[:, 2] = -(v[:, _H] - self.runway_altitude_m)
        phi, theta, psi = (np.ascontiguousarray(v[:, index]) for index in (_PHI, _THETA, _PSI))
        return {
            "t": v[:, _T] - self._t0,
            "pos_ned": pos,
            "vel_ned": v[:, _VN:_VD + 1] * FT,
            "q_wxyz": euler_to_quaternion(phi, theta, psi),
            "euler": v[:, _PHI:_PSI + 1].copy(),
            "omega_body": v[:, _P:_R + 1].copy(),
            "specific_force_body": v[:, _AX:_AZ + 1] * FT,
            "airspeed_mps": v[:, _VT] * FT,
            "alpha_rad": v[:, _ALPHA].copy(),
            "beta_rad": v[:, _BETA].copy(),
            "wheels_on_ground": v[:, _WOW] > 0.5,
            "airframe_contact": np.any(v[:, _CONTACT] > 0.5, axis=1),
            "surfaces_rad": v[:, _SURFACES].copy(),
            "throttle": v[:, _THROTTLE].copy(),
            "wind_ned": v[:, _WIND] * FT,
        }

    def get_property(self, name: str) -> float:
        """Read one JSBSim property by name (diagnostics; units are JSBSim's)."""
        if not isinstance(name, str) or not self._fdm.get_property_manager().hasNode(name):
            raise InvalidValueError(f"name must be a JSBSim property of the aircraft; got {name!r}")
        return float(self._fdm[name])

    @property
    def fdm(self) -> Any:
        """The underlying ``jsbsim.FGFDMExec`` (for diagnostics and linearization)."""
        return self._fdm
