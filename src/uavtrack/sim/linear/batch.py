"""``PlantBatch``: N truth plants with different matrices, stacked along a leading axis."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ..._validation import readonly
from ...errors import DimensionError, InvalidValueError
from ...models.plant import SampledPlant


@dataclass(frozen=True, eq=False)
class PlantBatch:
    """Stacked plant matrices ``A (N, n, n)``, ``B (N, n, m)``, ``G (N, n, q)``, ``C (N, p, n)``.

    All members share the sample time, the integer input delay and the input limits.
    """

    A: FloatArray
    B: FloatArray
    G: FloatArray
    C: FloatArray
    dt: float
    input_delay: int
    input_limits: FloatArray
    name: str

    @classmethod
    def stack(cls, plants: Sequence[SampledPlant], name: str | None = None) -> PlantBatch:
        """Stack plants that share shapes, sample time, delay and limits."""
        if not plants:
            raise InvalidValueError("plants must hold at least one SampledPlant")
        first = plants[0]
        for index, plant in enumerate(plants[1:], start=1):
            same = (plant.system.A.shape == first.system.A.shape and plant.system.B.shape == first.system.B.shape
                    and plant.system.C.shape == first.system.C.shape and plant.system.G.shape == first.system.G.shape)
            if not same:
                raise DimensionError(f"plants[{index}] has other matrix shapes than plants[0]")
            if plant.dt != first.dt or plant.input_delay != first.input_delay or not np.array_equal(
                    plant.input_limits, first.input_limits):
                raise InvalidValueError(f"plants[{index}] differs from plants[0] in dt, input_delay or input_limits")

        def stacked(attribute: str) -> FloatArray:
            return readonly(np.stack([getattr(p.system, attribute) for p in plants]))

        return cls(A=stacked("A"), B=stacked("B"), G=stacked("G"), C=stacked("C"), dt=first.dt,
                   input_delay=first.input_delay, input_limits=first.input_limits,
                   name=first.name if name is None else name)

    @classmethod
    def single(cls, plant: SampledPlant) -> PlantBatch:
        """A plant as a batch without the leading axis (matrices stay 2-D)."""
        s = plant.system
        return cls(A=s.A, B=s.B, G=s.G, C=s.C, dt=plant.dt, input_delay=plant.input_delay,
                   input_limits=plant.input_limits, name=plant.name)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """``(N,)`` for a stacked batch, ``()`` for a single plant."""
        return tuple(self.A.shape[:-2])
