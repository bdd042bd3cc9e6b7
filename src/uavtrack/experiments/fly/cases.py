"""Estimator case names of the fly campaign (thesis Section 4.5; docs/theory/nonlinear-flight.md, sensors).

A case name ``NOISE/BIAS/WIND`` such as ``"N/NB/W"`` says whether the sensors are noisy (N) or not (NN),
whether the gyro has a bias (B) or not (NB) and whether the flight had a steady wind (W) or not (NW).
The sensor models below this layer (:mod:`uavtrack.models.flight.sensors`, :mod:`uavtrack.models.flight.wind`,
:mod:`uavtrack.sim.logs.flight_log`) take the three plain flags; this module parses the names and hands the
flags down (:meth:`EstimatorCase.flags`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ...errors import InvalidValueError
from ...models.flight.sensors import stream_code

__all__ = ["ESTIMATOR_CASES", "EstimatorCase", "parse_case"]

_CASE_TOKENS = (("noise", "NN", "N"), ("bias", "NB", "B"), ("wind", "NW", "W"))


@dataclass(frozen=True)
class EstimatorCase:
    """An estimator test case in the thesis' naming (thesis Section 4.5).

    Attributes
    ----------
    noise : bool
        Sensor noise on (N) or off (NN).
    bias : bool
        Gyro bias on (B) or off (NB).
    wind : bool
        Steady wind on (W) or off (NW).

    Examples
    --------
    >>> case = EstimatorCase(noise=True, bias=False, wind=True)
    >>> case.label, case.code, case.flags()
    ('N/NB/W', 5, {'noise': True, 'bias': False, 'wind': True})
    """

    noise: bool
    bias: bool
    wind: bool

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if not isinstance(value, bool | np.bool_):
                raise InvalidValueError(f"EstimatorCase.{item.name} must be a bool; got {value!r}")
            object.__setattr__(self, item.name, bool(value))

    @property
    def label(self) -> str:
        """The case name ``NOISE/BIAS/WIND``, for example ``"N/NB/W"``."""
        return "/".join(on if getattr(self, name) else off for name, off, on in _CASE_TOKENS)

    @property
    def code(self) -> int:
        """``4·noise + 2·bias + wind``: the first spawn index of the case's noise streams.

        The same number as :func:`uavtrack.models.flight.sensors.stream_code` of :meth:`flags`.
        """
        return stream_code(**self.flags())

    def flags(self) -> dict[str, bool]:
        """The flags ``{"noise": ..., "bias": ..., "wind": ...}`` the sensor models take as keywords."""
        return {"noise": self.noise, "bias": self.bias, "wind": self.wind}

    def __str__(self) -> str:
        return self.label


def parse_case(case: str | EstimatorCase) -> EstimatorCase:
    """Parse a case name ``NOISE/BIAS/WIND`` such as ``"N/NB/W"`` (thesis Section 4.5; ``--case``).

    Parameters
    ----------
    case : str or EstimatorCase
        Three ``/``-separated tokens: ``N`` or ``NN``, then ``B`` or ``NB``, then ``W`` or ``NW``
        (case-insensitive, surrounding blanks ignored). An :class:`EstimatorCase` is returned unchanged.

    Returns
    -------
    EstimatorCase

    Raises
    ------
    InvalidValueError
        Not a string, not three tokens, or a token that is not allowed in its position.

    Examples
    --------
    >>> parse_case(" n / b / nw ")
    EstimatorCase(noise=True, bias=True, wind=False)
    >>> parse_case("N/NB/W").label
    'N/NB/W'
    """
    if isinstance(case, EstimatorCase):
        return case
    if not isinstance(case, str):
        raise InvalidValueError(f"case must be a string NOISE/BIAS/WIND such as 'N/NB/W'; got {case!r}")
    tokens = [token.strip().upper() for token in case.split("/")]
    if len(tokens) != 3:
        raise InvalidValueError(
            f"case must have three '/'-separated parts NOISE/BIAS/WIND such as 'N/NB/W'; got {case!r} "
            f"({len(tokens)} part{'s' if len(tokens) != 1 else ''})"
        )
    flags = {}
    for token, (name, off, on) in zip(tokens, _CASE_TOKENS, strict=True):
        if token not in (on, off):
            raise InvalidValueError(f"case {case!r}: the {name} part must be {on!r} or {off!r}; got {token!r}")
        flags[name] = token == on
    return EstimatorCase(**flags)


ESTIMATOR_CASES: tuple[EstimatorCase, ...] = tuple(
    parse_case(name) for name in ("NN/NB/NW", "NN/NB/W", "N/NB/NW", "N/NB/W", "N/B/NW", "N/B/W")
)
"""The six runs of the synthetic campaign, in the order of docs/theory/attitude-filters.md (synthetic campaign)."""
