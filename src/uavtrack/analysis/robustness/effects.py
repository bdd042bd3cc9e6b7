"""Estimator and sensor effects on the roll-angle estimate (docs/theory/robustness-campaign.md).

The thesis replaces the EKF by its effects on ``φ̂`` (P. Bauer, 2013, ch. 5): a constant bias
(steady state only), white noise on ``p``, ``r`` and ``φ̂``, a first-order lag
``ℓ_k = a ℓ_{k-1} + (1 - a) φ_k`` with ``a = exp(-Ts / T_e)``, and the 4 Hz GPS "saw"
``s(t) = K_s (1 - exp(-τ / T_s)) - c_s``, ``τ = t mod 0.25 s``. The measured roll angle is
``φ̂_k = ℓ_k + n_φ,k + s(t_k)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ..._types import FloatArray
from ..._validation import whole_number
from ...conventions import DEG
from ...errors import InvalidValueError
from ...models.ultrastick import SAMPLE_TIME

__all__ = [
    "COMMON_NOISE_STREAM",
    "CORNER_NOISE_STREAM",
    "ESTIMATOR_BIAS",
    "NOISE_SIGMA",
    "SAW_CENTER",
    "SAW_GAIN",
    "SAW_PERIOD_SAMPLES",
    "SAW_TIME_CONSTANT",
    "common_noise",
    "corner_noise",
    "lag_coefficient",
    "saw",
    "saw_center",
]

SAW_GAIN = 0.00873
"""``K_s`` [rad] (0.5°) of the saw ``0.00873 / (0.05 s + 1)`` restarted every 0.25 s [R]."""
SAW_TIME_CONSTANT = 0.05
"""``T_s`` [s]: the transient is complete within the 0.25 s GPS period (peak 0.993 K_s) [R]."""
SAW_CENTER = 0.00436
"""Thesis centring ``c_s`` [rad]: half the gain, i.e. the midrange, not the mean [R]."""
SAW_PERIOD_SAMPLES = 25
"""The saw has period 6.25 samples of 0.04 s, so its sampled pattern repeats every 25 samples."""
NOISE_SIGMA = np.array([0.3 * DEG, 0.3 * DEG, 0.2 * DEG])
"""White-noise standard deviations on ``(p, r, φ̂)`` [rad/s, rad/s, rad] per 25 Hz sample [A]."""
NOISE_SIGMA.setflags(write=False)
ESTIMATOR_BIAS = np.array([0.5 * DEG, 0.5 * DEG, 1.0 * DEG])
"""Constant estimation bias ``b = (b_p, b_r, b_φ)`` [rad/s, rad/s, rad], steady state only [A]."""
ESTIMATOR_BIAS.setflags(write=False)
COMMON_NOISE_STREAM = 0
"""Spawn key ``(0,)`` of the campaign-wide noise realisation (``noise_mode="common"``)."""
CORNER_NOISE_STREAM = 1
"""First spawn-key entry of the per-corner noise streams ``(1, i, c)`` (``noise_mode="per_corner"``)."""

SawCentering = Literal["thesis", "mean"]

_SAW_TAU_STEP = 0.01  # tau_k = ((4 k) mod 25) * 0.01 s for Ts = 0.04 s and a 0.25 s period


def _saw_raw(k: ArrayLike) -> FloatArray:
    steps = np.asarray(k)
    if steps.dtype.kind not in "iu":
        raise InvalidValueError(f"saw takes integer sample indices k; got dtype {steps.dtype}")
    if steps.size and steps.min() < 0:
        raise InvalidValueError("saw sample indices k must be >= 0")
    tau = np.mod(4 * steps.astype(np.int64), SAW_PERIOD_SAMPLES) * _SAW_TAU_STEP
    return SAW_GAIN * (1.0 - np.exp(-tau / SAW_TIME_CONSTANT))


def saw_center(centering: SawCentering = "thesis") -> float:
    """Centring ``c_s`` [rad]: 0.00436 (``"thesis"``) or the sampled-cycle mean 0.006817 (``"mean"``)."""
    if centering == "thesis":
        return SAW_CENTER
    if centering == "mean":
        return float(np.mean(_saw_raw(np.arange(SAW_PERIOD_SAMPLES))))
    raise InvalidValueError(f"saw_centering must be 'thesis' or 'mean'; got {centering!r}")


def saw(k: ArrayLike, centering: SawCentering = "thesis") -> FloatArray:
    """GPS saw error of ``φ̂`` at samples ``k`` (``t_k = 0.04 k`` s) [rad].

    Parameters
    ----------
    k : array_like of int
        Sample indices ``>= 0``.
    centering : {"thesis", "mean"}
        ``"thesis"`` subtracts ``c_s = 0.00436`` rad, leaving values in
        ``[-0.00436, 0.00430]`` rad with mean +0.00246 rad; ``"mean"`` subtracts the mean of
        the sampled cycle, so the mean over 25 samples is 0.

    Returns
    -------
    ndarray
        ``K_s (1 - exp(-τ_k / T_s)) - c_s`` with ``τ_k = ((4 k) mod 25) · 0.01`` s computed in
        integers, so the pattern repeats every 25 samples exactly.
    """
    return _saw_raw(k) - saw_center(centering)


def lag_coefficient(T_e: ArrayLike, dt: float = SAMPLE_TIME) -> FloatArray:
    """Pole ``a = exp(-dt / T_e)`` of the ``φ̂`` lag, ``a = 0`` where ``T_e = 0``.

    ``ℓ_k = a ℓ_{k-1} + (1 - a) φ_k`` is then exactly the identity at ``T_e = 0``. Vectorised
    over corners; returns an array of the shape of ``T_e``.
    """
    lag = np.asarray(T_e, dtype=float)
    if not np.all(np.isfinite(lag)) or np.any(lag < 0.0):
        raise InvalidValueError(f"T_e must be finite and >= 0; got {T_e!r}")
    step = float(dt)
    if not np.isfinite(step) or step <= 0.0:
        raise InvalidValueError(f"dt must be a finite positive number; got {dt!r}")
    positive = lag > 0.0
    ratio = np.divide(step, lag, out=np.zeros_like(lag), where=positive)
    return np.where(positive, np.exp(-ratio), 0.0)


def _sigma(sigma: ArrayLike) -> FloatArray:
    values = np.asarray(sigma, dtype=float)
    if values.shape != (3,) or not np.all(np.isfinite(values)) or np.any(values < 0.0):
        raise InvalidValueError(f"sigma must be 3 finite values >= 0 for (p, r, phi_hat); got {sigma!r}")
    return values


def common_noise(seed: int, steps: int, sigma: ArrayLike = NOISE_SIGMA) -> FloatArray:
    """Campaign-wide noise ``(K, 3)`` on ``(p, r, φ̂)`` [rad/s, rad/s, rad].

    Drawn from ``SeedSequence(seed, spawn_key=(0,))`` and broadcast to every corner
    (``noise_mode="common"``), so the spread across corners comes from the parameters only.
    """
    count = whole_number("steps", steps)
    scale = _sigma(sigma)
    sequence = np.random.SeedSequence(whole_number("seed", seed), spawn_key=(COMMON_NOISE_STREAM,))
    return np.random.default_rng(sequence).standard_normal((count, 3)) * scale


def corner_noise(seed: int, level_index: int, corner: int | ArrayLike, steps: int,
                 sigma: ArrayLike = NOISE_SIGMA) -> FloatArray:
    """Per-corner noise from stream ``SeedSequence(seed, spawn_key=(1, i, c))``.

    Returns ``(K, 3)`` for one corner id, ``(N, K, 3)`` for an array of corner ids; row ``c``
    depends only on ``(seed, i, c)``, not on the chunk it is drawn in.
    """
    count = whole_number("steps", steps)
    scale = _sigma(sigma)
    base = whole_number("seed", seed)
    index = whole_number("level_index", level_index)

    def draw(c: int) -> FloatArray:
        sequence = np.random.SeedSequence(base, spawn_key=(CORNER_NOISE_STREAM, index, c))
        return np.random.default_rng(sequence).standard_normal((count, 3)) * scale

    if np.ndim(corner) == 0:
        return draw(whole_number("corner", corner))
    ids = np.asarray(corner)
    if ids.ndim != 1 or (ids.size and (ids.dtype.kind not in "iu" or ids.min() < 0)):
        raise InvalidValueError(f"corner must be an id >= 0 or a 1-D array of ids; got {corner!r}")
    out = np.empty((ids.size, count, 3))
    for row, c in enumerate(ids):
        out[row] = draw(int(c))
    return out
