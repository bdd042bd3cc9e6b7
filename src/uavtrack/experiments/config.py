"""Validated design configurations (TOML files read with ``tomllib``, checked by pydantic).

The defaults are the tuned nominal design of the LQ tracker on the Ultrastick 25e design model;
a TOML file overrides any field, for example::

    Q2_diag = [100.0, 365.0]
    R_diag = [20000.0, 10000.0]

    [prestabilize]
    method = "poles"
    poles = [0.9, 0.85, 0.8, 0.75, 0.7, 0.6, 0.55, 0.5]
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..design import (
    LQTracker,
    NoPrestabilization,
    PolePlacement,
    Prestabilization,
    PrestabilizeLQR,
    design_lq_tracker,
)
from ..errors import InvalidValueError
from ..models.ultrastick import PARAMETER_SETS, SAMPLE_TIME, design_model

# The tuned nominal design (thesis Section 2.5 rules: shortest settling, real closed-loop poles,
# overshoot <= 5 %, surfaces inside their limits on the "thesis" truth plant). Found by a seeded
# random search over the diagonal weights and real pre-stabilizing poles, starting from the
# Bryson weights of fixed-wing-model.md section 6, then rounded.
NOMINAL_Q1_DIAG = (5.66, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""Roll-rate weight (the other states are seen through ``C_r`` or left free)."""
NOMINAL_Q2_DIAG = (4.34, 4.76)
"""Weights of the roll error and of the washed-out yaw rate."""
NOMINAL_R_DIAG = (7720.0, 1440.0)
"""Aileron and rudder weights."""
NOMINAL_PRESTABILIZING_POLES = (0.29, 0.36, 0.44, 0.45, 0.49, 0.55, 0.56, 0.86)
"""Real eigenvalues of ``A - B K_x1``."""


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


class LQTrackerConfig(BaseModel):
    """Configuration of ``uavtrack design lq-tracker`` (diagonal weights on the 8-state model).

    States ``[p, r, phi, delta_a_z1, delta_a_z2, delta_r_z1, delta_r_z2, r_washout]``; tracked
    outputs ``[phi, r_bar]``; inputs ``[delta_a, delta_r]`` (weights in rad units).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    parameters: Literal["NOMINAL", "MOD1", "MOD2", "MOD3"] = "NOMINAL"
    dt: float = SAMPLE_TIME
    Q1_diag: list[float] = Field(default_factory=lambda: list(NOMINAL_Q1_DIAG))
    Q2_diag: list[float] = Field(default_factory=lambda: list(NOMINAL_Q2_DIAG))
    R_diag: list[float] = Field(default_factory=lambda: list(NOMINAL_R_DIAG))
    prestabilize: PrestabilizationConfig = Field(
        default_factory=lambda: PrestabilizationConfig(method="poles", poles=list(NOMINAL_PRESTABILIZING_POLES)))

    def design(self) -> LQTracker:
        """Design the tracker on the configured model."""
        model = design_model(PARAMETER_SETS[self.parameters], self.dt)
        return design_lq_tracker(model, Q1=np.diag(self.Q1_diag), Q2=np.diag(self.Q2_diag),
                                 R=np.diag(self.R_diag), prestabilize=self.prestabilize.to_spec())


def load_lq_tracker_config(path: Path | None) -> LQTrackerConfig:
    """Read a TOML file (``None``: the defaults). Raises :class:`InvalidValueError` naming the bad field."""
    if path is None:
        return LQTrackerConfig()
    try:
        data = tomllib.loads(Path(path).read_text())
    except FileNotFoundError as exc:
        raise InvalidValueError(f"config file {path} does not exist") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidValueError(f"config file {path} cannot be read as UTF-8 text: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InvalidValueError(f"config file {path} is not valid TOML: {exc}") from exc
    try:
        return LQTrackerConfig.model_validate(data)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors())
        raise InvalidValueError(f"config file {path}: {problems}") from exc
