"""Batched closed-loop engine of the robustness campaign (thesis Ch. 5, eqs. 5.1-5.5;
docs/theory/robustness-campaign.md: closed loop, stability, simulation, batched engine).

Every corner of a chunk is one member of a :class:`~uavtrack.sim.linear.batch.PlantBatch`; the controller is the
shared nominal design on the controller protocol, so any controller can be campaigned unchanged.

* :func:`closed_loop_matrices` finds ``A_cl`` (and the constant-reference input matrix) of every corner by
  probing the unsaturated one-step map with unit vectors: plant and controller are linear below the
  limits, so the columns are exact to rounding.
* :func:`simulate_corners` runs the saturating loop with measurement noise and the GPS saw on ``φ̂`` and
  streams the metrics (settling, saturation, 2-norms, envelopes): no trajectory is stored unless asked.
  Per-corner products use ``einsum`` (docs/theory/robustness-campaign.md, batched engine). Every 25 samples
  a divergence guard stops corners whose state is non-finite or above ``1e6``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ...design.controller import Controller
from ...errors import DimensionError, InvalidValueError
from ..linear.batch import PlantBatch
from ..linear.scenario import Scenario
from . import kernel as robust_kernel
from .corner_plants import DEFAULT_LAYOUT, CornerLayout
from .linear_form import LinearForm

__all__ = ["CornerRun", "closed_loop_matrices", "reference_matrices", "simulate_corners", "spectral_radii"]

_PROBE = 1e-3
_GUARD_EVERY = 25
_DIVERGENCE_BOUND = 1e6
ENVELOPE_SIGNALS = ("phi", "r", "p", "delta_a", "delta_r")
NORM_SIGNALS = ("e_phi", "r", "p", "delta_a", "delta_r")


def _apply(M: FloatArray, v: FloatArray) -> FloatArray:
    """Per-corner ``M v`` for ``M (N, a, b)`` and ``v (N, ..., b)``."""
    if v.ndim == 2:
        return np.einsum("nij,nj->ni", M, v)
    return np.einsum("nij,nkj->nki", M, v)


def closed_loop_matrices(plants: PlantBatch, controller: Controller) -> tuple[FloatArray, FloatArray]:
    """``A_cl (N, n + n_c, n + n_c)`` and ``B_ref (N, n + n_c, 2)`` of the unsaturated closed loops
    (docs/theory/robustness-campaign.md, closed-loop assembly).

    The joint state is ``z = [x_plant, controller memory]``; ``B_ref`` is the response of one step to a
    constant reference (``r_k = r_{k+1}``), so ``z_ss = (I − A_cl)⁻¹ B_ref r``.
    """
    N, n = plants.A.shape[0], plants.A.shape[-1]
    nc = controller.initial_memory(()).shape[-1]  # the whole memory (the UDE keeps y and a command buffer)
    nz = n + nc
    probe = _PROBE * np.broadcast_to(np.eye(nz), (N, nz, nz)).copy()
    x, memory = probe[..., :n], probe[..., n:]
    zero_ref = np.zeros(2)
    # the controller sees a flat batch of N·nz probes (its memory layout assumes one batch axis)
    y = _apply(plants.C, x).reshape(N * nz, -1)
    u, memory_next = controller.step(np.ascontiguousarray(memory.reshape(N * nz, nc)), y, zero_ref, zero_ref)
    u = u.reshape(N, nz, -1)
    x_next = _apply(plants.A, x) + _apply(plants.B, u)
    columns = np.concatenate([x_next, memory_next.reshape(N, nz, nc)], axis=-1) / _PROBE
    A_cl = np.ascontiguousarray(np.swapaxes(columns, 1, 2))
    B_now, B_next = reference_matrices(plants, controller)
    return A_cl, B_now + B_next


def reference_matrices(plants: PlantBatch, controller: Controller) -> tuple[FloatArray, FloatArray]:
    """Input matrices ``(N, n + n_c, 2)`` of ``r_k`` and of ``r_{k+1}`` in the unsaturated closed loop."""
    N = plants.A.shape[0]
    matrices = []
    for which in range(2):
        columns = []
        for j in range(2):
            probe = np.zeros(2)
            probe[j] = _PROBE
            now, ahead = (probe, np.zeros(2)) if which == 0 else (np.zeros(2), probe)
            u, memory_next = controller.step(controller.initial_memory((N,)), np.zeros((N, plants.C.shape[1])),
                                             now, ahead)
            columns.append(np.concatenate([_apply(plants.B, u), memory_next], axis=-1) / _PROBE)
        matrices.append(np.stack(columns, axis=-1))
    return matrices[0], matrices[1]


def spectral_radii(A_cl: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Spectral radius and dominant eigenvalue of each closed loop (batched ``eigvals``; thesis eq. 5.1)."""
    eigenvalues = np.linalg.eigvals(A_cl)
    index = np.argmax(np.abs(eigenvalues), axis=-1)
    dominant = np.take_along_axis(eigenvalues, index[:, None], axis=-1)[:, 0]
    return np.abs(dominant), dominant


@dataclass(frozen=True)
class CornerRun:
    """Streamed results of :func:`simulate_corners`.

    ``settling (N, 2)`` Ts1, Ts2 in s (inf: not settled); ``saturated (N,)``; ``norms (N, 5)`` 2-norms of
    ``NORM_SIGNALS`` (rad, rad/s); ``diverged (N,)``; ``envelope_min/max (K, 5)`` of ``ENVELOPE_SIGNALS`` over
    the non-diverged corners; ``traces`` the kept trajectories ``{signal: (n_keep, K)}``.
    """

    settling: FloatArray
    saturated: np.ndarray
    norms: FloatArray
    diverged: np.ndarray
    envelope_min: FloatArray
    envelope_max: FloatArray
    traces: dict[str, FloatArray]


def _settling_windows(scenario: Scenario) -> list[tuple[int, int, float]]:
    """``(k_change, k_end, target)`` of the two roll steps of the doublet (thesis Fig. 2.3)."""
    phi_ref = scenario.reference[:, 0]
    changes = np.flatnonzero(np.diff(phi_ref) != 0) + 1
    ends = [*changes[1:], phi_ref.size][: changes.size]
    return [(int(k), int(e), float(phi_ref[k])) for k, e in zip(changes, ends, strict=True)]


def simulate_corners(
    plants: PlantBatch,
    controller: Controller,
    scenario: Scenario,
    *,
    noise: FloatArray | None = None,
    saw: FloatArray | None = None,
    keep: np.ndarray | None = None,
    band: float = 0.05,
    form: LinearForm | None = None,
    compiled: bool | None = None,
    layout: CornerLayout = DEFAULT_LAYOUT,
) -> CornerRun:
    """Saturating closed-loop runs of every corner with streamed metrics (docs/theory/robustness-campaign.md:
    simulation, batched engine).

    Parameters
    ----------
    noise
        Measurement noise on ``[p, r, φ̂]``: ``(K, 3)`` shared by all corners or ``(N, K, 3)``.
    saw
        The 4 Hz GPS saw on ``φ̂`` ``(K,)`` in rad.
    keep
        Indices of corners whose full trajectories are returned.
    form
        The controller's :class:`~uavtrack.sim.robust.linear_form.LinearForm`: the loop then applies its shared
        matrices with ``einsum`` instead of calling the controller (same result, chunk-size invariant).
    compiled
        Run the fused numba kernel (:mod:`uavtrack.sim.robust.kernel`) instead of the NumPy loop: None uses it
        when numba is installed and the run qualifies (a linear form, no kept traces, measurements
        ``[x_0, x_1, c·x]``); equal to the NumPy loop to rounding.
    layout
        Which plant states are ``phi``, ``r`` and ``p`` (the settling, norm and envelope signals; default the
        Ultrastick 25e's ``[p, r, phi]``); the measured ``phi`` is always the last measurement.
    """
    N = plants.A.shape[0]
    K = scenario.steps
    if noise is not None and (noise.shape[-2:] != (K, 3) or noise.ndim not in (2, 3)
                              or (noise.ndim == 3 and noise.shape[0] != N)):
        raise DimensionError(f"noise: expected shape (K, 3) or (N, K, 3) with N = {N}, K = {K}, found {noise.shape}")
    x = np.zeros((N, plants.A.shape[-1]))
    memory = controller.initial_memory((N,))
    ref = scenario.reference
    ref_next = np.vstack([ref[1:], ref[-1:]])
    limits = np.asarray(plants.input_limits)
    windows = _settling_windows(scenario)
    last_outside = np.full((N, len(windows)), -1, dtype=np.int64)
    sum_squares = np.zeros((N, len(NORM_SIGNALS)))
    saturated = np.zeros(N, dtype=bool)
    alive = np.ones(N, dtype=bool)
    env_min = np.full((K, len(ENVELOPE_SIGNALS)), np.inf)
    env_max = np.full((K, len(ENVELOPE_SIGNALS)), -np.inf)
    keep_index = np.asarray([] if keep is None else keep, dtype=int)
    traces = {name: np.full((keep_index.size, K), np.nan) for name in ENVELOPE_SIGNALS}
    signals = np.empty((N, len(ENVELOPE_SIGNALS)))
    squares = np.empty_like(signals)
    disturbance = np.asarray(scenario.disturbance)
    disturbed = np.any(disturbance != 0.0, axis=1)
    all_alive = True
    n_x, m = plants.A.shape[-1], plants.B.shape[-1]
    step_matrix = np.ascontiguousarray(np.concatenate([plants.A, plants.B], axis=2))  # M = [A | B] (batched engine)
    stacked = np.zeros((N, n_x + m))
    # measurements that are states except the last row (the corner plants: p, r and the lagged φ̂) skip a product
    p_y = plants.C.shape[1]
    direct = bool(np.all(plants.C[:, : p_y - 1, :] == np.eye(p_y - 1, n_x)[None]))
    last_row = np.ascontiguousarray(plants.C[:, -1, :])
    qualifies = form is not None and keep_index.size == 0 and direct and p_y == 3 and m == 2
    if compiled is None:
        compiled = qualifies and robust_kernel.AVAILABLE
    if compiled:
        if not qualifies:
            raise InvalidValueError("compiled=True needs a linear form, no kept traces and the corner plants' "
                                    "measurement structure")
        assert form is not None
        window_array = np.array(windows, dtype=float).reshape(-1, 3)
        states = np.array(layout.signal_states, dtype=np.int64)
        last_outside, saturated, sum_squares, env_min, env_max, alive = robust_kernel.fused_run(
            step_matrix, np.ascontiguousarray(plants.G), last_row, form._command, form._update,  # type: ignore[attr-defined]
            form.D_now, form.D_next, form.B_now, form.B_next, limits.astype(float), np.ascontiguousarray(ref),
            np.ascontiguousarray(ref_next), np.ascontiguousarray(disturbance),
            np.zeros((1, K, 3)) if noise is None else np.ascontiguousarray(noise.reshape(-1, K, 3)),
            np.zeros(K) if saw is None else np.ascontiguousarray(saw), window_array, float(band), _GUARD_EVERY,
            _DIVERGENCE_BOUND, states)
        return _finish(scenario, windows, last_outside, saturated, sum_squares, alive, env_min, env_max, traces)
    i_phi, i_r, i_p = layout.signal_states
    with np.errstate(all="ignore"):
        for k in range(K):
            if direct:
                y = np.empty((N, p_y))
                y[:, : p_y - 1] = x[:, : p_y - 1]
                y[:, -1] = np.einsum("nj,nj->n", last_row, x)
            else:
                y = _apply(plants.C, x)
            if noise is not None:
                y = y + (noise[k] if noise.ndim == 2 else noise[:, k])
            if saw is not None:
                y[:, 2] += saw[k]
            u, memory = (form or controller).step(memory, y, ref[k], ref_next[k])
            saturated |= np.any(np.abs(u) >= limits * (1.0 - 1e-12), axis=-1) & alive
            phi = x[:, i_phi]
            signals[:, 0], signals[:, 1], signals[:, 2] = phi, x[:, i_r], x[:, i_p]
            signals[:, 3], signals[:, 4] = u[:, 0], u[:, 1]
            np.multiply(signals, signals, out=squares)
            error = phi - ref[k, 0]
            squares[:, 0] = error * error
            sum_squares += squares
            for w, (start, end, target) in enumerate(windows):
                if start <= k < end:
                    outside = np.abs(phi - target) > band * abs(target)
                    last_outside[outside, w] = k
            live = signals if all_alive else signals[alive]
            if live.size:
                env_min[k] = live.min(axis=0)
                env_max[k] = live.max(axis=0)
            for name_index, name in enumerate(ENVELOPE_SIGNALS):
                if keep_index.size:
                    traces[name][:, k] = signals[keep_index, name_index]
            stacked[:, :n_x] = x
            stacked[:, n_x:] = u
            x = np.einsum("nij,nj->ni", step_matrix, stacked)
            if disturbed[k]:
                x += np.einsum("nij,j->ni", plants.G, disturbance[k])
            if (k + 1) % _GUARD_EVERY == 0 or k == K - 1:
                bad = alive & ~np.all(np.isfinite(x) & (np.abs(x) < _DIVERGENCE_BOUND), axis=-1)
                if bad.any():
                    alive &= ~bad
                    all_alive = False
                    x[bad] = 0.0
                    memory[bad] = 0.0
    return _finish(scenario, windows, last_outside, saturated, sum_squares, alive, env_min, env_max, traces)


def _finish(scenario: Scenario, windows: list[tuple[int, int, float]], last_outside: np.ndarray,
            saturated: np.ndarray, sum_squares: FloatArray, alive: np.ndarray, env_min: FloatArray,
            env_max: FloatArray, traces: dict[str, FloatArray]) -> CornerRun:
    """Settling times from the last samples outside the band, and the run's arrays.

    The settling rule is that of docs/theory/robustness-campaign.md (simulation of the stable corners).
    """
    N = saturated.shape[0]
    settling = np.full((N, 2), np.nan)
    for w, (start, end, _) in enumerate(windows):
        last = last_outside[:, w]
        settled_at = np.where(last < 0, start, last + 1)
        settling[:, w] = np.where(last >= end - 1, np.inf, (settled_at - start) * scenario.dt)
    return CornerRun(
        settling=settling,
        saturated=saturated,
        norms=np.sqrt(sum_squares),
        diverged=~alive,
        envelope_min=env_min,
        envelope_max=env_max,
        traces=traces,
    )
