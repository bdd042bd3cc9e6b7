"""Output-error fit of the lateral derivatives on re-initialised windows (Klein & Morelli 2006, Ch. 6).

The candidate model is simulated from the surface positions (the logged commands through the actuator
and the delay) on every window, its nuisance parameters solved by :func:`.windows.fit_windows`, and the
weighted prediction error minimised over the derivatives with ``scipy.optimize.least_squares``. The output
weights are the inverse residual levels, re-estimated between fits (the relaxation of Klein & Morelli's
Sec. 6.3, where the noise covariance is estimated with the parameters).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..._types import FloatArray
from ...errors import InvalidValueError
from .actuator import ActuatorSpec
from .structure import LateralStructure
from .windows import WindowData, WindowFit, fit_windows

__all__ = ["DAMPING", "OutputErrorFit", "fit_output_error", "offset_outputs", "plausible_ranges"]

DAMPING = ("Yv", "Lp", "Nr")
"""Damping derivatives, bounded above by zero (a stable aircraft's roll subsidence and yaw damping)."""
_DIVERGED = 1e6
"""Weighted residual of every sample when a candidate's simulation overflows (a far unstable model)."""


def offset_outputs(structure: LateralStructure) -> tuple[int, ...]:
    """Outputs with a per-segment sensor offset: the gyro axes ``p``, ``r`` and (4-state) the vane's ``v``."""
    return (0, 1, 3) if structure.sideslip else (0, 1)


@dataclass(frozen=True)
class OutputErrorFit:
    """The derivatives that minimise the weighted prediction error, and the fit at them.

    Attributes
    ----------
    names : tuple of str
        The fitted derivatives (the order of :attr:`values` and the Jacobian's columns).
    values : ndarray, shape (P,)
        Their estimates.
    cost : float
        ``sum`` of the squared weighted residuals.
    weights : ndarray, shape (q,)
        Output weights used.
    window_fit : WindowFit
        Nuisance parameters and residuals at the optimum.
    jacobian : ndarray, shape (W, L, q, P)
        Sensitivities of the weighted residuals.
    evaluations : int
        Model evaluations used.
    """

    names: tuple[str, ...]
    values: FloatArray
    cost: float
    weights: FloatArray
    window_fit: WindowFit
    jacobian: FloatArray
    evaluations: int

    def as_dict(self) -> dict[str, float]:
        """``{name: estimate}``."""
        return {name: float(value) for name, value in zip(self.names, self.values, strict=True)}


def plausible_ranges(base_values: dict[str, float], structure: LateralStructure, width: float = 5.0,
                     fallback: dict[str, float] | None = None) -> dict[str, tuple[float, float]]:
    """``base +- width * max(|base|, 0.1 * the largest |base| of its equation)`` for every derivative.

    A derivative whose equation has no nonzero base value (a 4-state fit on a 3-state base) takes its scale
    from ``fallback`` (the equation-error estimates) instead.

    A physically plausible box around the base model (Klein & Morelli 2006, Sec. 6.3, on bounding
    output-error estimates): it keeps the search away from models whose windows diverge, and an estimate
    that ends on its edge is not determined by the data.

    Examples
    --------
    >>> s = LateralStructure(sideslip=False, airspeed=17.0)
    >>> r = plausible_ranges({"Lp": -16.0, "Lr": 3.0, "Lda": 150.0, "Ldr": -5.0, "Np": 0.5, "Nr": -3.0,
    ...                       "Nda": -10.0, "Ndr": -80.0}, s)
    >>> r["Lp"], r["Ldr"]
    ((-96.0, 64.0), (-80.0, 70.0))
    """
    out = {}
    for name in structure.free:
        row = max(abs(base_values[other]) for other in structure.free if other[0] == name[0])
        if row == 0.0 and fallback is not None:
            row = max(abs(fallback.get(other, 0.0)) for other in structure.free if other[0] == name[0])
            scale = max(abs(fallback.get(name, 0.0)), 0.1 * row, 1e-6)
        else:
            scale = max(abs(base_values[name]), 0.1 * row, 1e-6)
        half = width * scale
        out[name] = (base_values[name] - half, base_values[name] + half)
    return out


def model_fit(structure: LateralStructure, values: dict[str, float], data: WindowData, dt: float,
              weights: FloatArray, actuator: ActuatorSpec, *, free_start: bool = False) -> WindowFit:
    """The window fit of the model with derivative ``values`` (every free name of ``structure``).

    Each window starts from the measured ``p, r, phi`` of its first sample less their fitted offsets, a
    fitted ``v`` (the vane is the noisiest channel) and the actuator states of the actuator run
    (``data.known``); ``free_start`` fits every airframe state instead (how a black-box model, whose states
    have no meaning, is scored).
    """
    model = structure.sampled(values, dt, actuator)
    if data.known is None:
        raise InvalidValueError("the windows need the actuator states at their starts (window_data(known=...))")
    plant = len(structure.outputs)
    offsets = offset_outputs(structure)
    if free_start:
        initial = np.hstack([np.zeros((data.windows, plant)), data.known])
        return fit_windows(model, data, weights, offsets, free_states=tuple(range(plant)), initial_states=initial)
    S = structure.initial_from_outputs
    free = (0,) if structure.sideslip else ()
    measured = np.ones(plant)
    measured[list(free)] = 0.0
    S = S * measured[:, None]  # the free states do not start from their reading
    initial = np.hstack([data.y[:, 0, :] @ S.T, data.known])
    shift = np.vstack([-S[:, list(offsets)], np.zeros((data.known.shape[1], len(offsets)))])
    return fit_windows(model, data, weights, offsets, free_states=free, initial_states=initial, offset_states=shift)


def fit_output_error(structure: LateralStructure, data: WindowData, dt: float, start: dict[str, float],
                     held: dict[str, float], weights: FloatArray, actuator: ActuatorSpec,
                     bounds: dict[str, tuple[float, float]], *, reweight: int = 0) -> OutputErrorFit:
    """Minimise the weighted output error over the free, not held derivatives.

    Parameters
    ----------
    structure : LateralStructure
        Model structure.
    data : WindowData
        Identification windows (inputs: surface positions).
    dt : float
        Sample time [s].
    start : dict
        Start value of every free derivative.
    held : dict
        Derivatives held at given values.
    weights : ndarray, shape (q,)
        Initial output weights.
    actuator : ActuatorSpec
        The known surface actuator.
    bounds : dict
        ``name -> (low, high)``: the plausible range of each derivative (:func:`plausible_ranges`); the damping
        derivatives are also bounded above by zero.
    reweight : int
        Extra fits, each with the weights re-estimated from the previous residuals.

    Returns
    -------
    OutputErrorFit
    """
    names = tuple(name for name in structure.free if name not in held)
    scale = np.array([(bounds[name][1] - bounds[name][0]) / 10.0 for name in names])
    upper = np.array([min(bounds[name][1], 0.0) if name in DAMPING else bounds[name][1] for name in names]) / scale
    lower = np.array([bounds[name][0] for name in names]) / scale
    evaluations = 0

    def values_of(z: FloatArray) -> dict[str, float]:
        return {**held, **{name: float(v) for name, v in zip(names, z * scale, strict=True)}}

    w = np.asarray(weights, dtype=float)
    inside = 1e-3 * (upper - lower)
    z0 = np.clip(np.array([start[name] for name in names]) / scale, lower + inside, upper - inside)
    size = data.y.size
    for round_ in range(reweight + 1):
        current = w.copy()

        def residual(z: FloatArray, current: FloatArray = current) -> FloatArray:
            try:
                with np.errstate(over="ignore", invalid="ignore"):
                    value = model_fit(structure, values_of(z), data, dt, current, actuator).weighted_residual
            except np.linalg.LinAlgError:
                return np.full(size, _DIVERGED)
            diverged = not np.all(np.isfinite(value)) or float(np.max(np.abs(value))) > _DIVERGED
            return np.full(size, _DIVERGED) if diverged else value

        solution = least_squares(residual, z0, method="trf", bounds=(lower, upper), x_scale=1.0, diff_step=1e-6,
                                 xtol=1e-8, ftol=1e-8, max_nfev=100)
        evaluations += int(solution.nfev) * (len(names) + 1)
        z0 = solution.x
        fitted = model_fit(structure, values_of(z0), data, dt, current, actuator)
        if round_ < reweight:
            level = np.sqrt(np.mean(fitted.residual.reshape(-1, fitted.residual.shape[-1]) ** 2, axis=0))
            w = 1.0 / np.maximum(level, 1e-12)
    jac = np.asarray(solution.jac) / scale[None, :]
    W, L, q = data.windows, data.length, fitted.residual.shape[-1]
    cost = float(fitted.weighted_residual @ fitted.weighted_residual)
    return OutputErrorFit(names=names, values=z0 * scale, cost=cost,
                          weights=w, window_fit=fitted, jacobian=jac.reshape(W, L, q, len(names)),
                          evaluations=evaluations)
