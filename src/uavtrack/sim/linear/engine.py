"""Discrete closed-loop simulation of a truth plant and a controller (single or batched).

Each sample ``k``: measure ``y[k] = C x[k]``; the controller returns ``u[k]`` from ``y[k]``,
``ref[k]`` and ``ref[k+1]``; ``u[k]`` is saturated and enters the plant ``input_delay`` samples
later: ``x[k+1] = A x[k] + B u[k - delay] + G d[k]`` (zero command before ``t = 0``).

A batch (:class:`PlantBatch` with a leading axis ``N``) runs all members in one vectorized
loop and gives the same result as ``N`` single runs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._types import FloatArray
from ..._validation import as_vector
from ...design.controller import Controller
from ...errors import DimensionError, InvalidValueError
from ...models.plant import SampledPlant
from ...status import RunStatus
from .batch import PlantBatch
from .result import SimulationResult
from .scenario import Scenario

DIVERGENCE_BOUND = 1e6
"""A run is declared diverged when a state's magnitude exceeds this bound."""


def _apply(M: FloatArray, v: FloatArray) -> FloatArray:
    """``M @ v`` over matching leading axes (``M (*b, i, j)``, ``v (*b, j)``)."""
    if M.ndim == 2:
        return v @ M.T
    return np.einsum("...ij,...j->...i", M, v)


def simulate(
    plant: SampledPlant | PlantBatch,
    controller: Controller,
    scenario: Scenario,
    *,
    x0: ArrayLike | None = None,
    output_names: tuple[str, ...] | None = None,
) -> SimulationResult:
    """Simulate the closed loop of ``plant`` and ``controller`` over ``scenario``.

    Parameters
    ----------
    plant : SampledPlant or PlantBatch
        A :class:`~uavtrack.models.plant.SampledPlant` (``A (n, n)``, ``B (n, m)``, ``G (n, q)``,
        ``C (p, n)``, input delay, input limits ``(m,)``) or a :class:`PlantBatch` (the same arrays with
        a leading batch axis, e.g. ``A (N, n, n)``).
    controller : Controller
        Any object on the controller protocol (:class:`~uavtrack.design.controller.Controller`): it maps
        the measurement ``(p,)`` and the references ``(r,)`` at ``k`` and ``k + 1`` to a demand ``(m,)``.
    scenario : Scenario
        Reference ``(T, r)`` and disturbance ``(T, q)`` sequences; its ``dt`` must equal the plant's.
    x0 : array_like (n,) or None
        Initial plant state (default zero), shared by every batch member.
    output_names : tuple of str or None
        Names of the ``p`` measured outputs (default: the plant system's output names, or ``y0..``).

    Returns
    -------
    SimulationResult
        Arrays ``x ([N,] T, n)``, ``y ([N,] T, p)``, ``u ([N,] T, m)``, with the leading axis for a batch.
        A member whose state leaves ``|x| <= DIVERGENCE_BOUND`` or becomes non-finite is stopped
        (``status = "diverged"``).

    Raises
    ------
    InvalidValueError
        The scenario's ``dt`` differs from the plant's.
    DimensionError
        The scenario's disturbance columns do not match the plant's ``q`` disturbance inputs.

    Examples
    --------
    The LQ tracker (thesis Ch. 2) flies the roll doublet (thesis Fig. 2.3) on the Ultrastick design model
    used as the truth plant, which measures ``[p, r, phi]``; the tracker reconstructs its Padé and
    washout states and saturates its command at the surface limits:

    >>> import numpy as np
    >>> from uavtrack.design import PolePlacement, design_lq_tracker
    >>> from uavtrack.models.ultrastick import INPUT_LIMITS, design_model, truth_plant
    >>> from uavtrack.sim import roll_doublet, simulate
    >>> tracker = design_lq_tracker(
    ...     design_model(), Q1=[0.003, 0, 0, 0, 0, 0, 0, 0], Q2=[8.0, 0.1], R=[7000.0, 130.0],
    ...     prestabilize=PolePlacement(poles=(0.22, 0.37, 0.45, 0.49, 0.55, 0.56, 0.79, 0.86)))
    >>> controller = tracker.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS)
    >>> scenario = roll_doublet()  # 50 s at 25 Hz: 0, then +20 deg from 5 s, -20 deg from 32 s
    >>> result = simulate(truth_plant("design"), controller, scenario)
    >>> result.status, result.x.shape, result.y.shape, result.u.shape
    (<RunStatus.OK: 'ok'>, (1250, 8), (1250, 3), (1250, 2))
    >>> error_deg = np.rad2deg(result.output("phi") - scenario.reference[:, 0])
    >>> bool(np.abs(error_deg[-25:]).max() < 0.01)  # the last second: on the -20 deg reference
    True
    >>> round(float(np.rad2deg(result.output("phi")[-1])), 3)
    -20.0
    >>> bool(result.saturated.any())  # the doublet stays inside the +-25 deg / +-10 deg limits
    False
    """
    batch = plant if isinstance(plant, PlantBatch) else PlantBatch.single(plant)
    if isinstance(plant, SampledPlant) and output_names is None:
        output_names = plant.system.output_names
    if abs(scenario.dt - batch.dt) > 1e-12 * batch.dt:
        raise InvalidValueError(f"scenario.dt = {scenario.dt} differs from the plant's dt = {batch.dt}")
    shape = batch.batch_shape
    n, m = batch.A.shape[-1], batch.B.shape[-1]
    p = batch.C.shape[-2]
    if scenario.disturbance.shape[1] != batch.G.shape[-1]:
        raise DimensionError(
            f"scenario.disturbance has {scenario.disturbance.shape[1]} columns but the plant has "
            f"q = {batch.G.shape[-1]} disturbance inputs"
        )
    names = output_names if output_names is not None else tuple(f"y{i}" for i in range(p))
    x = np.zeros((*shape, n)) + (0.0 if x0 is None else as_vector("x0", x0, n, f"(n,) = ({n},)"))
    memory = controller.initial_memory(shape)
    T = scenario.steps
    ref = scenario.reference
    ref_ahead = np.vstack([ref[1:], ref[-1:]])
    delay = batch.input_delay
    pipeline = np.zeros((delay + 1, *shape, m))
    xs = np.empty((T, *shape, n))
    ys = np.empty((T, *shape, p))
    us = np.empty((T, *shape, m))
    sat = np.zeros((T, *shape, m), dtype=bool)
    alive = np.ones(shape, dtype=bool)
    diverged_at = np.full(shape, -1, dtype=int)
    limits = batch.input_limits
    for k in range(T):
        y = _apply(batch.C, x)
        demand, memory = controller.step(memory, y, ref[k], ref_ahead[k])
        u = np.clip(demand, -limits, limits)
        xs[k], ys[k], us[k] = x, y, u
        sat[k] = np.abs(demand) >= limits
        pipeline[k % (delay + 1)] = u
        applied = pipeline[(k + 1) % (delay + 1)] if delay else u
        x = _apply(batch.A, x) + _apply(batch.B, applied) + _apply(batch.G, scenario.disturbance[k])
        bad = ~np.all(np.isfinite(x) & (np.abs(x) <= DIVERGENCE_BOUND), axis=-1) & alive
        if np.any(bad):
            diverged_at = np.where(bad, k + 1, diverged_at)
            alive = alive & ~bad
            x = np.where(bad[..., None], 0.0, x)
            memory = np.where(bad[..., None], 0.0, memory)
    status, reason = _statuses(diverged_at, scenario.dt)
    xs, ys, us = (np.moveaxis(a, 0, len(shape)) for a in (xs, ys, us))
    sat = np.moveaxis(sat, 0, len(shape))  # on its own: a joint unpacking would widen the bool mask's dtype
    for index in np.argwhere(diverged_at >= 0):
        member = tuple(index)
        start = int(diverged_at[member])
        for array in (xs, ys, us):
            array[member][start:] = np.nan
    return SimulationResult(t=scenario.t, x=xs, y=ys, u=us, saturated=sat, ref=np.array(scenario.reference),
                            d=np.array(scenario.disturbance), status=status, reason=reason, output_names=names)


def _statuses(diverged_at: NDArray[np.int_],
              dt: float) -> tuple[RunStatus | NDArray[np.str_], str | NDArray[np.str_]]:
    def describe(k: int) -> tuple[RunStatus, str]:
        if k < 0:
            return RunStatus.OK, ""
        return RunStatus.DIVERGED, f"state left |x| <= {DIVERGENCE_BOUND:g} at t = {k * dt:.2f} s"

    if diverged_at.ndim == 0:
        return describe(int(diverged_at))
    pairs = [describe(int(k)) for k in diverged_at.ravel()]
    status = np.array([s for s, _ in pairs]).reshape(diverged_at.shape)
    reason = np.array([r for _, r in pairs]).reshape(diverged_at.shape)
    return status, reason
