"""Reference and disturbance sequences of a simulation (thesis Fig. 2.3;
docs/theory/ultrastick-model.md, comparison scenario)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ..._validation import as_matrix, positive_scalar, readonly
from ...conventions import DEG
from ...errors import DimensionError


@dataclass(frozen=True, eq=False)
class Scenario:
    """A reference ``(T, r)`` and a disturbance ``(T, q)`` sequence sampled at ``dt``.

    At sample ``k`` a controller sees ``reference[k]`` and ``reference[k + 1]`` (the value for the
    coming step, known in advance); at the last sample the last value is repeated.
    """

    dt: float
    reference: FloatArray
    disturbance: FloatArray
    reference_names: tuple[str, ...]
    name: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", positive_scalar("dt", self.dt))
        reference = as_matrix("reference", self.reference, (None, len(self.reference_names)),
                              f"(T, r) with r = {len(self.reference_names)} references")
        disturbance = as_matrix("disturbance", self.disturbance, (reference.shape[0], None),
                                f"(T, q) with T = {reference.shape[0]} samples")
        if reference.shape[0] < 2:
            raise DimensionError(f"reference must hold at least 2 samples; got {reference.shape[0]}")
        object.__setattr__(self, "reference", readonly(reference))
        object.__setattr__(self, "disturbance", readonly(disturbance))

    @property
    def steps(self) -> int:
        """Number of samples ``T``."""
        return int(self.reference.shape[0])

    @property
    def t(self) -> FloatArray:
        """Sample times ``k dt`` [s]."""
        return np.arange(self.steps) * self.dt

    def index_at(self, time: float) -> int:
        """Sample index of ``time`` [s] (rounded; the last sample for times past the end)."""
        return min(int(round(time / self.dt)), self.steps - 1)


ROLL_STEP_DEG = 20.0
"""Amplitude of the roll doublet [deg]."""
ROLL_DOUBLET_TIMES = (5.0, 32.0)
"""Times [s] of the reference changes to +20 deg and to -20 deg."""
DISTURBANCE_STEPS = (
    (20.0, (0.05, 0.01)),
    (32.0, (0.02, 0.02)),
    (45.0, (-0.10, -0.09)),
)
"""``(time [s], (d_L, d_N) increments [N m])`` of the Chapter 3 disturbance steps."""


def roll_doublet(dt: float = 0.04, duration: float = 50.0, *, disturbances: bool = False) -> Scenario:
    """The thesis' comparison scenario (Fig. 2.3; our reconstruction of its lost numbers).

    Roll reference 0 until 5 s, +20 deg from 5 s, -20 deg from 32 s; filtered yaw-rate reference 0.
    With ``disturbances`` the roll / yaw torque steps at 20, 32 and 45 s are added.
    """
    step = positive_scalar("dt", dt)
    steps = int(round(positive_scalar("duration", duration) / step))
    k = np.arange(steps)
    up, down = (int(round(time / step)) for time in ROLL_DOUBLET_TIMES)
    phi_ref = np.where(k >= up, ROLL_STEP_DEG * DEG, 0.0)
    phi_ref = np.where(k >= down, -ROLL_STEP_DEG * DEG, phi_ref)
    reference = np.column_stack([phi_ref, np.zeros(steps)])
    disturbance = np.zeros((steps, 2))
    if disturbances:
        for time, increments in DISTURBANCE_STEPS:
            disturbance[k >= int(round(time / step))] += increments
    name = "roll-doublet" + ("-disturbed" if disturbances else "")
    return Scenario(step, reference, disturbance, ("phi", "r_bar"), name)
