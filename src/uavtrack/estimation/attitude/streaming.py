"""The attitude filter one IMU sample at a time: what an autopilot, the flight loop and C export call.

See docs/theory/attitude-filters.md (the step API).

Two forms of the same compiled step (:mod:`.step`):

* functional: :func:`init_state` makes the :class:`~.state.FilterState` before the first sample from the
  configuration and the :class:`Calibration`; :func:`step` returns the next state and the step's
  :class:`StepOutput` and leaves its input untouched;
* an object for a loop: :class:`AttitudeFilter` keeps the state buffer and updates it in place
  (``.update(sample)``), which is what makes a call cheap.

A :class:`StepSample` is what reaches the filter at one IMU instant: gyro and accelerometer, and when one
arrived, a new magnetometer reading, a GPS epoch, and the held air data, already attached to this instant
(:class:`~.aligner.SampleAligner` attaches readings with their own time stamps by the rule of
:func:`~.samples.prepare_samples`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from pydantic import ValidationError

from uavtrack._types import FloatArray
from uavtrack.conventions import DEG, quaternion_to_euler
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.logs.types import FlightLog
from uavtrack.option_errors import option_error

from . import state as st
from .config import AttitudeEKFConfig
from .flags import Mode, StatusFlag
from .parameters import FilterParameters, filter_parameters
from .result import ModeEvent, event_tuple, innovation_array
from .runner import Backend, check_backend, covariance_sigmas, select_filter
from .samples import MAX_GPS_SPEED
from .step import GPS_INVALID, GPS_NONE, GPS_STALE, GPS_VALID
from .updates import N_INNOVATION_COLUMNS

__all__ = ["AttitudeFilter", "Calibration", "StepOutput", "StepSample", "config_of", "init_state", "step"]

_GPS_CODES = (GPS_NONE, GPS_VALID, GPS_INVALID, GPS_STALE)


class StepSample(NamedTuple):
    """What reaches the filter at one IMU instant (docs/theory/attitude-filters.md, the step API).

    Attributes
    ----------
    t : float
        IMU time stamp, s.
    gyro, accel : (3,) array_like
        Body rates (rad/s) and specific force (m/s²). Non-finite values are flagged and skipped by the
        filter, not refused here.
    mag : (3,) array_like or None
        A new magnetometer reading attached to this instant (raw: the calibration's hard-iron offset is
        subtracted by the filter), or None.
    gps_vel : (3,) array_like or None
        NED velocity of a GPS epoch attached to this instant (already shifted by its latency), m/s, or None.
    gps_code : int
        That epoch's validity: 1 valid, 2 invalid (range or fix check), 3 stale (frozen receiver). A "valid"
        epoch whose speed is not finite or reaches 100 m/s is taken as invalid, as in the whole-log run.
    ias, throttle, sideslip : float
        The held air data (m/s), throttle (0-1) and sideslip (rad); NaN when there is none.
    force_mode : int
        Force this mode (2-5); 0 for the automatic mode machine.
    """

    t: float
    gyro: Any
    accel: Any
    mag: Any = None
    gps_vel: Any = None
    gps_code: int = GPS_VALID
    ias: float = math.nan
    throttle: float = math.nan
    sideslip: float = math.nan
    force_mode: int = 0


@dataclass(frozen=True)
class Calibration:
    """The magnetometer calibration the filter needs before the first sample.

    On board nothing can be fitted from the future: the hard-iron offset comes from a calibration window
    flown beforehand (:func:`uavtrack.estimation.logs.fit_hard_iron`) or from the user, and the declination
    from a chart or a model of the field.

    Attributes
    ----------
    hard_iron_offset : (float, float, float)
        Subtracted from every magnetometer reading, in the reading's unit. Zero for a log whose readings are
        already corrected (a Thor log after :func:`uavtrack.estimation.logs.prepare_thor`).
    declination_deg : float or None
        Magnetic declination, deg, positive east; None takes the configuration's ``declination_deg``.
    """

    hard_iron_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    declination_deg: float | None = None

    def __post_init__(self) -> None:
        offset = tuple(float(v) for v in np.asarray(self.hard_iron_offset, dtype=float).ravel())
        if len(offset) != 3 or not all(math.isfinite(v) for v in offset):
            raise InvalidValueError(f"hard_iron_offset: expected 3 finite numbers, found {self.hard_iron_offset!r}")
        object.__setattr__(self, "hard_iron_offset", offset)
        if self.declination_deg is not None and not (
                math.isfinite(self.declination_deg) and -180.0 <= self.declination_deg <= 180.0):
            raise InvalidValueError(f"declination_deg: expected a number in [-180, 180] deg, found "
                                    f"{self.declination_deg!r}")


@dataclass(frozen=True)
class StepOutput:
    """What one step produced: the estimate, its σ, mode, status, wind and innovations.

    ``raw`` is the step's output vector (layout :data:`~.state.OUTPUT_FIELDS`) and ``rows`` its innovation
    rows; the properties decode them (Euler angles and σ are computed only when asked for).
    """

    t: float
    raw: FloatArray
    rows: FloatArray
    mekf: bool = False

    @property
    def attitude_valid(self) -> bool:
        """Whether the filter reports an attitude: mode 1 is over and the step raised no numeric fault."""
        return self.mode != Mode.INIT and not self.flags & StatusFlag.NUMERIC_FAULT

    @property
    def q_wxyz(self) -> FloatArray:
        """Attitude quaternion, scalar first (NaN during mode 1)."""
        return self.raw[st.O_Q:st.O_Q + 4]

    @property
    def euler(self) -> FloatArray:
        """ZYX Euler angles ``(φ, θ, ψ)``, rad (NaN during mode 1)."""
        return quaternion_to_euler(self.q_wxyz)

    @property
    def bias(self) -> FloatArray:
        """Gyro-bias estimate, rad/s (NaN during mode 1)."""
        return self.raw[st.O_BIAS:st.O_BIAS + 3]

    @property
    def sigma(self) -> FloatArray:
        """Attitude σ in body axes (rad) and gyro-bias σ (rad/s), ``(6,)``."""
        return covariance_sigmas(self.q_wxyz[None, :], self.raw[None, st.O_COV:st.O_COV + 19], mekf=self.mekf)[0]

    @property
    def mode(self) -> Mode:
        """The mode after the step."""
        return Mode(int(self.raw[st.O_MODE]))

    @property
    def submode(self) -> int:
        """Submode (1: course accepted, 2: mode 3 without course; 0 otherwise)."""
        return int(self.raw[st.O_SUBMODE])

    @property
    def flags(self) -> StatusFlag:
        """The step's status word."""
        return StatusFlag(int(self.raw[st.O_FLAGS]))

    @property
    def wind(self) -> FloatArray:
        """Wind speed (m/s), direction the air moves toward (rad), pitot scale and their σ (NaN before any)."""
        return self.raw[st.O_WIND:st.O_WIND + 6]

    @property
    def wind_ready(self) -> bool:
        """Whether the wind estimate has converged (thesis Section 4.5.1)."""
        return bool(self.raw[st.O_READY])

    @property
    def event(self) -> ModeEvent | None:
        """The mode switch of this step, if any."""
        event = self.raw[st.O_EVENT:st.O_EVENT + 4]
        return None if math.isnan(event[0]) else event_tuple(event[None, :])[0]

    @property
    def innovations(self) -> np.ndarray:
        """The step's update attempts, a structured array with the innovation-log columns."""
        return innovation_array(self.rows)


def config_of(config: AttitudeEKFConfig | Mapping[str, Any] | None) -> AttitudeEKFConfig:
    """``config`` as a validated :class:`AttitudeEKFConfig`: a mapping of its fields is checked field by field.

    Raises
    ------
    InvalidValueError
        Neither a configuration nor a mapping; an unknown key; a value out of its range (one line, naming
        ``config.<field>``, what it accepts and what was given).

    Examples
    --------
    >>> config_of({"sigma_gyro": 0.01}).sigma_gyro
    0.01
    >>> config_of({"sigma_gyro": -1.0})
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: config.sigma_gyro: expected 0 < value, found -1.0
    >>> config_of({"sigma_gyr": 0.01})
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: config: unknown key 'sigma_gyr'
    """
    if config is None:
        return AttitudeEKFConfig()
    if isinstance(config, AttitudeEKFConfig):
        return config
    if not isinstance(config, Mapping):
        raise InvalidValueError(f"config: expected an AttitudeEKFConfig or a mapping of its fields, found "
                                f"{type(config).__name__}")
    unknown = [str(key) for key in config if key not in AttitudeEKFConfig.model_fields]
    if unknown:
        raise InvalidValueError(f"config: unknown key{'s' if len(unknown) > 1 else ''} "
                                f"{', '.join(repr(k) for k in unknown)}")
    try:
        return AttitudeEKFConfig(**config)
    except ValidationError as exc:
        fields = {str(key): f"config.{key}" for key in config}
        raise option_error(exc, AttitudeEKFConfig, fields) from None


def _parameters(config: AttitudeEKFConfig | Mapping[str, Any] | None, log: FlightLog | None,
                ) -> tuple[AttitudeEKFConfig, FilterParameters]:
    cfg = config_of(config)
    return cfg, filter_parameters(cfg, log)


def _initial_buffer(cfg: AttitudeEKFConfig, par: FilterParameters, calibration: Calibration | None) -> FloatArray:
    calibration = calibration if calibration is not None else Calibration()
    if not isinstance(calibration, Calibration):
        raise InvalidValueError(f"calibration: expected a Calibration, found {type(calibration).__name__}")
    declination = cfg.declination_deg if calibration.declination_deg is None else calibration.declination_deg
    return st.new_state_buffer(estimate_yaw_bias=par.estimate_yaw_bias, declination=declination * DEG,
                               hard_iron=calibration.hard_iron_offset)


_ABSENT = np.full(3, np.nan)
"""The step's input for a reading that did not arrive (the step never writes into its inputs)."""


def _vector(name: str, value: Any, *, optional: bool) -> FloatArray:
    if value is None and optional:
        return _ABSENT
    try:
        out = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidValueError(f"sample.{name}: expected 3 numbers, found {value!r}") from None
    if out.shape != (3,):
        raise InvalidValueError(f"sample.{name}: expected shape (3,), found {out.shape}")
    return out


def _number(name: str, value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidValueError(f"sample.{name}: expected a number, found {value!r}") from None


def _arguments(sample: StepSample) -> tuple[Any, ...]:
    """The compiled step's arguments for ``sample``; a malformed field raises naming it."""
    if not isinstance(sample, StepSample):
        raise InvalidValueError(f"sample: expected a StepSample, found {type(sample).__name__}")
    has_gps = sample.gps_vel is not None
    code = int(sample.gps_code) if has_gps else GPS_NONE
    if has_gps and code not in _GPS_CODES[1:]:
        raise InvalidValueError(f"sample.gps_code: expected 1 (valid), 2 (invalid) or 3 (stale), found "
                                f"{sample.gps_code!r}")
    gps_vel = _vector("gps_vel", sample.gps_vel, optional=True)
    if code == GPS_VALID and not math.hypot(gps_vel[0], gps_vel[1], gps_vel[2]) < MAX_GPS_SPEED:
        code = GPS_INVALID  # the range check of the whole-log preparation: implausible or non-finite speed
    force = int(sample.force_mode)
    if force not in (0, 2, 3, 4, 5):
        raise InvalidValueError(f"sample.force_mode: expected 0 (automatic) or a mode 2..5, found "
                                f"{sample.force_mode!r}")
    return (
        _number("t", sample.t), _vector("gyro", sample.gyro, optional=False),
        _vector("accel", sample.accel, optional=False), _vector("mag", sample.mag, optional=True),
        sample.mag is not None, _number("ias", sample.ias), _number("throttle", sample.throttle),
        _number("sideslip", sample.sideslip), code, gps_vel, force,
    )


def init_state(
    config: AttitudeEKFConfig | Mapping[str, Any] | None = None, calibration: Calibration | None = None,
) -> st.FilterState:
    """The filter state before the first sample (mode 1, nothing averaged yet).

    Parameters
    ----------
    config : AttitudeEKFConfig, optional
        The tuning (defaults when omitted); its ``variant`` sets the covariance layout.
    calibration : Calibration, optional
        Hard-iron offset and declination (zero offset, the configuration's declination when omitted).

    Returns
    -------
    FilterState

    Raises
    ------
    InvalidValueError
        ``config`` or ``calibration`` of the wrong type.

    Examples
    --------
    >>> state = init_state(calibration=Calibration(declination_deg=2.5))
    >>> state.mode.name, state.initialized
    ('INIT', False)
    """
    cfg, par = _parameters(config, None)
    return st.FilterState(_initial_buffer(cfg, par, calibration), mekf=par.mekf)


def step(
    state: st.FilterState, sample: StepSample, config: AttitudeEKFConfig | Mapping[str, Any] | None = None,
) -> tuple[st.FilterState, StepOutput]:
    """One IMU sample through the filter, functionally: ``state`` is not changed (thesis Sections 4.2-4.5).

    Parameters
    ----------
    state : FilterState
        The state after the previous sample (:func:`init_state` before the first).
    sample : StepSample
        What arrived at this IMU instant.
    config : AttitudeEKFConfig, optional
        The tuning the state was made with (defaults when omitted).

    Returns
    -------
    (FilterState, StepOutput)
        The next state and what the step produced.

    Raises
    ------
    InvalidValueError
        A malformed ``sample`` field (named), or a ``state`` whose layout does not match ``config``.

    Examples
    --------
    Twelve seconds standing level, heading north, at 50 Hz: mode 1 averages 10 s, then reports the
    attitude.

    >>> import numpy as np
    >>> state = init_state()
    >>> for k in range(601):
    ...     sample = StepSample(t=0.02 * k, gyro=np.zeros(3), accel=[0.0, 0.0, -9.81],
    ...                         mag=[0.2, 0.0, 0.4] if k % 2 == 0 else None)
    ...     state, output = step(state, sample)
    >>> output.mode.name, output.attitude_valid, np.degrees(output.euler).round(6).tolist()
    ('GROUND', True, [0.0, 0.0, 0.0])
    """
    cfg, par = _parameters(config, None)
    if not isinstance(state, st.FilterState):
        raise InvalidValueError(f"state: expected a FilterState, found {type(state).__name__}")
    if state.mekf != par.mekf:
        raise InvalidValueError(f"state: made for the {'mekf' if state.mekf else 'additive'} variant, "
                                f"config is {cfg.variant}")
    buffer = np.array(state.buffer)
    filt, used = select_filter("auto", 0)
    raw, rows = _run_step(filt.step, buffer, par, _arguments(sample), used == "numba")
    return st.FilterState(buffer, mekf=par.mekf), StepOutput(float(sample.t), raw, rows, par.mekf)


def _compiled_entry(dispatcher: Any, arguments: tuple[Any, ...]) -> Any:
    """The compiled step for these argument types, called without numba's per-call type dispatch.

    A numba dispatcher types every argument of every call; for the 64-field parameter record that costs
    about 5 µs, half a step. The overload compiled for the filter's own argument types (fixed: the object
    builds them) is called directly instead; when it cannot be found, the dispatcher is kept.
    """
    import numba

    try:
        return dispatcher.overloads[tuple(numba.typeof(a) for a in arguments)].entry_point
    except (KeyError, AttributeError, TypeError, ValueError):
        return dispatcher


def _run_step(compiled: Any, buffer: FloatArray, par: FilterParameters, arguments: tuple[Any, ...],
              quiet: bool = False, into: tuple[FloatArray, FloatArray] | None = None) -> tuple[FloatArray, FloatArray]:
    """Run one step into fresh output arrays (or ``into``); ``quiet``: the compiled backend, which raises no FP
    warnings."""
    if into is None:
        out = np.empty(st.OUTPUT_SIZE)
        rows = np.empty((st.MAX_INNOVATIONS_PER_STEP, N_INNOVATION_COLUMNS))
    else:
        out, rows = into
    if quiet:
        compiled(buffer, par, *arguments, out, rows)
    else:
        # the step reverts a sample that turns non-finite (NUMERIC_FAULT): NumPy's warnings about it are expected
        with np.errstate(all="ignore"):
            compiled(buffer, par, *arguments, out, rows)
    return out, rows[:int(out[st.O_N_INNOV])]


class AttitudeFilter:
    """The attitude filter as an object that keeps its state (docs/theory/attitude-filters.md, the step API).

    Parameters
    ----------
    config : AttitudeEKFConfig or mapping, optional
        The tuning, or a mapping of its fields (checked by :func:`config_of`); defaults when omitted.
    calibration : Calibration, optional
        Hard-iron offset and declination.
    log : FlightLog, optional
        A log whose ``meta`` gives the sensor ranges (saturation checks), as for the whole-log run.
    backend : {"auto", "numpy", "numba"}
        ``"auto"`` uses numba once it has compiled in this process, NumPy otherwise; ``"numba"`` compiles on
        first use (about a minute).

    Examples
    --------
    >>> import numpy as np
    >>> ekf = AttitudeFilter(backend="numpy")
    >>> for k in range(601):
    ...     output = ekf.update(StepSample(t=0.02 * k, gyro=[0.0, 0.0, 0.0], accel=[0.0, 0.0, -9.81],
    ...                                    mag=[0.2, 0.0, 0.4]))
    >>> output.event
    >>> ekf.state.mode.name, [e.reason for e in ekf.events]
    ('GROUND', ['init_complete'])
    """

    def __init__(
        self, config: AttitudeEKFConfig | Mapping[str, Any] | None = None, *, calibration: Calibration | None = None,
        log: FlightLog | None = None, backend: Backend = "auto",
    ) -> None:
        self.config, self._par = _parameters(config, log)
        self._filter, self.backend = select_filter(check_backend(backend), 0)
        self._buffer = _initial_buffer(self.config, self._par, calibration)
        self._step = self._filter.step
        self._scratch = (np.empty(st.OUTPUT_SIZE), np.empty((st.MAX_INNOVATIONS_PER_STEP, N_INNOVATION_COLUMNS)))
        self.events: list[ModeEvent] = []

    @property
    def state(self) -> st.FilterState:
        """A read-only copy of the current state."""
        return st.FilterState(self._buffer, mekf=self._par.mekf)

    def update(self, sample: StepSample) -> StepOutput:
        """Advance by one IMU sample and return what the step produced.

        Raises
        ------
        InvalidValueError
            A malformed ``sample`` field, named (a non-finite reading is not malformed: it is flagged).
        """
        return self._advance(_arguments(sample))

    def update_arrays(
        self, t: float, gyro: FloatArray, accel: FloatArray, mag: FloatArray, mag_new: bool, ias: float,
        throttle: float, sideslip: float, gps_code: int, gps_vel: FloatArray, force_mode: int,
    ) -> StepOutput:
        """:meth:`update` without the checks, for arguments already in the step's types (a log replay).

        ``gyro``, ``accel``, ``mag`` and ``gps_vel`` are writable ``(3,)`` float arrays (``mag`` NaN when
        ``mag_new`` is False, ``gps_vel`` NaN with ``gps_code`` 0).
        """
        return self._advance((t, gyro, accel, mag, mag_new, ias, throttle, sideslip, gps_code, gps_vel, force_mode))

    def update_raw(
        self, t: float, gyro: FloatArray, accel: FloatArray, mag: FloatArray, mag_new: bool, ias: float,
        throttle: float, sideslip: float, gps_code: int, gps_vel: FloatArray, force_mode: int,
    ) -> FloatArray:
        """:meth:`update_arrays` for a loop that reads a few fields: the raw output vector, no :class:`StepOutput`.

        The vector (layout :data:`~.state.OUTPUT_FIELDS`) is the filter's own buffer, overwritten by the next
        call (the innovation rows are not kept); the mode events still go to :attr:`events`.
        """
        raw, rows = self._scratch
        if self._step is not self._filter.step:  # the compiled entry point, found at the first call
            self._step(self._buffer, self._par, t, gyro, accel, mag, mag_new, ias, throttle, sideslip, gps_code,
                       gps_vel, force_mode, raw, rows)
            self._keep_event(raw)
            return raw
        arguments = (t, gyro, accel, mag, mag_new, ias, throttle, sideslip, gps_code, gps_vel, force_mode)
        raw, _ = self._step_into(arguments, self._scratch)
        return raw

    def _step_into(self, arguments: tuple[Any, ...], into: tuple[FloatArray, FloatArray] | None
                   ) -> tuple[FloatArray, FloatArray]:
        raw, rows = _run_step(self._step, self._buffer, self._par, arguments, self.backend == "numba", into)
        if self._step is self._filter.step and self.backend == "numba":
            self._step = _compiled_entry(self._filter.step, (self._buffer, self._par, *arguments, raw, rows))
        self._keep_event(raw)
        return raw, rows

    def _keep_event(self, raw: FloatArray) -> None:
        """Add the step's mode switch (``raw``'s event slots, NaN when none) to :attr:`events`."""
        if not math.isnan(raw[st.O_EVENT]):
            self.events.append(event_tuple(raw[None, st.O_EVENT:st.O_EVENT + 4])[0])

    def _advance(self, arguments: tuple[Any, ...]) -> StepOutput:
        raw, rows = self._step_into(arguments, None)
        return StepOutput(float(arguments[0]), raw, rows, self._par.mekf)
