"""Equation-error start values: least squares on smoothed derivatives (Klein & Morelli 2006, Ch. 5).

Each dynamic equation of :mod:`.structure` is a linear regression of a state derivative on the states
and the surface positions, with one constant per segment (the trim). The derivatives come from a
Savitzky-Golay filter (a local cubic fit, which differentiates and smooths in one step). On closed-loop
data the regressors are correlated with the noise through the feedback, so these estimates are biased
(Klein & Morelli 2006, Sec. 5.6); they are only the output-error fit's start.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

from ..._types import FloatArray
from .structure import LateralStructure

__all__ = ["equation_error"]

_ROWS_4 = {
    "v": ("Yv", "Yda", "Ydr"),
    "p": ("Lv", "Lp", "Lr", "Lda", "Ldr"),
    "r": ("Nv", "Np", "Nr", "Nda", "Ndr"),
}
_ROWS_3 = {"p": ("Lp", "Lr", "Lda", "Ldr"), "r": ("Np", "Nr", "Nda", "Ndr")}


def _regressor_column(name: str) -> str:
    """The signal a derivative multiplies: ``Lp`` -> ``p``, ``Nda`` -> ``a`` (aileron), ``Ydr`` -> ``d``."""
    tail = name[1:]
    return {"da": "a", "dr": "d"}.get(tail, tail)


def equation_error(structure: LateralStructure, signals: dict[str, FloatArray], surfaces: FloatArray,
                   segments: list[tuple[int, int]], dt: float, held: dict[str, float]) -> dict[str, float]:
    """Least-squares derivatives of every dynamic equation (free names only; ``held`` ones fixed).

    Parameters
    ----------
    structure : LateralStructure
        The model structure.
    signals : dict of ndarray
        ``p``, ``r``, ``phi`` and (4-state) ``v`` [m/s], each (N,).
    surfaces : ndarray, shape (N, 2)
        Surface positions ``[delta_a, delta_r]`` (after the actuator and delay).
    segments : list of (int, int)
        Sample ranges ``[start, stop)``.
    dt : float
        Sample time [s].
    held : dict
        Derivatives held at given values.

    Returns
    -------
    dict
        Estimate of every free, not held derivative.
    """
    window = max(5, int(round(0.1 / dt)) | 1)
    rows = _ROWS_4 if structure.sideslip else _ROWS_3
    kin = structure.kinematics
    estimates: dict[str, float] = {}
    for state, names in rows.items():
        free = [n for n in names if n not in held]
        if not free:
            continue
        targets, regressors = [], []
        for start, stop in segments:
            part = {key: np.asarray(value[start:stop], dtype=float) for key, value in signals.items()}
            columns = {"v": part.get("v", np.zeros(stop - start)), "p": part["p"], "r": part["r"],
                       "a": surfaces[start:stop, 0], "d": surfaces[start:stop, 1]}
            derivative = savgol_filter(part[state], window, 3, deriv=1, delta=dt)
            if state == "v":
                derivative = derivative - kin["Yp"] * part["p"] - kin["Yr"] * part["r"] - kin["Yphi"] * part["phi"]
            for name in names:
                if name in held:
                    derivative = derivative - held[name] * columns[_regressor_column(name)]
            targets.append(derivative)
            regressors.append(np.column_stack([columns[_regressor_column(n)] for n in free]))
        X = np.vstack(regressors)
        trims = np.zeros((X.shape[0], len(segments)))
        row = 0
        for j, block in enumerate(regressors):
            trims[row: row + block.shape[0], j] = 1.0
            row += block.shape[0]
        theta = np.linalg.lstsq(np.hstack([X, trims]), np.concatenate(targets), rcond=None)[0]
        estimates.update({name: float(value) for name, value in zip(free, theta[: len(free)], strict=True)})
    return estimates
