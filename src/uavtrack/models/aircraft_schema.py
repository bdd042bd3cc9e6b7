"""The pydantic schema of an aircraft model file, format version 1 (docs/theory/aircraft-models.md).

Every table refuses unknown keys and non-finite numbers; numbers must be TOML numbers (a quoted
``"1.5"`` is refused). The loader :mod:`uavtrack.models.aircraft_file` turns a refused file into a
one-line typed error naming the key, and builds the :class:`~uavtrack.models.aircraft_model.AircraftModel`.
"""

from __future__ import annotations

import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["FORMAT_VERSION", "ModelFile"]

FORMAT_VERSION = 1
"""The only format version this package reads."""

Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class ProvenanceTable(_Table):
    """``[provenance]``: where the numbers come from."""

    source: Annotated[str, Field(min_length=1)]
    citation: Annotated[str, Field(min_length=1)]
    date: datetime.date
    notes: str = ""


class ConventionsTable(_Table):
    """``[conventions]``: the signs of the surfaces in the file (the loader converts to the package's)."""

    aileron: Literal["positive_roll", "negative_roll"]
    rudder: Literal["trailing_edge_left", "trailing_edge_right"]


class TrimTable(_Table):
    """``[trim]``: the flight condition of the linearization."""

    airspeed_mps: Positive


class SamplingTable(_Table):
    """``[sampling]``: the control sample time."""

    sample_time_s: Positive


class DelayTable(_Table):
    """``[delay]``: the input delay (a 2nd-order Padé model in design, whole samples in simulation)."""

    input_delay_s: Positive


class WashoutTable(_Table):
    """``[washout]``: the yaw-rate washout ``s / (s + a)``."""

    corner_rad_s: Positive


class ActuatorTable(_Table):
    """``[actuator]``: surface servo of both inputs, limits and rate limit."""

    order: Literal[1, 2]
    natural_frequency_hz: Positive
    damping: Positive | None = None
    aileron_limit_deg: Annotated[float, Field(gt=0.0, le=90.0)]
    rudder_limit_deg: Annotated[float, Field(gt=0.0, le=90.0)]
    rate_limit_deg_s: Positive | None = None

    @model_validator(mode="after")
    def _damping_with_order(self) -> ActuatorTable:
        if self.order == 2 and self.damping is None:
            raise ValueError("actuator.damping: expected a number > 0 for order = 2, found no value")
        if self.order == 1 and self.damping is not None:
            raise ValueError(f"actuator.damping: expected no value for order = 1, found {self.damping!r}")
        return self


class InertiaTable(_Table):
    """``[disturbance.inertia_kg_m2]``: roll and yaw inertias and the product of inertia [kg m^2]."""

    Ix: Positive
    Iz: Positive
    Ixz: float

    @model_validator(mode="after")
    def _definite(self) -> InertiaTable:
        if self.Ix * self.Iz - self.Ixz**2 <= 0.0:
            raise ValueError(f"disturbance.inertia_kg_m2: expected Ix Iz - Ixz^2 > 0, found "
                             f"{self.Ix * self.Iz - self.Ixz**2!r}")
        return self


class DisturbanceTable(_Table):
    """``[disturbance]``: the ``G`` block for ``[d_L, d_N]``, given directly or by the inertias."""

    inertia_kg_m2: InertiaTable | None = None
    matrix_per_kg_m2: Annotated[list[Annotated[list[float], Field(min_length=2, max_length=2)]],
                                Field(min_length=2, max_length=2)] | None = None

    @model_validator(mode="after")
    def _one_form(self) -> DisturbanceTable:
        if (self.inertia_kg_m2 is None) == (self.matrix_per_kg_m2 is None):
            raise ValueError("disturbance: expected exactly one of inertia_kg_m2 and matrix_per_kg_m2, found "
                             + ("both" if self.inertia_kg_m2 is not None else "neither"))
        return self


class ThreeStateTable(_Table):
    """``[three_state]``: derivatives of ``[p, r, phi]``: ``Lp, Lr, Np, Nr`` [1/s], the control ones [1/s^2]."""

    Lp: float
    Lr: float
    Np: float
    Nr: float
    Lda: float
    Ldr: float
    Nda: float
    Ndr: float


class _FourStateRows(_Table):
    """The ``p'``, ``r'`` and ``phi'`` rows and the inputs shared by both 4-state forms."""

    Lp: float
    Lr: float
    Np: float
    Nr: float
    phi_r: float
    Yda: float
    Ydr: float
    Lda: float
    Ldr: float
    Nda: float
    Ndr: float


class FourStateTable(_FourStateRows):
    """``[four_state]``: ``[v, p, r, phi]``, v in m/s; the ``Y`` keys are the ``v'`` row."""

    Yv: float
    Yp: float
    Yr: float
    Yphi: float
    Lv: float
    Nv: float


class FourStateBetaTable(_FourStateRows):
    """``[four_state_beta]``: ``[beta, p, r, phi]``, beta in rad; the ``Y`` keys are the ``beta'`` row."""

    Ybeta: float
    Yp: float
    Yr: float
    Yphi: float
    Lbeta: float
    Nbeta: float


class UncertaintyTable(_Table):
    """``[uncertainty]``: standard errors, or a covariance of the named 3-state derivatives."""

    standard_errors: dict[str, NonNegative] | None = None
    names: list[str] | None = None
    covariance: list[list[float]] | None = None

    @model_validator(mode="after")
    def _one_form(self) -> UncertaintyTable:
        if self.standard_errors is not None and (self.names is not None or self.covariance is not None):
            raise ValueError("uncertainty: expected standard_errors or names with covariance, found both")
        if self.standard_errors is None and (self.names is None or self.covariance is None):
            raise ValueError("uncertainty: expected standard_errors, or names together with covariance")
        return self


class ModelFile(_Table):
    """A whole model file."""

    format_version: int
    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
    description: str = ""
    provenance: ProvenanceTable
    conventions: ConventionsTable
    trim: TrimTable
    sampling: SamplingTable
    delay: DelayTable
    washout: WashoutTable
    actuator: ActuatorTable
    disturbance: DisturbanceTable
    three_state: ThreeStateTable | None = None
    four_state: FourStateTable | None = None
    four_state_beta: FourStateBetaTable | None = None
    uncertainty: UncertaintyTable | None = None

    @model_validator(mode="after")
    def _forms(self) -> ModelFile:
        if self.format_version != FORMAT_VERSION:
            raise ValueError(f"format_version: expected {FORMAT_VERSION}, found {self.format_version!r}")
        if self.four_state is not None and self.four_state_beta is not None:
            raise ValueError("four_state, four_state_beta: expected at most one 4-state form, found both")
        if self.three_state is None and self.four_state is None and self.four_state_beta is None:
            raise ValueError("three_state: expected [three_state], [four_state] or [four_state_beta], found none")
        return self
