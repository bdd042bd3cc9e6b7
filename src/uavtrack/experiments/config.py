"""Validated controller configurations (TOML files read with ``tomllib``, checked by pydantic).

One configuration class per controller id; its defaults are the tuned nominal design on the
Ultrastick 25e design model, and a TOML file overrides any field, for example for the LQ tracker::

    Q2_diag = [100.0, 365.0]
    R_diag = [20000.0, 10000.0]

    [prestabilize]
    method = "poles"
    poles = [0.9, 0.85, 0.8, 0.75, 0.7, 0.6, 0.55, 0.5]

Tuning (thesis Section 2.5 rules: shortest settling, overshoot <= 5 %, surfaces inside their
limits on the "thesis" truth plant): each class lists its ``TUNABLE`` parameters, which
``uavtrack tune CONTROLLER`` searches (see :mod:`uavtrack.experiments.tuning`); the defaults
below were produced by the command named next to them.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Any, ClassVar, Literal, cast

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .._types import FloatArray
from ..design import (
    LQTracker,
    NoPrestabilization,
    PolePlacement,
    Prestabilization,
    PrestabilizeLQR,
    design_lq_tracker,
)
from ..design.baselines.disturbance import with_udeb
from ..design.baselines.ff import design_ff, design_integral_ff
from ..design.baselines.hinf import DEFAULT_WD_SHAPE as HINF_DEFAULT_WD_SHAPE
from ..design.baselines.hinf import DEFAULT_WEIGHTS as HINF_DEFAULT_WEIGHTS
from ..design.baselines.hinf import DEFAULT_WN as HINF_DEFAULT_WN
from ..design.baselines.hinf import DEFAULT_WN_D as HINF_DEFAULT_WN_D
from ..design.baselines.hinf import DEFAULT_WU as HINF_DEFAULT_WU
from ..design.baselines.hinf import DISTURBANCE_DEFAULT_WEIGHTS as HINF_DISTURBANCE_WEIGHTS
from ..design.baselines.hinf import design_hinf, design_hinf_disturbance
from ..design.baselines.lq_baselines import design_lq_servo, design_simple_lq
from ..design.baselines.mpc import DEFAULT_Q as MPC_DEFAULT_Q
from ..design.baselines.mpc import DEFAULT_R as MPC_DEFAULT_R
from ..design.baselines.mpc import DEFAULT_S as MPC_DEFAULT_S
from ..design.baselines.mpc import design_mpc, design_mpc_disturbance
from ..design.baselines.pid import UMN_YAW_DAMPER, PIDDesign, design_pid
from ..design.controller import Controller
from ..design.minimax import MinimaxTracker, design_minimax_tracker
from ..design.result import DesignResult
from ..errors import InvalidValueError, UavtrackError
from ..estimation.inversion_ude import design_inversion_ude
from ..models.aircraft_file import PACKAGED_MODELS, load_aircraft_model, packaged_model_text
from ..models.aircraft_model import AircraftModel
from ..models.linear import LinearSystem
from ..models.plant import SampledPlant
from ..models.ultrastick import (
    INPUT_DELAY_STEPS,
    INPUT_LIMITS,
    PARAMETER_SETS,
    SAMPLE_TIME,
    design_model,
    lateral_model,
    truth_plant,
)

MEASURED_STATES = (0, 1, 2)
"""The design-model states a lateral controller measures: ``p, r, phi``."""

DEFAULT_MODEL = "NOMINAL"
"""The aircraft model of a configuration that names none (the packaged Ultrastick 25e nominal model)."""


@cache
def _packaged_sha256(name: str) -> str:
    """The sha256 of a packaged model's file (package data: read once)."""
    return hashlib.sha256(packaged_model_text(name).encode("utf-8")).hexdigest()


@cache
def _packaged_aircraft(name: str) -> AircraftModel:
    return load_aircraft_model(name)


@lru_cache(maxsize=32)
def _file_aircraft(path: str, sha256: str) -> AircraftModel:
    del sha256  # part of the cache key: an edited file is read again
    return load_aircraft_model(Path(path))


def _file_bytes(source: str) -> bytes:
    try:
        return Path(source).read_bytes()
    except FileNotFoundError as exc:
        raise InvalidValueError(f"model: file {source} does not exist") from exc
    except OSError as exc:
        raise InvalidValueError(f"model: file {source} cannot be read: {exc.strerror or exc}") from exc


def aircraft_model(source: str) -> AircraftModel:
    """The aircraft model a configuration's ``parameters`` names: a packaged name (exact case) or a ``.toml`` file.

    Packaged models are read once; a file is read again when its bytes change.
    """
    if source in PACKAGED_MODELS:
        return _packaged_aircraft(source)
    return _file_aircraft(source, _model_sha256(source))


def _model_sha256(source: str) -> str:
    """The sha256 of a model's file: the packaged file for a packaged name, else the file's bytes."""
    if source in PACKAGED_MODELS:
        return _packaged_sha256(source)
    return hashlib.sha256(_file_bytes(source)).hexdigest()


def model_source(model: str | Path) -> str:
    """The ``parameters`` value of a ``--model`` option: a packaged name (any case, returned upper case) or a file.

    A file whose bytes are those of a packaged model's file is that model (so ``--model`` with a copy of the
    NOMINAL file is the default, with byte-identical outputs); another file is returned as its absolute path,
    after it has been loaded and checked. Raises the loader's one-line errors.

    Examples
    --------
    >>> model_source("mod1")
    'MOD1'
    """
    text = str(model)
    if text.upper() in PACKAGED_MODELS:
        return text.upper()
    if not text.endswith(".toml") and not Path(text).exists():
        raise InvalidValueError(f"--model: expected one of {', '.join(PACKAGED_MODELS)} or a model file (.toml); "
                                f"got {text!r}")
    digest = _model_sha256(text)
    for name in PACKAGED_MODELS:
        if digest == _packaged_sha256(name):
            return name
    path = str(Path(text).resolve())
    _file_aircraft(path, digest)  # checked now, before any folder or design
    return path


def model_record(source: str) -> dict[str, Any] | None:
    """What ``meta.json`` records of a configuration's model: ``None`` for the default, else name, source, sha256.

    ``source`` is the ``parameters`` value; ``sha256`` is that of the model file's bytes (the packaged file for a
    packaged name).
    """
    if source == DEFAULT_MODEL:
        return None
    digest = _model_sha256(source)
    aircraft = _packaged_aircraft(source) if source in PACKAGED_MODELS else _file_aircraft(source, digest)
    return {"name": aircraft.name, "source": source, "sha256": digest}


def on_model(settings: ControllerConfig, model: str | Path | None) -> ControllerConfig:
    """``settings`` on the model of a ``--model`` option (:func:`model_source`); unchanged without one."""
    if model is None:
        return settings
    source = model_source(model)
    return settings if source == settings.parameters else settings.with_model(source)


def model_label(settings: ControllerConfig) -> str:
    """How outputs name the model: the packaged name, or ``NAME (file FILE)`` for a model file."""
    if settings.parameters in PACKAGED_MODELS:
        return settings.parameters
    return f"{settings.aircraft().name} (file {Path(settings.parameters).name})"


def is_ultrastick(source: str) -> bool:
    """Whether a ``parameters`` value is one of the packaged Ultrastick 25e models (JSBSim flies only those)."""
    return source in PACKAGED_MODELS


@dataclass(frozen=True)
class Tunable:
    """A parameter the tuner may change: ``field`` (a dotted path into the configuration, with
    ``index`` into a list field), and its kind.

    ``positive`` parameters are searched on a log scale, ``pole`` parameters (in ``(0, 1)``) on a
    logit scale.
    """

    field: str
    index: int | None
    kind: Literal["positive", "pole"]

    @property
    def label(self) -> str:
        """``field`` or ``field[index]``."""
        return self.field if self.index is None else f"{self.field}[{self.index}]"


class PrestabilizationConfig(BaseModel):
    """How ``K_x1`` is found: ``lqr`` (weights ``Q_diag``, ``R_diag``), ``poles`` or ``none``."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    method: Literal["lqr", "poles", "none"] = "lqr"
    Q_diag: list[float] = Field(default_factory=lambda: [1.0] * 8)
    R_diag: list[float] = Field(default_factory=lambda: [1.0, 1.0])
    poles: list[float] | None = None

    def to_spec(self) -> Prestabilization:
        """The design-layer object."""
        if self.method == "lqr":
            return PrestabilizeLQR(Q=np.diag(self.Q_diag), R=np.diag(self.R_diag))
        if self.method == "poles":
            if self.poles is None:
                raise InvalidValueError("prestabilize.poles is required when prestabilize.method = 'poles'")
            return PolePlacement(poles=tuple(self.poles))
        return NoPrestabilization()


class ControllerConfig(BaseModel):
    """Common part: the aircraft model and the sample time of the design model.

    ``parameters`` names the aircraft model: a packaged one (``NOMINAL``, ``MOD1``, ``MOD2``, ``MOD3``, in
    capitals) or a model file (a path ending in ``.toml``, relative to the current folder). The designs use its
    derivatives, delay, washout, disturbance matrix and surface limits, and the truth plants of ``compare`` and
    ``tune`` are built from it. ``dt`` defaults to the model's sample time.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    controller_id: ClassVar[str] = ""
    TUNABLE: ClassVar[tuple[Tunable, ...]] = ()
    parameters: str = DEFAULT_MODEL
    dt: float = SAMPLE_TIME

    @model_validator(mode="before")
    @classmethod
    def _model_sample_time(cls, data: Any) -> Any:
        """Without ``dt``, a model file's sample time (the packaged models' is the default)."""
        if isinstance(data, dict) and "dt" not in data:
            source = data.get("parameters")
            if isinstance(source, str) and source not in PACKAGED_MODELS and source.endswith(".toml"):
                try:
                    return {**data, "dt": aircraft_model(source).sample_time}
                except (UavtrackError, np.linalg.LinAlgError):
                    return data  # reported by the field's own check
        return data

    @field_validator("parameters")
    @classmethod
    def _known_model(cls, value: str) -> str:
        if value in PACKAGED_MODELS:
            return value
        if not value.endswith(".toml"):
            raise ValueError(f"expected one of {', '.join(PACKAGED_MODELS)} or a model file (.toml), found {value!r}")
        try:
            aircraft_model(value)
        except (UavtrackError, np.linalg.LinAlgError) as exc:
            raise ValueError(str(exc).splitlines()[0]) from exc
        return value

    def aircraft(self) -> AircraftModel:
        """The configured aircraft model (loaded and checked)."""
        return aircraft_model(self.parameters)

    def _custom(self) -> AircraftModel | None:
        """The aircraft model when it is not the default (the default keeps the package's constants)."""
        return None if self.parameters == DEFAULT_MODEL else self.aircraft()

    def input_limits(self) -> FloatArray:
        """``[delta_a, delta_r]`` saturation limits [rad] of the model."""
        aircraft = self._custom()
        return INPUT_LIMITS if aircraft is None else aircraft.actuator.input_limits

    def input_delay_steps(self) -> int:
        """The model's input delay in whole samples of ``dt``."""
        aircraft = self._custom()
        return INPUT_DELAY_STEPS if aircraft is None else int(round(aircraft.input_delay / self.dt))

    def lateral(self) -> LinearSystem:
        """The continuous 3-state model ``[p, r, phi]`` of the model."""
        aircraft = self._custom()
        return lateral_model(PARAMETER_SETS[self.parameters]) if aircraft is None else aircraft.lateral_model()

    def truth_plant(self, kind: str) -> SampledPlant:
        """The truth plant ``kind`` (``design``, ``thesis``, ``sideslip``) of the model.

        ``sideslip`` needs the model's 4-state form: :class:`InvalidValueError` when it has none.
        """
        aircraft = self._custom()
        return truth_plant(kind) if aircraft is None else aircraft.truth_plant(kind)

    def model_record(self) -> dict[str, Any] | None:
        """``meta.json``'s record of the model (:func:`model_record`): ``None`` for the default."""
        return model_record(self.parameters)

    def with_model(self, source: str) -> ControllerConfig:
        """This configuration on another model (``source`` as from :func:`model_source`); ``dt`` follows the
        model unless the configuration set it."""
        data = self.to_json()
        data["parameters"] = source
        if "dt" not in self.model_fields_set:
            data.pop("dt")
        return type(self).model_validate(data)

    def model(self) -> LinearSystem:
        """The 8-state design model of the configured aircraft model."""
        aircraft = self._custom()
        if aircraft is None:
            return design_model(PARAMETER_SETS[self.parameters], self.dt)
        return design_model(aircraft.parameters, self.dt, aircraft.input_delay, washout=aircraft.washout_corner,
                            disturbance=aircraft.disturbance_matrix)

    def design(self) -> Any:
        """The design result: gains and diagnostics on :class:`~uavtrack.design.result.DesignResult`.

        Typed ``Any`` here so that callers that know the controller id may read the result's own fields
        (``K_x`` of the LQ tracker); every subclass returns a :class:`~uavtrack.design.result.DesignResult`.
        """
        raise InvalidValueError(f"{type(self).__name__} does not define a design")

    def build(self, design: DesignResult) -> Controller:
        """The design on the controller protocol, measuring ``p, r, phi``, saturating at the limits."""
        return design.controller(measured=MEASURED_STATES, input_limits=self.input_limits(), name=self.controller_id)

    def controller(self) -> Controller:
        """Design and build."""
        return self.build(self.design())

    def disturbance_controller(self) -> Controller:
        """The variant flown in the disturbance runs (thesis Chapter 3); by default the same controller."""
        return self.controller()

    def to_json(self) -> dict[str, Any]:
        """The configuration as plain JSON types: what ``meta.json`` and the tuned TOML file record.

        ``type(config).model_validate(config.to_json())`` rebuilds an equal configuration.

        Returns
        -------
        dict of str to JSON values
            Every field by name (numbers, strings, lists, ``None``; ``prestabilize`` a nested mapping).

        Examples
        --------
        >>> import json
        >>> from uavtrack.experiments.config import CONFIGS
        >>> config = CONFIGS["pid"]()
        >>> data = config.to_json()
        >>> data["parameters"], json.loads(json.dumps(data)) == data
        ('NOMINAL', True)
        >>> type(config).model_validate(data) == config
        True
        """
        return self.model_dump(mode="json")

    def summary(self) -> str:
        """The tuned parameters in one line, 4 significant digits (for reports; files keep all digits)."""
        return ", ".join(f"{name} = {_short(value)}" for name, value in self.to_json().items()
                         if name not in ("parameters", "dt"))


def _short(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_short(v)}" for k, v in value.items() if v is not None) + "}"
    return str(value)


# The tuned nominal designs, as printed by the tuner (it stops on the 90 % command margin, where
# rounding can cross it). The LQ tracker's first start point came from a seeded random search from
# the Bryson weights of the thesis' Section 2.5 tuning rules; `uavtrack tune lq-tracker --budget 500`
# refined it (the last run from the previous defaults, after the F^+ rank fix).
NOMINAL_Q1_DIAG = (0.002557465938487505, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""Roll-rate weight (the other states are seen through ``C_r`` or left free)."""
NOMINAL_Q2_DIAG = (8.380245254982361, 0.09265905562557585)
"""Weights of the roll error and of the washed-out yaw rate."""
NOMINAL_R_DIAG = (7382.518224141695, 129.57164806280636)
"""Aileron and rudder weights."""
NOMINAL_PRESTABILIZING_POLES = (0.218, 0.36570881651927856, 0.451, 0.49, 0.55, 0.56, 0.7875762932240554, 0.86)
"""Real eigenvalues of ``A - B K_x1`` of the LQ tracker."""

_POLE_COUNT = 8


class UDEBVariant:
    """Mixin: the disturbance runs add the UDEB estimate-and-cancel loop (thesis Chapter 3)."""

    controller_id: ClassVar[str]

    def disturbance_controller(self) -> Controller:
        """The tuned controller wrapped with the UDEB (3-state model, known delay, 0.32 s low-pass)."""
        config = cast(ControllerConfig, self)
        aircraft = config._custom()
        if aircraft is None:
            return with_udeb(config.controller(), name=self.controller_id)
        return with_udeb(config.controller(), params=aircraft.parameters, dt=config.dt,
                         input_delay=config.input_delay_steps(), input_limits=config.input_limits(),
                         name=self.controller_id)


def _pole_tunables(field: str, count: int) -> tuple[Tunable, ...]:
    return tuple(Tunable(field, i, "pole") for i in range(count))


class LQTrackerConfig(ControllerConfig):
    """``lq-tracker``: diagonal weights on the 8-state model (``[p, r, phi, Padé x4, washout]``;
    tracked ``[phi, r_bar]``; inputs ``[delta_a, delta_r]``, rad units)."""

    controller_id: ClassVar[str] = "lq-tracker"
    TUNABLE: ClassVar[tuple[Tunable, ...]] = (
        Tunable("Q1_diag", 0, "positive"), Tunable("Q2_diag", 0, "positive"), Tunable("Q2_diag", 1, "positive"),
        Tunable("R_diag", 0, "positive"), Tunable("R_diag", 1, "positive"),
        *_pole_tunables("prestabilize.poles", _POLE_COUNT),
    )
    Q1_diag: list[float] = Field(default_factory=lambda: list(NOMINAL_Q1_DIAG))
    Q2_diag: list[float] = Field(default_factory=lambda: list(NOMINAL_Q2_DIAG))
    R_diag: list[float] = Field(default_factory=lambda: list(NOMINAL_R_DIAG))
    prestabilize: PrestabilizationConfig = Field(
        default_factory=lambda: PrestabilizationConfig(method="poles", poles=list(NOMINAL_PRESTABILIZING_POLES)))

    def design(self) -> LQTracker:
        """Design the tracker on the configured model."""
        return design_lq_tracker(self.model(), Q1=np.diag(self.Q1_diag), Q2=np.diag(self.Q2_diag),
                                 R=np.diag(self.R_diag), prestabilize=self.prestabilize.to_spec())


FF_PRESTABILIZING_POLES = (0.29, 0.36, 0.44, 0.45, 0.49, 0.55, 0.56, 0.86)
"""Real eigenvalues of ``A - B K_x1`` for FF and integral FF (the LQ tracker's first tuning)."""


class MinimaxConfig(LQTrackerConfig):
    """``minimax``: the LQ tracker's weights, the residual-disturbance weight ``R_d = R_d_scale I`` (4 x 4) and
    ``gamma = gamma_factor x`` the critical gamma; the disturbance estimate comes from the inversion UDE on the
    ``[p, r]`` part of the 3-state model with the 5-sample command buffer and the 0.32 s low-pass.

    ``gamma_factor = 10`` keeps the commands inside 90 % of the limits on the "thesis" plant with the
    disturbance steps (at 2 the rudder peaks at 95 %); the weights are the LQ tracker's.
    """

    controller_id: ClassVar[str] = "minimax"
    R_d_scale: float = 1.0
    gamma_factor: float = 10.0
    gamma: float | None = None

    def design(self) -> MinimaxTracker:  # type: ignore[override]
        """Design the minimax tracker (gamma by bisection unless fixed)."""
        return design_minimax_tracker(self.model(), Q1=np.diag(self.Q1_diag), Q2=np.diag(self.Q2_diag),
                                      R=np.diag(self.R_diag), R_d=self.R_d_scale * np.eye(4),
                                      prestabilize=self.prestabilize.to_spec(), gamma=self.gamma,
                                      gamma_factor=self.gamma_factor)

    def build(self, design: DesignResult) -> Controller:
        """With the inversion UDE on ``p, r`` of the 3-state model, the known delay and the low-pass."""
        aircraft = self.lateral().discretize(self.dt)
        estimator = design_inversion_ude(aircraft, measured=(0, 1), input_delay=self.input_delay_steps())
        return design.controller(estimator=estimator, measured=MEASURED_STATES, input_limits=self.input_limits(),
                                 name=self.controller_id)


def _default_prestabilization() -> PrestabilizationConfig:
    return PrestabilizationConfig(method="poles", poles=list(FF_PRESTABILIZING_POLES))


# `uavtrack tune ff --budget 500` from poles (0.85, 0.8, 0.75, 0.7, 0.6, 0.5, 0.4, 0.3)
FF_POLES = (0.8471895319239731, 0.845589954844029, 0.6651420825853168, 0.5121506794334232, 0.4268940147127879,
            0.3318122278318339, 0.27404113947114245, 0.1754768837792279)
# `uavtrack tune integral-ff --budget 500` from poles (0.95, 0.9, 0.85, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3)
INTEGRAL_FF_POLES = (0.95, 0.8, 0.7970511872142725, 0.7378069335313201, 0.6799353203713443, 0.5905036581032659,
                     0.3, 0.29877772860909413, 0.14118710213780658)


class FFConfig(UDEBVariant, ControllerConfig):
    """``ff``: real poles of ``Phi - B K_x2`` on the pre-stabilized model."""

    controller_id: ClassVar[str] = "ff"
    TUNABLE: ClassVar[tuple[Tunable, ...]] = _pole_tunables("poles", _POLE_COUNT)
    poles: list[float] = Field(default_factory=lambda: list(FF_POLES))
    prestabilize: PrestabilizationConfig = Field(default_factory=_default_prestabilization)

    def design(self) -> DesignResult:
        """Design FF."""
        return design_ff(self.model(), prestabilize=self.prestabilize.to_spec(), poles=self.poles)


class IntegralFFConfig(UDEBVariant, ControllerConfig):
    """``integral-ff``: ``n + 1`` real poles of the loop with the roll-error integrator."""

    controller_id: ClassVar[str] = "integral-ff"
    TUNABLE: ClassVar[tuple[Tunable, ...]] = _pole_tunables("poles", _POLE_COUNT + 1)
    poles: list[float] = Field(default_factory=lambda: list(INTEGRAL_FF_POLES))
    prestabilize: PrestabilizationConfig = Field(default_factory=_default_prestabilization)

    def design(self) -> DesignResult:
        """Design integral FF."""
        return design_integral_ff(self.model(), prestabilize=self.prestabilize.to_spec(), poles=self.poles)


class SimpleLQConfig(UDEBVariant, ControllerConfig):
    """``simple-lq``: weights of ``p``, ``phi``, ``r_bar`` and the inputs (Bryson start: 60 deg/s,
    10 deg, 3 deg/s; 25 deg, 10 deg)."""

    controller_id: ClassVar[str] = "simple-lq"
    TUNABLE: ClassVar[tuple[Tunable, ...]] = (
        Tunable("w_p", None, "positive"), Tunable("w_phi", None, "positive"), Tunable("w_rbar", None, "positive"),
        Tunable("R_diag", 0, "positive"), Tunable("R_diag", 1, "positive"))
    # `uavtrack tune simple-lq --budget 300` from w_p, w_phi, w_rbar = Bryson(60 deg/s, 10 deg, 3 deg/s),
    # R = (100 Bryson(25 deg), 10 Bryson(10 deg))
    w_p: float = 1.02e-4
    w_phi: float = 87.9
    w_rbar: float = 5500.0
    R_diag: list[float] = Field(default_factory=lambda: [525.0, 0.603])

    def design(self) -> DesignResult:
        """Design Simple LQ."""
        return design_simple_lq(self.model(), w_p=self.w_p, w_phi=self.w_phi, w_rbar=self.w_rbar,
                                R=np.diag(self.R_diag))


class LQServoConfig(UDEBVariant, ControllerConfig):
    """``lq-servo``: weights of ``p``, ``r_bar``, the roll-error integral and the inputs."""

    controller_id: ClassVar[str] = "lq-servo"
    TUNABLE: ClassVar[tuple[Tunable, ...]] = (
        Tunable("w_p", None, "positive"), Tunable("w_rbar", None, "positive"),
        Tunable("w_integral", None, "positive"), Tunable("R_diag", 0, "positive"), Tunable("R_diag", 1, "positive"))
    # `uavtrack tune lq-servo --budget 400` from Bryson(60 deg/s), Bryson(3 deg/s), 100 and the Simple LQ start R
    w_p: float = 1.84
    w_rbar: float = 365.0
    w_integral: float = 100.0
    R_diag: list[float] = Field(default_factory=lambda: [525.0, 103.0])

    def design(self) -> DesignResult:
        """Design the LQ servo."""
        return design_lq_servo(self.model(), w_p=self.w_p, w_rbar=self.w_rbar, w_integral=self.w_integral,
                               R=np.diag(self.R_diag))


class PIDConfig(UDEBVariant, ControllerConfig):
    """``pid``: roll PID gains and the yaw-damper gain (UMN flight-code start values)."""

    controller_id: ClassVar[str] = "pid"
    TUNABLE: ClassVar[tuple[Tunable, ...]] = (
        Tunable("K_p", None, "positive"), Tunable("K_i", None, "positive"), Tunable("K_d", None, "positive"),
        Tunable("yaw_gain", None, "positive"), Tunable("windup_fraction", None, "positive"))
    # The UMN gains (K_p, K_i, K_d) = (0.64, 0.20, 0.07), yaw damper 0.065 s/(s + 2) and the 0.2 anti-windup
    # fraction saturate the aileron on our model and do not settle on the "thesis" plant; the search from
    # them stalls at 11.9 % overshoot. A 48-point grid gave the start (0.25, 0.05, 0.04, windup 0.01), and
    # `uavtrack tune pid --config start.toml` (then again from there, --budget 500) these values: the
    # integrator cap had to shrink from 20 % to 0.5 % of the aileron limit.
    K_p: float = 0.25
    K_i: float = 0.149
    K_d: float = 0.0336
    yaw_gain: float = 0.0384
    yaw_corner: float = UMN_YAW_DAMPER[1]
    windup_fraction: float = 0.00486
    """The integrator freezes when ``|K_i e_I|`` exceeds this fraction of the aileron limit."""

    def design(self) -> PIDDesign:
        """The PID gains."""
        return design_pid(K_p=self.K_p, K_i=self.K_i, K_d=self.K_d, yaw_gain=self.yaw_gain,
                          yaw_corner=self.yaw_corner, dt=self.dt, aileron_limit=float(self.input_limits()[0]),
                          windup_fraction=self.windup_fraction)

    def build(self, design: DesignResult) -> Controller:
        """The PID needs no state reconstruction."""
        return design.controller(input_limits=self.input_limits(), name=self.controller_id)


class MPCConfig(ControllerConfig):
    """``mpc``: diagonal weights of the ``[p, phi, r_bar]`` errors (``Q_diag``), of the moves (``R_diag``)
    and of the input levels (``S_diag``; the pure move cost leaves an eigenvalue at 1, see
    :mod:`uavtrack.design.baselines.mpc`), horizons ``Hp = Hu = 2``.

    Defaults from a seeded random search, a coordinate search and a grid (the comment above
    ``DEFAULT_Q`` in :mod:`uavtrack.design.baselines.mpc.nominal`).
    """

    controller_id: ClassVar[str] = "mpc"
    TUNABLE: ClassVar[tuple[Tunable, ...]] = (
        *(Tunable("Q_diag", i, "positive") for i in range(3)), *(Tunable("R_diag", i, "positive") for i in range(2)),
        *(Tunable("S_diag", i, "positive") for i in range(2)))
    Q_diag: list[float] = Field(default_factory=lambda: list(MPC_DEFAULT_Q))
    R_diag: list[float] = Field(default_factory=lambda: list(MPC_DEFAULT_R))
    S_diag: list[float] = Field(default_factory=lambda: list(MPC_DEFAULT_S))
    horizon_prediction: int = 2
    horizon_control: int = 2

    def disturbance_controller(self) -> Controller:
        """The variant of the disturbance runs: exact delay states, ``Omega d^`` in the prediction from the UDE and
        input levels weighted about the steady input the estimate needs (its own tuned weights)."""
        aircraft = self.lateral()
        extra = {} if self._custom() is None else {"delay_steps": self.input_delay_steps()}
        design = design_mpc_disturbance(aircraft, dt=self.dt, horizon_prediction=self.horizon_prediction,
                                        horizon_control=self.horizon_control, **extra)
        return design.controller(input_limits=self.input_limits(), name=self.controller_id)

    def design(self) -> DesignResult:
        """Design the static-gain MPC."""
        return design_mpc(self.model(), Q=np.asarray(self.Q_diag), R=np.asarray(self.R_diag),
                          S=np.asarray(self.S_diag), horizon_prediction=self.horizon_prediction,
                          horizon_control=self.horizon_control)


class HinfConfig(ControllerConfig):
    """``hinf``: ideal-model time constant and the H-infinity weights (docs/theory/baseline-controllers.md).

    Defaults tuned by hand on the design model (shortest settling without saturation on the "design"
    and "thesis" plants); gamma by bisection. Needs the ``[robust]`` extra (slycot).
    """

    controller_id: ClassVar[str] = "hinf"
    TUNABLE: ClassVar[tuple[Tunable, ...]] = (
        Tunable("tau", None, "positive"), Tunable("We1_gain", None, "positive"),
        Tunable("We2_gain", None, "positive"), Tunable("Wp", None, "positive"))
    tau: float = HINF_DEFAULT_WEIGHTS["tau"]
    We1_gain: float = HINF_DEFAULT_WEIGHTS["We1_gain"]
    We1_zero: float = HINF_DEFAULT_WEIGHTS["We1_zero"]
    We1_pole: float = HINF_DEFAULT_WEIGHTS["We1_pole"]
    We2_gain: float = HINF_DEFAULT_WEIGHTS["We2_gain"]
    Wp: float = HINF_DEFAULT_WEIGHTS["Wp"]
    Wd: float = HINF_DEFAULT_WEIGHTS["Wd"]
    Wu: list[float] = Field(default_factory=lambda: list(HINF_DEFAULT_WU))
    Wn: list[float] = Field(default_factory=lambda: list(HINF_DEFAULT_WN))
    reduce_to: int | None = 4

    disturbance_We1_zero: float = HINF_DISTURBANCE_WEIGHTS["We1_zero"]
    """Roll-error weight zero [rad/s] of the disturbance variant."""
    Wd_shape: list[float] = Field(default_factory=lambda: list(HINF_DEFAULT_WD_SHAPE))
    """``(gain [N m], corner [rad/s])`` of the torque shaping of the disturbance variant."""
    Wn_d: list[float] = Field(default_factory=lambda: list(HINF_DEFAULT_WN_D))
    """Noise weights of the disturbance estimates fed to the disturbance variant."""

    def design(self) -> DesignResult:
        """Synthesize (raises ImportError without slycot)."""
        return design_hinf(self.model(), tau=self.tau, We1_gain=self.We1_gain, We1_zero=self.We1_zero,
                           We1_pole=self.We1_pole, We2_gain=self.We2_gain, Wp=self.Wp, Wd=self.Wd, Wu=self.Wu,
                           Wn=self.Wn, reduce_to=self.reduce_to)

    def disturbance_controller(self) -> Controller:
        """The variant with the shaped torque input and the UDE estimate as a known input (Chapter 3)."""
        aircraft = self.lateral().discretize(self.dt)
        estimator = design_inversion_ude(aircraft, measured=(0, 1), input_delay=self.input_delay_steps())
        design = design_hinf_disturbance(
            self.model(), Wd_shape=(self.Wd_shape[0], self.Wd_shape[1]), Wn_d=tuple(self.Wn_d), estimator=estimator,
            tau=self.tau,
            We1_gain=self.We1_gain, We1_zero=self.disturbance_We1_zero, We1_pole=self.We1_pole,
            We2_gain=self.We2_gain, Wp=self.Wp, Wu=self.Wu, Wn=self.Wn, Wd=self.Wd, reduce_to=self.reduce_to)
        return design.controller(estimator=estimator, measured=MEASURED_STATES, input_limits=self.input_limits(),
                                 name=self.controller_id)


def __getattr__(name: str) -> dict[str, type[ControllerConfig]]:
    """``CONFIGS`` (controller id -> configuration class) now lives in :mod:`uavtrack.experiments.registry`."""
    if name == "CONFIGS":
        from .registry import CONFIGS

        return CONFIGS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def config_class(controller: str) -> type[ControllerConfig]:
    """The configuration class of a controller id (:data:`uavtrack.experiments.registry.REGISTRY`)."""
    from .registry import entry

    return entry(controller).config


def load_config(controller: str, path: Path | None) -> ControllerConfig:
    """Read a TOML file for ``controller`` (``None``: the defaults). Raises :class:`InvalidValueError`."""
    cls = config_class(controller)
    if path is None:
        return cls()
    try:
        data = tomllib.loads(Path(path).read_text())
    except FileNotFoundError as exc:
        raise InvalidValueError(f"config file {path} does not exist") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidValueError(f"config file {path} cannot be read as UTF-8 text: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InvalidValueError(f"config file {path} is not valid TOML: {exc}") from exc
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg'].removeprefix('Value error, ')}"
                             for e in exc.errors())
        raise InvalidValueError(f"config file {path}: {problems}") from exc


def load_lq_tracker_config(path: Path | None) -> LQTrackerConfig:
    """:func:`load_config` for the LQ tracker."""
    return cast(LQTrackerConfig, load_config("lq-tracker", path))
