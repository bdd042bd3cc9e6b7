"""Weights of the H-infinity problems: :class:`HinfWeights`, the tuned defaults of both designs and
the validation of the weight arguments (the errors name the argument)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...._types import FloatArray
from ...._validation import readonly, real_array, real_float
from ....errors import DimensionError, InvalidValueError

DEFAULT_WEIGHTS: dict[str, float] = {
    "tau": 0.31, "We1_gain": 10.0, "We1_zero": 3.1, "We1_pole": 0.09, "We2_gain": 3.0, "Wp": 0.043, "Wd": 0.0015,
}
"""Scalar default weights, tuned on the nominal design model for the roll doublet (shortest settling
without saturation on the ``design`` and ``thesis`` truth plants, stable on ``sideslip``)."""
DEFAULT_WU = (0.3, 1.5)
"""Default weights of ``[delta_a_cmd, delta_r_cmd]``."""
DEFAULT_WN = (0.15, 0.13, 0.037)
"""Default sensor-noise weights of the measured ``[p, r, phi]`` (rad/s, rad/s, rad)."""


@dataclass(frozen=True, eq=False)
class HinfWeights:
    """Weights of the H-infinity problem (validated; all SI, rad and rad/s).

    Attributes
    ----------
    tau
        Time constant [s] of the ideal model ``T_ry = 1 / (tau s + 1)``.
    We1_gain, We1_zero, We1_pole
        Roll-error weight ``We1_gain (s / We1_zero + 1) / (s / We1_pole + 1)`` (zero and pole in rad/s).
    We2_gain
        Weight of the washed-out yaw rate ``r_bar``.
    Wp
        Weight of the roll rate ``p`` (a roll-rate limiter).
    Wu
        ``(2,)`` weights of the aileron and rudder commands.
    Wn
        ``(3,)`` sensor-noise weights on the measured ``p``, ``r``, ``phi``.
    Wd
        Weight of the input disturbance added to both surface commands.
    """

    tau: float
    We1_gain: float
    We1_zero: float
    We1_pole: float
    We2_gain: float
    Wp: float
    Wu: FloatArray
    Wn: FloatArray
    Wd: float

    def to_json(self) -> dict[str, Any]:
        """The weights as plain JSON types (what :func:`json.dumps` writes): floats, ``Wu`` and ``Wn`` as lists.

        Examples
        --------
        >>> import json
        >>> from uavtrack.design.baselines.hinf.weights import DEFAULT_WEIGHTS, DEFAULT_WN, DEFAULT_WU, _hinf_weights
        >>> weights = _hinf_weights(**DEFAULT_WEIGHTS, Wu=DEFAULT_WU, Wn=DEFAULT_WN)
        >>> data = weights.to_json()
        >>> json.loads(json.dumps(data)) == data and data["Wu"] == weights.Wu.tolist()
        True
        """
        return {
            "tau": float(self.tau), "We1_gain": float(self.We1_gain), "We1_zero": float(self.We1_zero),
            "We1_pole": float(self.We1_pole), "We2_gain": float(self.We2_gain), "Wp": float(self.Wp),
            "Wu": np.asarray(self.Wu).tolist(), "Wn": np.asarray(self.Wn).tolist(), "Wd": float(self.Wd),
        }

    def as_dict(self) -> dict[str, FloatArray]:
        """Deprecated: the weights as arrays; :meth:`to_json` gives them as plain JSON types."""
        warnings.warn("HinfWeights.as_dict() is deprecated; use to_json()", DeprecationWarning, stacklevel=2)
        return {name: np.array(value) for name, value in self.to_json().items()}


# --- defaults of the disturbance variant (thesis Section 3.4) ---------------------------------------
# Tuning of the disturbance variant (by hand, scripted grid searches on the controller with its UDE): from the
# nominal weights, the Wd_shape gain (0.1 - 3 N m) and corner (0.3 - 3 rad/s), Wn_d (0.005 - 0.3 N m) and the
# W_e1 zero (1.7 - 4.5 rad/s) were swept on the "thesis" truth plant with roll_doublet(disturbances=True), and
# checked on "design" and "sideslip". Wn_d = 0.005, or a shaping gain >= 1 N m, makes the controller lean on d^
# at high frequency, where the estimate carries the actuator lag the UDE does not model, and the loop on the
# truth plants goes unstable (at 3.7 Hz); Wn_d <= 0.03 leaves a slow loop mode (|z| > 0.99). The defaults sit in
# the middle of the box gain 0.2 - 0.3 N m, corner 0.8 - 1.25 rad/s, Wn_d 0.08 - 0.12 N m, zero 1.7 - 2.4 rad/s,
# where every grid point passes (|e_phi| at 31 s and at the end < 0.09 deg, commands < 50 % of the limits),
# and settle fastest there. W_e1's zero moved to 2 rad/s (the k (0.5 s + 1) / (5 s + 1) shape of
# docs/theory/baseline-controllers.md); its DC gain 10 and pole 0.09 rad/s (near-integral action) and all the
# other weights are the nominal ones.
DISTURBANCE_DEFAULT_WEIGHTS: dict[str, float] = {**DEFAULT_WEIGHTS, "We1_zero": 2.0}
"""Scalar default weights of :func:`design_hinf_disturbance` (the nominal ones but ``We1_zero = 2``)."""
DISTURBANCE_DEFAULT_WU = DEFAULT_WU
"""Default weights of ``[delta_a_cmd, delta_r_cmd]`` of the disturbance variant (the nominal ones)."""
DISTURBANCE_DEFAULT_WN = DEFAULT_WN
"""Default sensor-noise weights of ``[p, r, phi]`` of the disturbance variant (the nominal ones)."""
DEFAULT_WD_SHAPE = (0.25, 1.0)
"""``(gain [N m], corner [rad/s])`` of the torque shaping ``W_d(s) = gain / (s / corner + 1)`` (both torques)."""
DEFAULT_WN_D = (0.1, 0.1)
"""Noise weights [N m] of the estimates ``[d^_L, d^_N]`` as measurements of the controller."""


# --- validation ---------------------------------------------------------------------------------
def _nonnegative(name: str, value: object, *, positive: bool = False, why: str = "") -> float:
    number = real_float(name, value)
    if not np.isfinite(number) or number < 0.0 or (positive and number == 0.0):
        kind = "positive" if positive else "non-negative"
        raise InvalidValueError(f"{name} must be a finite {kind} number{why}; got {value!r}")
    return number


def _weight_vector(name: str, value: ArrayLike, size: int, meaning: str, why: str) -> FloatArray:
    array = real_array(name, value)
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,):
        raise DimensionError(f"{name} must be a scalar or ({size},) {meaning}; got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise InvalidValueError(f"{name} must hold finite positive weights{why}; got {array.tolist()}")
    return array


def _hinf_weights(tau: float, We1_gain: float, We1_zero: float, We1_pole: float, We2_gain: float, Wp: float,
                  Wu: ArrayLike, Wn: ArrayLike, Wd: float) -> HinfWeights:
    """Validated :class:`HinfWeights` (the errors name the argument)."""
    return HinfWeights(
        tau=_nonnegative("tau", tau, positive=True),
        We1_gain=_nonnegative("We1_gain", We1_gain, positive=True),
        We1_zero=_nonnegative("We1_zero", We1_zero, positive=True),
        We1_pole=_nonnegative("We1_pole", We1_pole, positive=True),
        We2_gain=_nonnegative("We2_gain", We2_gain),
        Wp=_nonnegative("Wp", Wp),
        Wu=readonly(_weight_vector("Wu", Wu, 2, "(aileron, rudder)", " (D12 must have full column rank)")),
        Wn=readonly(_weight_vector("Wn", Wn, 3, "(p, r, phi)", " (D21 must have full row rank)")),
        Wd=_nonnegative("Wd", Wd, positive=True,
                        why=" (the input disturbance makes the roll integrator visible to w)"),
    )


def _shape_weights(Wd_shape: object) -> tuple[float, float]:
    try:
        items: tuple[object, ...] = tuple(Wd_shape)  # type: ignore[arg-type]
    except TypeError as exc:
        raise InvalidValueError(f"Wd_shape must be a pair (gain [N m], corner [rad/s]); got {Wd_shape!r}") from exc
    if len(items) != 2:
        raise DimensionError(f"Wd_shape must be a pair (gain [N m], corner [rad/s]); got {len(items)} entries")
    gain = _nonnegative("Wd_shape gain", items[0], positive=True)
    corner = _nonnegative("Wd_shape corner", items[1], positive=True)
    return gain, corner
