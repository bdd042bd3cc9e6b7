"""Truth plants of the robustness corners, built for a whole chunk at once (robustness spec §1.2, §1.6, §2.1).

Each corner has its own aircraft derivatives, 2nd-order actuators ``1/(T_act² s² + 2 ξ T_act s + 1)``, a
2nd-order Padé model of its input delay ``T_d`` (``delay="pade2"``, the thesis model) and the first-order
lag of the roll estimate ``ℓ_k = a ℓ_{k−1} + (1 − a) φ_k`` (``a = exp(−Ts/T_e)``, the identity at ``T_e = 0``).
The continuous blocks are assembled with array indexing for all corners and ZOH-discretized with one
stacked matrix exponential.

State order: ``[p, r, φ, δa, δa', δr, δr', padé_a1, padé_a2, padé_r1, padé_r2, ℓ]``; inputs the commanded
surfaces ``[δa_cmd, δr_cmd]``; disturbances ``[d_L, d_N]`` (N m); measurement ``[p, r, φ̂]`` without noise.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.linalg import expm

from .._types import FloatArray
from ..errors import DimensionError, InvalidValueError
from ..models.ultrastick import DISTURBANCE_MATRIX, INPUT_LIMITS, SAMPLE_TIME
from .batch import PlantBatch

__all__ = ["CORNER_KEYS", "CORNER_STATES", "corner_plants", "inertia_disturbance_matrix"]

CORNER_KEYS = ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr", "T_act", "xi_act", "T_d", "T_e")
"""Values every corner needs (``Ix, Ixz, Iz`` are optional: without them the nominal disturbance matrix)."""

CORNER_STATES = ("p", "r", "phi", "delta_a", "delta_a_rate", "delta_r", "delta_r_rate",
                 "pade_a1", "pade_a2", "pade_r1", "pade_r2", "phi_lag")
"""State names of the corner plants."""

_N_CONTINUOUS = 11


def inertia_disturbance_matrix(Ix: FloatArray, Ixz: FloatArray, Iz: FloatArray) -> FloatArray:
    """``G = [[Iz, Ixz], [Ixz, Ix]] / (Ix Iz − Ixz²)`` mapping ``[d_L, d_N]`` (N m) to ``[ṗ, ṙ]`` (spec §1.2)."""
    det = Ix * Iz - Ixz * Ixz
    G = np.empty((np.size(det), 2, 2))
    G[:, 0, 0], G[:, 0, 1] = Iz / det, Ixz / det
    G[:, 1, 0], G[:, 1, 1] = Ixz / det, Ix / det
    return G


def _column(values: Mapping[str, FloatArray], key: str, n: int) -> FloatArray:
    if key not in values:
        raise InvalidValueError(f"corner values: missing {key!r}; expected the keys {CORNER_KEYS}")
    column = np.asarray(values[key], dtype=float).reshape(-1)
    if column.size != n:
        raise DimensionError(f"corner values[{key!r}]: expected {n} entries, found {column.size}")
    return column


def corner_plants(values: Mapping[str, FloatArray], dt: float = SAMPLE_TIME, name: str = "corners") -> PlantBatch:
    """Discrete truth plants of ``N`` corners (spec §2.1, ``delay="pade2"``).

    Parameters
    ----------
    values
        ``(N,)`` arrays under :data:`CORNER_KEYS` (per-rad derivatives in the package sign convention,
        seconds) and optionally ``Ix, Ixz, Iz`` (kg m²).
    dt
        Sample time (0.04 s).
    """
    n = np.size(values["Lp"]) if "Lp" in values else 0
    col = {key: _column(values, key, n) for key in CORNER_KEYS}
    if np.any(col["T_act"] <= 0) or np.any(col["T_d"] <= 0) or np.any(col["T_e"] < 0):
        raise InvalidValueError("corner values: T_act and T_d must be positive and T_e non-negative")
    A = np.zeros((n, _N_CONTINUOUS, _N_CONTINUOUS))
    B = np.zeros((n, _N_CONTINUOUS, 2))
    G = np.zeros((n, _N_CONTINUOUS, 2))
    # airframe, thesis eq. (1.3): [p, r, phi]' = A [p, r, phi] + B [delta_a, delta_r] + G d
    A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1] = col["Lp"], col["Lr"], col["Np"], col["Nr"]
    A[:, 2, 0] = 1.0
    A[:, 0, 3], A[:, 0, 5], A[:, 1, 3], A[:, 1, 5] = col["Lda"], col["Ldr"], col["Nda"], col["Ndr"]
    if {"Ix", "Ixz", "Iz"} <= set(values):
        G[:, :2, :] = inertia_disturbance_matrix(_column(values, "Ix", n), _column(values, "Ixz", n),
                                                 _column(values, "Iz", n))
    else:
        G[:, :2, :] = DISTURBANCE_MATRIX
    T, xi, Td = col["T_act"], col["xi_act"], col["T_d"]
    a1, a0 = 6.0 / Td, 12.0 / Td**2
    for i, (actuator, pade) in enumerate(((3, 7), (5, 9))):
        # Padé (1 - sT/2 + s²T²/12)/(1 + sT/2 + s²T²/12) = 1 - 2 a1 s / (s² + a1 s + a0), output u - 2 a1 z2
        A[:, pade, pade + 1] = 1.0
        A[:, pade + 1, pade] = -a0
        A[:, pade + 1, pade + 1] = -a1
        B[:, pade + 1, i] = 1.0
        # actuator T² δ'' + 2 ξ T δ' + δ = padé output
        A[:, actuator, actuator + 1] = 1.0
        A[:, actuator + 1, actuator] = -1.0 / T**2
        A[:, actuator + 1, actuator + 1] = -2.0 * xi / T
        A[:, actuator + 1, pade + 1] = -2.0 * a1 / T**2
        B[:, actuator + 1, i] = 1.0 / T**2
    block = np.zeros((n, _N_CONTINUOUS + 4, _N_CONTINUOUS + 4))
    block[:, :_N_CONTINUOUS, :_N_CONTINUOUS] = A
    block[:, :_N_CONTINUOUS, _N_CONTINUOUS:_N_CONTINUOUS + 2] = B
    block[:, :_N_CONTINUOUS, _N_CONTINUOUS + 2:] = G
    discrete = expm(block * dt)
    size = _N_CONTINUOUS + 1
    Ad = np.zeros((n, size, size))
    Bd = np.zeros((n, size, 2))
    Gd = np.zeros((n, size, 2))
    Ad[:, :_N_CONTINUOUS, :_N_CONTINUOUS] = discrete[:, :_N_CONTINUOUS, :_N_CONTINUOUS]
    Bd[:, :_N_CONTINUOUS] = discrete[:, :_N_CONTINUOUS, _N_CONTINUOUS:_N_CONTINUOUS + 2]
    Gd[:, :_N_CONTINUOUS] = discrete[:, :_N_CONTINUOUS, _N_CONTINUOUS + 2:]
    with np.errstate(divide="ignore", over="ignore"):
        a = np.where(col["T_e"] > 0, np.exp(-dt / np.where(col["T_e"] > 0, col["T_e"], 1.0)), 0.0)
    # ℓ_k = a ℓ_{k-1} + (1 - a) φ_k is both the measured φ̂ and the next stored lag state
    Ad[:, -1, 2] = 1.0 - a
    Ad[:, -1, -1] = a
    C = np.zeros((n, 3, size))
    C[:, 0, 0] = 1.0
    C[:, 1, 1] = 1.0
    C[:, 2, 2] = 1.0 - a
    C[:, 2, -1] = a
    return PlantBatch(A=Ad, B=Bd, G=Gd, C=C, dt=dt, input_delay=0, input_limits=np.asarray(INPUT_LIMITS),
                      name=name)
