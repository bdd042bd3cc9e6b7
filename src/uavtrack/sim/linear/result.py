"""``SimulationResult``: the arrays of one (or a batch of) closed-loop simulation(s)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..._types import FloatArray
from ...status import RunStatus

STATUS_OK = RunStatus.OK
"""Alias of :attr:`uavtrack.status.RunStatus.OK` (kept for old imports)."""
STATUS_DIVERGED = RunStatus.DIVERGED
"""Alias of :attr:`uavtrack.status.RunStatus.DIVERGED` (kept for old imports)."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Trajectories of a closed-loop run; a batch adds a leading axis ``N`` to every array.

    Attributes
    ----------
    t : (T,)
        Sample times [s].
    x : ([N,] T, n)
        Plant states (``NaN`` after a divergence).
    y : ([N,] T, p)
        Measurements seen by the controller.
    u : ([N,] T, m)
        Commands sent (after saturation), before the input delay.
    saturated : ([N,] T, m)
        Where the controller's demand exceeded the limits.
    ref : (T, r)
        Reference sequence.
    d : (T, q)
        Disturbance sequence.
    status : RunStatus or ([N],) array of str
        :attr:`~uavtrack.status.RunStatus.OK` (``"ok"``) or :attr:`~uavtrack.status.RunStatus.DIVERGED`
        (``"diverged"``); a batch holds the same strings.
    reason : str or ([N],) array of str
        Why the run ended early (empty when ``ok``).
    output_names : tuple of str
        Names of the measured outputs.
    """

    t: FloatArray
    x: FloatArray
    y: FloatArray
    u: FloatArray
    saturated: NDArray[np.bool_]
    ref: FloatArray
    d: FloatArray
    status: RunStatus | NDArray[np.str_]
    reason: str | NDArray[np.str_]
    output_names: tuple[str, ...]

    def output(self, name: str) -> FloatArray:
        """Measured output ``name`` as ``([N,] T)``."""
        return self.y[..., self.output_names.index(name)]

    @property
    def ok(self) -> bool | NDArray[np.bool_]:
        """True where the run finished without diverging."""
        return np.asarray(self.status) == STATUS_OK if np.ndim(self.status) else self.status == STATUS_OK

    def plot(self, title: str = "") -> object:
        """Forward to :func:`uavtrack.reporting.plots.plot_simulation` (returns the figure)."""
        from ...reporting.plots import plot_simulation

        return plot_simulation(self, title=title)
