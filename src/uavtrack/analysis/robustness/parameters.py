"""Uncertain parameters of the robustness campaigns (docs/theory/robustness-campaign.md, uncertain parameters).

The thesis (P. Bauer, 2013, ch. 5) varies the lateral derivatives, the actuator, the input
delay, for the minimax (MM) tracker the inertias, and the lag of the roll-angle estimate. Each
parameter sits at ``p_nom (1 ± L scale)`` at uncertainty level ``L``; ``Np`` has
``scale = 2`` (its sign is not reliably known and may flip above 50 %), and the estimate lag
``T_e`` is only increased, taking the values ``{0, T_e(L)}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..._types import FloatArray
from ...errors import InvalidValueError
from ...models.ultrastick import (
    ACTUATOR_DAMPING,
    ACTUATOR_NATURAL_FREQUENCY,
    INPUT_DELAY,
    IX,
    IXZ,
    IZ,
    NOMINAL,
)

__all__ = [
    "LQ_PARAMETERS",
    "MM_PARAMETERS",
    "ParameterKind",
    "UncertainParameter",
    "nominal_vector",
    "parameter_index",
]

ParameterKind = Literal["derivative", "actuator", "delay", "inertia", "lag"]
"""What a parameter describes; ``"lag"`` is the estimate lag ``T_e`` (varied as ``{0, T_e(L)}``)."""

_KINDS = ("derivative", "actuator", "delay", "inertia", "lag")


@dataclass(frozen=True)
class UncertainParameter:
    """One uncertain parameter of a campaign (docs/theory/robustness-campaign.md).

    Parameters
    ----------
    name : str
        Parameter name, e.g. ``"Lp"``, ``"T_act"``, ``"Ixz"``, ``"T_e"``.
    nominal : float
        Nominal value in SI units (0 for the lag ``T_e``, which is only increased).
    scale : float
        Multiplier of the level: the parameter is varied by ``± L scale`` (2 for ``Np``).
    unit : str
        Unit of ``nominal`` for reports.
    kind : {"derivative", "actuator", "delay", "inertia", "lag"}
        What the parameter describes. ``"lag"`` parameters take ``T_e(L)`` when their corner bit
        is set and 0 otherwise; all others take ``nominal (1 ± L scale)``.
    keep_sign : bool
        Whether the parameter must keep its sign at every level, so that ``L scale >= 1`` is
        refused (docs/theory/robustness-campaign.md, bad input). True for all parameters of the thesis except ``Np``.
    """

    name: str
    nominal: float
    scale: float
    unit: str
    kind: ParameterKind
    keep_sign: bool = True

    def __post_init__(self) -> None:
        if not self.name:
            raise InvalidValueError("UncertainParameter.name must be a non-empty string")
        if self.kind not in _KINDS:
            raise InvalidValueError(f"kind of {self.name} must be one of {_KINDS}; got {self.kind!r}")
        for field in ("nominal", "scale"):
            try:
                value = float(getattr(self, field))
            except (TypeError, ValueError) as exc:
                raise InvalidValueError(
                    f"{field} of {self.name} must be a number; got {getattr(self, field)!r}"
                ) from exc
            if not np.isfinite(value):
                raise InvalidValueError(f"{field} of {self.name} must be finite; got {value}")
            object.__setattr__(self, field, value)
        if self.scale <= 0.0:
            raise InvalidValueError(f"scale of {self.name} must be positive; got {self.scale}")
        if self.kind == "lag" and self.nominal != 0.0:
            raise InvalidValueError(f"the lag parameter {self.name} must have nominal 0 (it is only increased); "
                                    f"got {self.nominal}")


def _derivative(name: str, unit: str, scale: float = 1.0, keep_sign: bool = True) -> UncertainParameter:
    return UncertainParameter(name, float(getattr(NOMINAL, name)), scale, unit, "derivative", keep_sign)


_DERIVATIVES = (
    _derivative("Lp", "1/s"),
    _derivative("Lr", "1/s"),
    _derivative("Np", "1/s", scale=2.0, keep_sign=False),
    _derivative("Nr", "1/s"),
    _derivative("Lda", "1/s^2"),
    _derivative("Ldr", "1/s^2"),
    _derivative("Nda", "1/s^2"),
    _derivative("Ndr", "1/s^2"),
)
_ACTUATOR_AND_DELAY = (
    UncertainParameter("T_act", 1.0 / ACTUATOR_NATURAL_FREQUENCY, 1.0, "s", "actuator"),
    UncertainParameter("xi_act", ACTUATOR_DAMPING, 1.0, "-", "actuator"),
    UncertainParameter("T_d", INPUT_DELAY, 1.0, "s", "delay"),
)
_INERTIAS = (
    UncertainParameter("Ix", IX, 1.0, "kg m^2", "inertia"),
    UncertainParameter("Ixz", IXZ, 1.0, "kg m^2", "inertia"),
    UncertainParameter("Iz", IZ, 1.0, "kg m^2", "inertia"),
)
_LAG = UncertainParameter("T_e", 0.0, 1.0, "s", "lag")

LQ_PARAMETERS: tuple[UncertainParameter, ...] = (*_DERIVATIVES, *_ACTUATOR_AND_DELAY, _LAG)
"""``p_LQ = [Lp, Lr, Np, Nr, Lda, Ldr, Nda, Ndr, T_act, xi_act, T_d, T_e]`` (n = 12)."""

MM_PARAMETERS: tuple[UncertainParameter, ...] = (*_DERIVATIVES, *_ACTUATOR_AND_DELAY, *_INERTIAS, _LAG)
"""``p_MM = [Lp, …, Ndr, T_act, xi_act, T_d, Ix, Ixz, Iz, T_e]`` (n = 15, thesis order)."""


def nominal_vector(parameters: tuple[UncertainParameter, ...]) -> FloatArray:
    """Nominal values ``(n,)`` of a parameter set (``T_e`` = 0), i.e. the level-0 corner."""
    return np.array([parameter.nominal for parameter in parameters], dtype=float)


def parameter_index(parameters: tuple[UncertainParameter, ...], name: str) -> int:
    """Column of parameter ``name`` in ``parameters`` (raises :class:`InvalidValueError` if absent)."""
    for index, parameter in enumerate(parameters):
        if parameter.name == name:
            return index
    raise InvalidValueError(f"no parameter named {name!r}; known: {tuple(p.name for p in parameters)}")
