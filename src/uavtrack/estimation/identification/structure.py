"""The lateral-directional model structure that identification fits (docs/theory/identification.md).

With a sideslip measurement the 4-state model ``x = [v, p, r, phi]`` (v in m/s) of the aircraft-model
files is fitted::

    v'   = Yv v + Yp p + Yr r + Yphi phi + Yda delta_a + Ydr delta_r
    p'   = Lv v + Lp p + Lr r            + Lda delta_a + Ldr delta_r
    r'   = Nv v + Np p + Nr r            + Nda delta_a + Ndr delta_r
    phi' =          p + phi_r r

The kinematic entries ``Yp = V sin(alpha)``, ``Yr = -V cos(alpha)``, ``Yphi = g cos(theta)`` and
``phi_r = tan(theta)`` come from the trim (airspeed, angle of attack, pitch angle); the remaining 13
stability and control derivatives are free (Klein & Morelli 2006, Sec. 3.6 and 7.2, fix the kinematic
terms the same way). Without sideslip the 3-state model ``[p, r, phi]`` of thesis eq. 1.3 with its 8
derivatives is fitted. The surface commands reach the model through the known actuator, which is part of the
sampled model (exact for commands held between samples, as a flight computer holds them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ..._types import FloatArray
from ...errors import InvalidValueError
from .actuator import ActuatorSpec, actuator_system
from .windows import DiscreteLTI

__all__ = ["FOUR_STATE_FREE", "THREE_STATE_FREE", "THREE_STATE_NAMES", "LateralStructure"]

GRAVITY = 9.80665
"""Standard gravity [m/s^2]."""
FOUR_STATE_FREE = ("Yv", "Yda", "Ydr", "Lv", "Lp", "Lr", "Lda", "Ldr", "Nv", "Np", "Nr", "Nda", "Ndr")
"""The free derivatives of the 4-state fit."""
THREE_STATE_FREE = ("Lp", "Lr", "Lda", "Ldr", "Np", "Nr", "Nda", "Ndr")
"""The free derivatives of the 3-state fit."""
THREE_STATE_NAMES = ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr")
"""The 3-state derivatives in the order of ``LateralParameters``."""
_CONTROL = {"delta_a": ("Yda", "Lda", "Nda"), "delta_r": ("Ydr", "Ldr", "Ndr")}


@dataclass(frozen=True)
class LateralStructure:
    """Which lateral model is fitted and its fixed kinematic terms.

    Attributes
    ----------
    sideslip : bool
        True: the 4-state model (outputs ``p, r, phi, v``); False: the 3-state one (``p, r, phi``).
    airspeed : float
        Trim airspeed ``V`` [m/s].
    alpha, theta : float
        Trim angle of attack and pitch angle [rad].
    """

    sideslip: bool
    airspeed: float
    alpha: float = 0.0
    theta: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.airspeed) and self.airspeed > 0):
            raise InvalidValueError(f"trim airspeed must be a positive number of m/s; got {self.airspeed}")
        for name in ("alpha", "theta"):
            value = getattr(self, name)
            if not (np.isfinite(value) and abs(value) < np.pi / 3):
                raise InvalidValueError(f"trim {name} must be finite and within +-60 deg; "
                                        f"got {np.degrees(value):.4g} deg")

    @property
    def free(self) -> tuple[str, ...]:
        """Names of the free derivatives."""
        return FOUR_STATE_FREE if self.sideslip else THREE_STATE_FREE

    @property
    def outputs(self) -> tuple[str, ...]:
        """Names of the fitted outputs."""
        return ("p", "r", "phi", "v") if self.sideslip else ("p", "r", "phi")

    @property
    def kinematics(self) -> dict[str, float]:
        """The fixed entries ``Yp, Yr, Yphi, phi_r`` (4-state) or ``{}``."""
        if not self.sideslip:
            return {}
        return {"Yp": self.airspeed * float(np.sin(self.alpha)), "Yr": -self.airspeed * float(np.cos(self.alpha)),
                "Yphi": GRAVITY * float(np.cos(self.theta)), "phi_r": float(np.tan(self.theta))}

    def control_names(self, surface: str) -> tuple[str, ...]:
        """The derivatives of ``surface`` ("delta_a" or "delta_r") in this structure."""
        return tuple(name for name in _CONTROL[surface] if name in self.free)

    def matrices(self, values: dict[str, float]) -> tuple[FloatArray, FloatArray]:
        """Continuous ``A`` and ``B`` from derivative ``values`` (every free name).

        Examples
        --------
        >>> s = LateralStructure(sideslip=False, airspeed=17.0)
        >>> A, B = s.matrices(dict.fromkeys(s.free, 1.0))
        >>> A.tolist()
        [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
        """
        v = values
        if not self.sideslip:
            A = np.array([[v["Lp"], v["Lr"], 0.0], [v["Np"], v["Nr"], 0.0], [1.0, 0.0, 0.0]])
            B = np.array([[v["Lda"], v["Ldr"]], [v["Nda"], v["Ndr"]], [0.0, 0.0]])
            return A, B
        k = self.kinematics
        A = np.array([
            [v["Yv"], k["Yp"], k["Yr"], k["Yphi"]],
            [v["Lv"], v["Lp"], v["Lr"], 0.0],
            [v["Nv"], v["Np"], v["Nr"], 0.0],
            [0.0, 1.0, k["phi_r"], 0.0],
        ])
        B = np.array([[v["Yda"], v["Ydr"]], [v["Lda"], v["Ldr"]], [v["Nda"], v["Ndr"]], [0.0, 0.0]])
        return A, B

    def sampled(self, values: dict[str, float], dt: float, actuator: ActuatorSpec) -> DiscreteLTI:
        """The model with its actuators, sampled exactly at ``dt`` for held commands.

        States ``[x, a]``: the airframe's ``x`` (``[v, p, r, phi]`` or ``[p, r, phi]``, physical, so that a
        window starts from measured values) and the actuator states ``a`` (:func:`.actuator.actuator_system`,
        whose positions drive ``x``); inputs the delayed surface commands; outputs :attr:`outputs`. The
        constants are one unknown forcing per dynamic equation (``v'``, ``p'``, ``r'``): trim surface
        offsets, asymmetric thrust, the mean of the gust forcing of a segment.
        """
        A, B = self.matrices(values)
        Aa, Ba, Ca = actuator_system(actuator, B.shape[1])
        n, na, m = A.shape[0], Aa.shape[0], B.shape[1]
        dynamic = [0, 1, 2] if self.sideslip else [0, 1]
        k = len(dynamic)
        size = n + na + m + k
        block = np.zeros((size, size))
        block[:n, :n], block[:n, n:n + na] = A, B @ Ca
        block[n:n + na, n:n + na], block[n:n + na, n + na:n + na + m] = Aa, Ba
        block[dynamic, n + na + m + np.arange(k)] = 1.0
        F = expm(block * dt)
        C = np.eye(4)[[1, 2, 3, 0]] if self.sideslip else np.eye(3)  # outputs p, r, phi[, v]
        q = C.shape[0]
        return DiscreteLTI(A=F[:n + na, :n + na], B=F[:n + na, n + na:n + na + m],
                           C=np.hstack([C, np.zeros((q, na))]), D=np.zeros((q, m)), K=F[:n + na, n + na + m:],
                           Dk=np.zeros((q, k)))

    @property
    def initial_from_outputs(self) -> FloatArray:
        """``S`` (n, q) with ``x = S y``: the state from the outputs ``p, r, phi[, v]``."""
        return np.linalg.pinv(np.eye(4)[[1, 2, 3, 0]]) if self.sideslip else np.eye(3)

    def four_state(self, values: dict[str, float]) -> tuple[FloatArray, FloatArray]:
        """``A`` (4, 4) and ``B`` (4, 2) of the 4-state model (4-state structures only)."""
        if not self.sideslip:
            raise InvalidValueError("a 3-state fit has no 4-state model")
        return self.matrices(values)
