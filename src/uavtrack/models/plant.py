"""``SampledPlant``: a discrete truth model with an integer input delay and input limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from .._validation import as_vector, readonly, whole_number
from ..errors import InvalidValueError
from .linear import LinearSystem


@dataclass(frozen=True, eq=False)
class SampledPlant:
    """Truth plant for closed-loop simulation.

    Parameters
    ----------
    system
        Discrete :class:`LinearSystem`; its outputs ``C x`` are what the controller measures
        (``D`` must be zero: a sampled measurement cannot see the input of the same sample).
    input_delay
        Whole samples between a command and its effect on the plant (``u_plant[k] = u[k - delay]``).
    input_limits
        Symmetric saturation ``|u_i| <= input_limits[i]`` applied to every command.
    name
        Plant id used in tables (``design``, ``thesis``, ``sideslip``...).
    """

    system: LinearSystem
    input_delay: int
    input_limits: FloatArray
    name: str

    def __post_init__(self) -> None:
        if not self.system.is_discrete:
            raise InvalidValueError("system must be discrete (dt set); discretize it first")
        if np.any(self.system.D != 0.0):
            raise InvalidValueError("system.D must be zero: the measurement cannot depend on the same-sample input")
        delay = whole_number("input_delay", self.input_delay, minimum=0)
        limits = as_vector("input_limits", self.input_limits, self.system.m, "(one limit per input)")
        if np.any(limits <= 0.0):
            raise InvalidValueError(f"input_limits must be positive; got {limits}")
        object.__setattr__(self, "input_delay", delay)
        object.__setattr__(self, "input_limits", readonly(limits))

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        assert self.system.dt is not None  # guaranteed by __post_init__
        return self.system.dt
