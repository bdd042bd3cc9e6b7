"""Discrete linear models scored on short re-initialised windows (docs/theory/identification.md).

Output-error identification and its validation both ask the same question of a candidate model: how
well does it reproduce the measured outputs from the measured inputs, when what the data cannot tell
(the state at the start of each window, a constant forcing per segment, a constant sensor offset per
segment) is chosen as well as possible? Those nuisance parameters enter the simulated outputs linearly,
so for a given model they are solved exactly by linear least squares and projected out (variable
projection, Golub & Pereyra 1973); the nonlinear search runs over the model's parameters only.

Windows are equal-length pieces of the segments, each with its own initial state: an integrator such
as the roll angle cannot drift for longer than one window, and the fit of every output, ``phi``
included, measures what the model predicts over a window's length (Klein & Morelli 2006, Sec. 6.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ...errors import DimensionError, InvalidValueError

__all__ = ["DiscreteLTI", "WindowData", "WindowFit", "fit_windows", "nrmse_fit_percent", "window_data"]


@dataclass(frozen=True)
class DiscreteLTI:
    """``x+ = A x + B u + K c``, ``y = C x + D u + Dk c``: a sampled model with constant forcings ``c``.

    Attributes
    ----------
    A, B, C, D : ndarray
        Shapes (n, n), (n, m), (q, n), (q, m).
    K, Dk : ndarray
        Shapes (n, k) and (q, k): how the ``k`` unknown per-segment constants (trim forcings) enter.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    K: FloatArray
    Dk: FloatArray

    def __post_init__(self) -> None:
        n, m, q, k = self.A.shape[0], self.B.shape[1], self.C.shape[0], self.K.shape[1]
        expected = {"A": (n, n), "B": (n, m), "C": (q, n), "D": (q, m), "K": (n, k), "Dk": (q, k)}
        for name, shape in expected.items():
            if np.shape(getattr(self, name)) != shape:
                raise DimensionError(f"{name}: expected shape {shape}, found {np.shape(getattr(self, name))}")


@dataclass(frozen=True)
class WindowData:
    """Measured windows: ``u`` (W, L, m) inputs, ``y`` (W, L, q) outputs, ``segment`` (W,) segment index.

    ``known`` (W, n_k): known initial values of states no output reads (the actuators'); ``positions``
    (W, L, m_p): the surface positions, for models fed with positions instead of commands.
    """

    u: FloatArray
    y: FloatArray
    segment: np.ndarray
    start_index: np.ndarray
    known: FloatArray | None = None
    positions: FloatArray | None = None

    @property
    def windows(self) -> int:
        """Number of windows ``W``."""
        return int(self.u.shape[0])

    @property
    def length(self) -> int:
        """Samples per window ``L``."""
        return int(self.u.shape[1])


@dataclass(frozen=True)
class WindowFit:
    """The best nuisance parameters of one model on a set of windows, and what is left.

    Attributes
    ----------
    simulated : ndarray, shape (W, L, q)
        The model's outputs with the fitted initial states, constants and offsets.
    residual : ndarray, shape (W, L, q)
        ``measured - simulated`` (unweighted).
    weighted_residual : ndarray, shape (W * L * q,)
        The residual times the output weights, flattened (what least squares minimises).
    initial_states : ndarray, shape (W, n)
        Fitted initial state of each window.
    constants, offsets : ndarray
        Per segment, shapes (S, k) and (S, len(offset_outputs)).
    """

    simulated: FloatArray
    residual: FloatArray
    weighted_residual: FloatArray
    initial_states: FloatArray
    constants: FloatArray
    offsets: FloatArray


def window_data(u: FloatArray, y: FloatArray, segments: list[tuple[int, int]], length: int, *,
                known: FloatArray | None = None, positions: FloatArray | None = None) -> WindowData:
    """Cut ``[start, stop)`` sample ranges of ``u`` (N, m) and ``y`` (N, q) into windows of ``length`` samples.

    The tail of a segment shorter than one window is left out.

    Examples
    --------
    >>> import numpy as np
    >>> w = window_data(np.zeros((100, 1)), np.zeros((100, 2)), [(0, 45), (50, 100)], 20)
    >>> w.windows, w.length, w.segment.tolist()
    (4, 20, [0, 0, 1, 1])
    """
    if length < 2:
        raise InvalidValueError(f"window length must be at least 2 samples; got {length}")
    starts, owners = [], []
    for index, (start, stop) in enumerate(segments):
        for first in range(start, stop - length + 1, length):
            starts.append(first)
            owners.append(index)
    if not starts:
        raise InvalidValueError(f"no segment holds a whole window of {length} samples")
    begin = np.asarray(starts)
    take = begin[:, None] + np.arange(length)[None, :]
    return WindowData(u=np.asarray(u)[take], y=np.asarray(y)[take], segment=np.asarray(owners),
                      start_index=begin, known=None if known is None else np.asarray(known)[begin],
                      positions=None if positions is None else np.asarray(positions)[take])


def _responses(model: DiscreteLTI, inputs: FloatArray, initial: FloatArray, constants: FloatArray) -> FloatArray:
    """Outputs (R, L, q) of ``R`` runs with inputs (R, L, m), initial states (R, n) and constants (R, k)."""
    x = initial.copy()
    A_T, B_T, C_T, D_T = model.A.T, model.B.T, model.C.T, model.D.T
    forcing = constants @ model.K.T
    direct = constants @ model.Dk.T
    out = np.empty((inputs.shape[0], inputs.shape[1], model.C.shape[0]))
    for k in range(inputs.shape[1]):
        out[:, k] = x @ C_T + inputs[:, k] @ D_T + direct
        x = x @ A_T + inputs[:, k] @ B_T + forcing
    return out


def fit_windows(model: DiscreteLTI, data: WindowData, weights: FloatArray, offset_outputs: tuple[int, ...],
                free_states: tuple[int, ...] | None = None, initial_states: FloatArray | None = None,
                segments: int | None = None, offset_states: FloatArray | None = None) -> WindowFit:
    """Fit initial states, constants and output offsets of ``model`` to ``data`` by linear least squares.

    The initial state of every window (the ``free_states`` entries; the rest from ``initial_states``), the
    ``k`` constants per segment and an offset per segment of each output in ``offset_outputs`` minimise
    ``sum (weights * (y - y_model))^2``. Their effect is linear, so they are solved exactly: the initial
    states are projected out window by window (all windows share one projector, as they have one length)
    and the segment terms are solved from the projected residual.

    Parameters
    ----------
    model : DiscreteLTI
        The candidate model.
    data : WindowData
        Measured windows.
    weights : ndarray, shape (q,)
        Weight of each output (1 / its noise level).
    offset_outputs : tuple of int
        Outputs with an unknown constant offset per segment (gyro biases, a vane's misalignment).
    free_states : tuple of int or None
        States whose initial value is fitted per window (default all).
    initial_states : ndarray, shape (W, n) or None
        Known initial values of the other states (default zero).
    segments : int or None
        Number of segments (default ``max(data.segment) + 1``).
    offset_states : ndarray, shape (n, len(offset_outputs)) or None
        How each offset moves the known initial states (a state read from an output with an offset
        starts at the reading less the offset: ``-1`` in its row); default none.

    Returns
    -------
    WindowFit

    Examples
    --------
    >>> import numpy as np
    >>> m = DiscreteLTI(A=np.array([[0.9]]), B=np.array([[0.1]]), C=np.eye(1), D=np.zeros((1, 1)),
    ...                 K=np.array([[0.1]]), Dk=np.zeros((1, 1)))
    >>> u = np.random.default_rng(0).normal(size=(1, 50, 1)); x, y = 2.0, []
    >>> for uk in u[0, :, 0]:
    ...     y.append(x); x = 0.9 * x + 0.1 * uk + 0.1 * 0.5
    >>> data = WindowData(u=u, y=np.array(y)[None, :, None], segment=np.array([0]), start_index=np.array([0]))
    >>> fit = fit_windows(m, data, np.ones(1), ())
    >>> round(float(fit.initial_states[0, 0]), 9), round(float(fit.constants[0, 0]), 9)
    (2.0, 0.5)
    """
    n, q, k = model.A.shape[0], model.C.shape[0], model.K.shape[1]
    W, L = data.windows, data.length
    free = tuple(range(n)) if free_states is None else free_states
    known = np.zeros((W, n)) if initial_states is None else np.asarray(initial_states, dtype=float)
    n_segments = int(data.segment.max()) + 1 if segments is None else segments
    w = np.asarray(weights, dtype=float)
    # forced responses, the free-state basis and the constant-forcing basis in one batched run
    n_off = len(offset_outputs)
    runs_extra = len(free) + k + n_off
    zeros_u = np.zeros((runs_extra, L, data.u.shape[2]))
    basis_x0 = np.zeros((runs_extra, n))
    basis_c = np.zeros((runs_extra, k))
    for j, state in enumerate(free):
        basis_x0[j, state] = 1.0
    basis_c[len(free):len(free) + k, :] = np.eye(k)
    if offset_states is not None:
        basis_x0[len(free) + k:, :] = np.asarray(offset_states, dtype=float).T
    runs = _responses(model, np.concatenate([data.u, zeros_u]),
                      np.concatenate([known, basis_x0]), np.concatenate([np.zeros((W, k)), basis_c]))
    forced, basis = runs[:W], runs[W:len(free) + k + W]
    offsets_basis = runs[W + len(free) + k:].copy()
    for j, output in enumerate(offset_outputs):
        offsets_basis[j, :, output] += 1.0
    Ob = (basis[: len(free)] * w).reshape(len(free), L * q).T  # (L q, n_free)
    G = (np.concatenate([basis[len(free):], offsets_basis]) * w).reshape(k + len(offset_outputs), L * q).T
    r = ((data.y - forced) * w).reshape(W, L * q)
    if Ob.shape[1]:
        Q, R = np.linalg.qr(Ob)
        project = lambda Z: Z - Q @ (Q.T @ Z)  # noqa: E731
    else:
        project = lambda Z: Z  # noqa: E731
    segment_terms = np.zeros((n_segments, G.shape[1]))
    if G.shape[1]:
        solve = np.linalg.pinv(project(G))  # one matrix for every segment: all windows have one length
        Pr = project(r.T).T  # (W, L q)
        for s in range(n_segments):
            mine = data.segment == s
            if np.any(mine):
                segment_terms[s] = solve @ Pr[mine].mean(axis=0)
        rest = r - segment_terms[data.segment] @ G.T
    else:
        rest = r
    x0_free = np.linalg.solve(R, Q.T @ rest.T).T if Ob.shape[1] else np.zeros((W, 0))
    weighted = (rest - x0_free @ Ob.T).reshape(W, L, q)
    initial = known.copy()
    initial[:, list(free)] = x0_free
    residual = weighted / w
    return WindowFit(simulated=data.y - residual, residual=residual, weighted_residual=weighted.ravel(),
                     initial_states=initial, constants=segment_terms[:, :k], offsets=segment_terms[:, k:])


def nrmse_fit_percent(measured: FloatArray, simulated: FloatArray) -> FloatArray:
    """NRMSE fit ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` per output (last axis), in percent.

    100 is a perfect fit, 0 no better than the mean, negative worse (Ljung 1999, the ``compare`` measure).

    Examples
    --------
    >>> import numpy as np
    >>> y = np.array([[0.0], [1.0], [2.0], [3.0]])
    >>> nrmse_fit_percent(y, y).tolist(), nrmse_fit_percent(y, np.full_like(y, 1.5)).tolist()
    ([100.0], [0.0])
    """
    y = np.asarray(measured, dtype=float).reshape(-1, np.shape(measured)[-1])
    y_hat = np.asarray(simulated, dtype=float).reshape(y.shape)
    spread = np.linalg.norm(y - y.mean(axis=0), axis=0)
    error = np.linalg.norm(y - y_hat, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.where(spread > 0, 100.0 * (1.0 - error / spread), np.nan))
