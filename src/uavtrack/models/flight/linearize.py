"""Lateral derivatives of the trimmed JSBSim Ultrastick by central differences (docs/theory/nonlinear-flight.md).

The aircraft is trimmed in level flight in still air (:meth:`JSBSimAircraft.reset_trimmed`); each
state or surface is then perturbed by ``±step`` in JSBSim's initial condition and the body
accelerations ``v', p', r'`` that JSBSim computes at that point (``run_ic``, no integration) are
differenced. The result holds the 4-state model ``x = [v, p, r, phi]``, ``u = [delta_a, delta_r]``
(the structure of the UMN ``latmod``, the "sideslip" model of docs/theory/ultrastick-model.md) and its truncation to the
package's 3-state derivatives ``Lp ... Ndr`` (thesis eq. 1.3, package signs: ``delta_a > 0`` rolls
right, ``delta_r > 0`` is trailing edge left). :func:`compare_lateral` sets them against ``NOMINAL``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ..._validation import positive_scalar, readonly
from ...errors import InvalidValueError
from ..ultrastick import NOMINAL, LateralParameters
from .definition import AILERON_LIMIT_RAD, RUDDER_LIMIT_RAD
from .jsbsim_aircraft import FT, JSBSimAircraft, TrimPoint

__all__ = ["DerivativeComparison", "LateralLinearization", "compare_lateral", "linearize_lateral"]

_STATE_IC = ("ic/v-fps", "ic/p-rad_sec", "ic/r-rad_sec", "ic/phi-rad")
_STATE_SCALE = (1.0 / FT, 1.0, 1.0, 1.0)
"""IC units per model unit: v is perturbed in ft/s but the model uses m/s."""
_INPUTS = (("fcs/aileron-cmd-norm", AILERON_LIMIT_RAD), ("fcs/rudder-cmd-norm", RUDDER_LIMIT_RAD))
_RATES = ("accelerations/vdot-ft_sec2", "accelerations/pdot-rad_sec2", "accelerations/rdot-rad_sec2")


def _roll_mode(A: FloatArray) -> float:
    """The fastest real stable eigenvalue (the roll subsidence) of a lateral state matrix."""
    eigenvalues = np.linalg.eigvals(A)
    real = eigenvalues[np.abs(eigenvalues.imag) < 1e-9 * max(1.0, float(np.max(np.abs(eigenvalues))))].real
    return float(np.min(real))


@dataclass(frozen=True)
class LateralLinearization:
    """Lateral linear model of the trimmed nonlinear aircraft.

    Attributes
    ----------
    trim : TrimPoint
        The trimmed flight condition.
    A4, B4 : ndarray
        ``x = [v, p, r, phi]`` (m/s, rad/s, rad/s, rad), ``u = [delta_a, delta_r]`` (rad); ``phi'``
        includes the ``tan(theta) r`` term, as in UMN's linearization.
    parameters : LateralParameters
        The truncated 3-state derivatives ``Lp ... Ndr`` (rows ``p', r'``; package signs).
    roll_mode : float
        Roll-subsidence eigenvalue of ``A4`` [1/s].
    roll_mode_3state : float
        Roll eigenvalue of the 3-state truncation (the one the ``NOMINAL`` model has).
    """

    trim: TrimPoint
    A4: FloatArray
    B4: FloatArray
    parameters: LateralParameters
    roll_mode: float
    roll_mode_3state: float


@dataclass(frozen=True)
class DerivativeComparison:
    """One derivative (or the roll mode) of the linearization against the reference model."""

    name: str
    value: float
    reference: float

    @property
    def relative_error(self) -> float:
        """``(value - reference) / |reference|``."""
        return (self.value - self.reference) / abs(self.reference)


def _accelerations(aircraft: JSBSimAircraft) -> FloatArray:
    fdm = aircraft.fdm
    fdm.run_ic()
    vdot, pdot, rdot = (float(fdm[name]) for name in _RATES)
    return np.array([vdot * FT, pdot, rdot])


def linearize_lateral(
    *, airspeed_mps: float = 17.0, altitude_m: float = 100.0, step: float = 1e-3
) -> LateralLinearization:
    """Linearize the lateral dynamics of the Ultrastick trimmed at ``airspeed_mps`` (still air).

    Parameters
    ----------
    airspeed_mps, altitude_m : float
        Trim point (true airspeed, height above the runway); see :meth:`JSBSimAircraft.reset_trimmed`.
    step : float
        Central-difference step, in (0, 0.05]: rad, rad/s, and m/s for ``v``.

    Returns
    -------
    LateralLinearization
    """
    h = positive_scalar("step", step)
    if h > 0.05:
        raise InvalidValueError(f"step must be in (0, 0.05] (rad, rad/s, m/s); got {step!r}")
    aircraft = JSBSimAircraft()
    trim = aircraft.reset_trimmed(airspeed_mps=airspeed_mps, altitude_m=altitude_m)
    fdm = aircraft.fdm
    A4 = np.zeros((4, 4))
    B4 = np.zeros((4, 2))
    for column, (name, scale) in enumerate(zip(_STATE_IC, _STATE_SCALE, strict=True)):
        nominal = float(fdm[name])
        fdm[name] = nominal + h * scale
        plus = _accelerations(aircraft)
        fdm[name] = nominal - h * scale
        minus = _accelerations(aircraft)
        fdm[name] = nominal
        A4[:3, column] = (plus - minus) / (2.0 * h)
    for column, (name, limit) in enumerate(_INPUTS):
        nominal = float(fdm[name])
        fdm[name] = nominal + h / limit
        plus = _accelerations(aircraft)
        fdm[name] = nominal - h / limit
        minus = _accelerations(aircraft)
        fdm[name] = nominal
        B4[:3, column] = (plus - minus) / (2.0 * h)
    _accelerations(aircraft)
    A4[3] = [0.0, 1.0, math.cos(trim.phi_rad) * math.tan(trim.theta_rad), 0.0]
    parameters = LateralParameters(
        Lp=A4[1, 1], Lr=A4[1, 2], Np=A4[2, 1], Nr=A4[2, 2],
        Lda=B4[1, 0], Ldr=B4[1, 1], Nda=B4[2, 0], Ndr=B4[2, 1],
    )
    return LateralLinearization(
        trim=trim,
        A4=readonly(A4),
        B4=readonly(B4),
        parameters=parameters,
        roll_mode=_roll_mode(A4),
        roll_mode_3state=_roll_mode(parameters.state_matrix()[:2, :2]),
    )


def compare_lateral(
    linearization: LateralLinearization, reference: LateralParameters = NOMINAL
) -> tuple[DerivativeComparison, ...]:
    """Every derivative and the roll mode of ``linearization`` against ``reference`` (default ``NOMINAL``).

    The roll mode of the nonlinear aircraft is that of its 4-state model; the reference's is the roll
    eigenvalue of its 3-state model (thesis eq. 1.3).
    """
    if not isinstance(linearization, LateralLinearization):
        raise InvalidValueError(f"linearization must be a LateralLinearization; got {type(linearization).__name__}")
    if not isinstance(reference, LateralParameters):
        raise InvalidValueError(f"reference must be a LateralParameters; got {type(reference).__name__}")
    ours = linearization.parameters
    rows = [
        DerivativeComparison(name, float(getattr(ours, name)), float(getattr(reference, name)))
        for name in ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr")
    ]
    rows.append(DerivativeComparison("roll_mode", linearization.roll_mode,
                                     _roll_mode(reference.state_matrix()[:2, :2])))
    return tuple(rows)
