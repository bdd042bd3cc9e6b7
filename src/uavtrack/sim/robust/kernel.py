"""Fused compiled step kernel of the robustness engine (``[fast]`` extra; the headroom of
docs/theory/robustness-campaign.md, measured numbers).

The same arithmetic as :func:`uavtrack.sim.robust.engine.simulate_corners` with a controller's linear form,
fused into one numba-compiled loop: corners outside, samples inside, so a corner's matrices stay in cache for
its whole run. The NumPy engine is the reference; the tests hold the two equal to 1e-12. Without numba,
:data:`AVAILABLE` is False and the engine stays on NumPy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["AVAILABLE", "fused_run"]

try:
    import numba
except ImportError:  # the [fast] extra is optional
    numba = None  # type: ignore[assignment]

AVAILABLE = numba is not None
"""Whether the compiled kernel can run."""


def _fused_run(
    step_matrix: np.ndarray, G: np.ndarray, last_row: np.ndarray, command: np.ndarray, update: np.ndarray,
    D_now: np.ndarray, D_next: np.ndarray, B_now: np.ndarray, B_next: np.ndarray, limits: np.ndarray,
    ref: np.ndarray, ref_next: np.ndarray, disturbance: np.ndarray, noise: np.ndarray, saw: np.ndarray,
    windows: np.ndarray, band: float, guard_every: int, bound: float, states: np.ndarray,
) -> tuple[Any, Any, Any, Any, Any, Any]:
    # states: plant indices of the signals phi, r, p (the layout's, e.g. [2, 1, 0] for [p, r, phi])
    N, nx = last_row.shape
    m = limits.shape[0]
    nc = update.shape[0]
    K = ref.shape[0]
    W = windows.shape[0]
    last_outside = np.full((N, W), -1, dtype=np.int64)
    saturated = np.zeros(N, dtype=np.bool_)
    sum_squares = np.zeros((N, 5))
    env_min = np.full((K, 5), np.inf)
    env_max = np.full((K, 5), -np.inf)
    alive = np.ones(N, dtype=np.bool_)
    ref_u = np.empty((K, m))
    ref_m = np.empty((K, nc))
    for k in range(K):
        for i in range(m):
            ref_u[k, i] = 0.0
            for j in range(ref.shape[1]):
                ref_u[k, i] += D_now[i, j] * ref[k, j] + D_next[i, j] * ref_next[k, j]
        for i in range(nc):
            ref_m[k, i] = 0.0
            for j in range(ref.shape[1]):
                ref_m[k, i] += B_now[i, j] * ref[k, j] + B_next[i, j] * ref_next[k, j]
    x = np.empty(nx)
    x_next = np.empty(nx)
    memory = np.empty(nc)
    memory_next = np.empty(nc)
    y = np.empty(3)
    u = np.empty(m)
    signals = np.empty(5)
    shared_noise = noise.shape[0] == 1
    i_phi, i_r, i_p = states[0], states[1], states[2]
    for n in range(N):
        x[:] = 0.0
        memory[:] = 0.0
        row = 0 if shared_noise else n
        for k in range(K):
            y[0] = x[0]
            y[1] = x[1]
            acc = 0.0
            for j in range(nx):
                acc += last_row[n, j] * x[j]
            y[2] = acc
            for j in range(3):
                y[j] += noise[row, k, j]
            y[2] += saw[k]
            for i in range(m):
                demand = ref_u[k, i]
                for j in range(nc):
                    demand += command[i, j] * memory[j]
                for j in range(3):
                    demand += command[i, nc + j] * y[j]
                limit = limits[i]
                u[i] = min(max(demand, -limit), limit)
                if abs(u[i]) >= limit * (1.0 - 1e-12):
                    saturated[n] = True
            for i in range(nc):
                value = ref_m[k, i]
                for j in range(nc):
                    value += update[i, j] * memory[j]
                for j in range(3):
                    value += update[i, nc + j] * y[j]
                for j in range(m):
                    value += update[i, nc + 3 + j] * u[j]
                memory_next[i] = value
            phi = x[i_phi]
            signals[0], signals[1], signals[2], signals[3], signals[4] = phi, x[i_r], x[i_p], u[0], u[1]
            error = phi - ref[k, 0]
            sum_squares[n, 0] += error * error
            for j in range(1, 5):
                sum_squares[n, j] += signals[j] * signals[j]
            for w in range(W):
                if windows[w, 0] <= k < windows[w, 1]:
                    target = windows[w, 2]
                    if abs(phi - target) > band * abs(target):
                        last_outside[n, w] = k
            for j in range(5):
                if signals[j] < env_min[k, j]:
                    env_min[k, j] = signals[j]
                if signals[j] > env_max[k, j]:
                    env_max[k, j] = signals[j]
            for i in range(nx):
                value = 0.0
                for j in range(nx):
                    value += step_matrix[n, i, j] * x[j]
                for j in range(m):
                    value += step_matrix[n, i, nx + j] * u[j]
                if disturbance[k, 0] != 0.0 or disturbance[k, 1] != 0.0:
                    value += G[n, i, 0] * disturbance[k, 0] + G[n, i, 1] * disturbance[k, 1]
                x_next[i] = value
            x[:] = x_next
            memory[:] = memory_next
            if (k + 1) % guard_every == 0 or k == K - 1:
                bad = False
                for i in range(nx):
                    if not (math.isfinite(x[i]) and abs(x[i]) < bound):
                        bad = True
                if bad:
                    alive[n] = False
                    break
    return last_outside, saturated, sum_squares, env_min, env_max, alive


fused_run = numba.njit(cache=True, nogil=True)(_fused_run) if numba is not None else _fused_run
"""The compiled kernel (the plain Python function when numba is missing: correct but slow, used only by tests)."""
