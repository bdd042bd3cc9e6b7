"""Discretization: zero-order hold and the second-order Padé delay approximation."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from .._types import FloatArray


def zoh(A: FloatArray, B: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretization of ``x' = A x + B w`` over one sample ``dt``.

    Uses the exponential of the block matrix ``[[A, B], [0, 0]] dt``, so every column of ``B``
    (control inputs and disturbances alike, when stacked) is held constant over the sample.

    Returns
    -------
    (Ad, Bd) with ``Ad = exp(A dt)`` and ``Bd = int_0^dt exp(A s) ds B``.
    """
    n, k = A.shape[0], B.shape[1]
    block = np.zeros((n + k, n + k))
    block[:n, :n] = A
    block[:n, n:] = B
    exponential = expm(block * dt)
    return exponential[:n, :n], exponential[:n, n:]


def pade2_matrices(delay: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """State-space matrices of the second-order Padé approximation of ``exp(-s T)``, ``T = delay``.

    The transfer function is ``(1 - s T/2 + (s T)^2/12) / (1 + s T/2 + (s T)^2/12)``, realised as
    ``1 - T s / den(s)`` with the states of the low-pass ``1/den(s)``: ``z1`` (the low-passed
    command) and ``z2 = z1'``. Thus ``(T^2/12) z1'' + (T/2) z1' + z1 = u`` and the output is
    ``y = u - T z2`` (fixed realisation, docs/theory/ultrastick-model.md, delay). At steady state
    ``z1 = u`` and ``z2 = 0`` whatever ``T`` is.

    Returns
    -------
    (A, B, C, D) of the single-input, single-output delay model.
    """
    gain = 12.0 / delay**2
    A = np.array([[0.0, 1.0], [-gain, -gain * delay / 2.0]])
    B = np.array([[0.0], [gain]])
    C = np.array([[0.0, -delay]])
    D = np.array([[1.0]])
    return A, B, C, D
