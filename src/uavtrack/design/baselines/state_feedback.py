"""State-feedback laws shared by the FF, integral FF, Simple LQ and LQ servo baselines.

``u = -K x^ + K_ref r[k+1]`` (static), optionally with a roll-error integrator
``x_I[k+1] = x_I[k] + dt (phi[k] - phi_ref[k])`` and ``u = -K x^ - K_I x_I + K_ref r[k+1]``; the
integrator is frozen in a sample where a command saturates (conditional-integration anti-windup).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..._types import ComplexArray, FloatArray
from ..._validation import readonly
from ...errors import InvalidValueError
from ...models.linear import LinearSystem
from ..controller import ModelBasedController, StateReconstruction
from ..json_values import GainsJson
from ..result import no_estimator

TRACKED_ROLL = 0
"""Index of ``phi`` among the tracked outputs ``[phi, r_bar]`` (and in the references)."""


@dataclass(frozen=True, eq=False)
class StateFeedbackDesign(GainsJson):
    """A designed state-feedback baseline: gains, the design model and diagnostics.

    ``K_I`` is ``(m, 1)`` for the designs with a roll-error integrator and ``(m, 0)`` otherwise.
    """

    name: str
    system: LinearSystem
    K: FloatArray
    K_I: FloatArray
    K_ref: FloatArray
    closed_loop_eigenvalues: ComplexArray
    extras: dict[str, FloatArray]
    """Design-specific matrices (``K_x1``, ``N_x``, ``N_u``, weights...) reported with the gains."""

    @property
    def integral(self) -> bool:
        """True when the law integrates the roll error."""
        return self.K_I.shape[1] > 0

    def gains(self) -> dict[str, FloatArray]:
        """Every gain and design matrix by name (for JSON)."""
        return {"K_x": self.K, "K_I": self.K_I, "K_ref": self.K_ref, **self.extras}


    def controller(self, measured: tuple[int, ...] | None = None, input_limits: ArrayLike | None = None,
                   name: str | None = None, estimator: None = None) -> StateFeedbackController:
        """This design on the controller protocol (reconstructing the unmeasured design states; no ``estimator``)."""
        no_estimator(self.name if name is None else name, estimator)
        indices = tuple(range(self.system.n)) if measured is None else tuple(measured)
        limits = None if input_limits is None else np.asarray(input_limits, dtype=float)
        return StateFeedbackController(self, StateReconstruction(self.system.A, self.system.B, indices), limits,
                                       self.name if name is None else name)


class StateFeedbackController(ModelBasedController):
    """``u = -K x^ - K_I x_I + K_ref r[k+1]``; memory ``[Padé, washout, (x_I)]``."""

    def __init__(self, design: StateFeedbackDesign, reconstruction: StateReconstruction,
                 input_limits: FloatArray | None, name: str) -> None:
        super().__init__(reconstruction, input_limits, name)
        self.design = design
        self.extra_dim = self.extra_states = design.K_I.shape[1]
        self.extra_description = "1 roll-error integrator" if self.extra_states else ""
        self._dt = float(design.system.dt or 0.0)
        self._roll_row = design.system.C[TRACKED_ROLL]

    def law(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray) -> FloatArray:
        """The static law plus the integral term."""
        d = self.design
        return -x_hat @ d.K.T - extra @ d.K_I.T + ref_next @ d.K_ref.T

    def update_extra(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray,
                     demand: FloatArray, u: FloatArray) -> FloatArray:
        """Integrate the roll error unless a command saturated in this sample."""
        if not self.design.integral:
            return extra
        error = x_hat @ self._roll_row - ref_now[..., TRACKED_ROLL]
        free = np.all(demand == u, axis=-1)
        return extra + np.where(free, self._dt * error, 0.0)[..., None]


def closed_loop(system: LinearSystem, K: FloatArray, K_I: FloatArray) -> FloatArray:
    """State matrix of the design model with the law (augmented by the integrator when present)."""
    A, B = system.A, system.B
    if K_I.shape[1] == 0:
        return A - B @ K
    dt = float(system.dt or 0.0)
    top = np.hstack([A - B @ K, -B @ K_I])
    bottom = np.hstack([dt * system.C[TRACKED_ROLL][None, :], np.ones((1, 1))])
    return np.vstack([top, bottom])


def roll_integrator_augmented(system: LinearSystem, Phi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``[[Phi, 0], [dt c_phi, 1]]`` and ``[B; 0]``: the state matrix with the roll-error integrator."""
    n, m = system.n, system.m
    dt = float(system.dt or 0.0)
    A_a = np.block([[Phi, np.zeros((n, 1))], [dt * system.C[TRACKED_ROLL][None, :], np.ones((1, 1))]])
    return A_a, np.vstack([system.B, np.zeros((1, m))])


def finish(name: str, system: LinearSystem, K: FloatArray, K_I: FloatArray, K_ref: FloatArray,
           extras: dict[str, FloatArray]) -> StateFeedbackDesign:
    """Check closed-loop stability on the design model and freeze the result."""
    eigenvalues = np.linalg.eigvals(closed_loop(system, K, K_I))
    radius = float(np.max(np.abs(eigenvalues)))
    if radius >= 1.0:
        raise InvalidValueError(
            f"{name}: the designed loop is not stable on the design model (spectral radius {radius:.6g}); "
            "move the poles inside the unit circle or change the weights"
        )
    return StateFeedbackDesign(name=name, system=system, K=readonly(K), K_I=readonly(K_I), K_ref=readonly(K_ref),
                               closed_loop_eigenvalues=readonly(eigenvalues),
                               extras={k: readonly(np.atleast_2d(v)) for k, v in extras.items()})


def require_discrete(name: str, system: LinearSystem) -> None:
    """Raise unless ``system`` is a discrete :class:`LinearSystem` with tracked outputs ``[phi, ...]``."""
    if not isinstance(system, LinearSystem):
        raise InvalidValueError(f"{name}: system must be a LinearSystem; got {type(system).__name__}")
    if not system.is_discrete:
        raise InvalidValueError(f"{name}: system must be discrete (dt set); use system.discretize(dt)")
