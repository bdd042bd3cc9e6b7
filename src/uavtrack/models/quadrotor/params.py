"""Quadrotor constants, parameters (Luukkonen 2011; quadrotor paper Section II.A) and ``SingularAttitudeError``."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..._types import FloatArray
from ..._validation import positive_scalar
from ...conventions import DEG
from ...errors import InvalidValueError, UavtrackError
from ...status import RunStatus

SAMPLE_TIME = 0.1
"""Control sample time Δt [s] (quadrotor paper Section III)."""
STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "x_dot", "y_dot", "z_dot", "phi_dot", "theta_dot", "psi_dot")
"""Names of the 12 states ``[xi; eta; xi'; eta']`` (docs/theory/quadrotor-experiments.md, conventions)."""
INPUT_NAMES = ("T", "tau_phi", "tau_theta", "tau_psi")
"""Names of the 4 absolute inputs of the nonlinear model."""
DELTA_INPUT_NAMES = ("dT", "tau_phi", "tau_theta", "tau_psi")
"""Names of the inputs ``δu = u - u*`` of the hover linearization."""
ROTOR_SPINS = np.array([-1.0, 1.0, -1.0, 1.0])
"""Spin signs ``s_i`` of rotors 1..4 about ``z_B`` implied by the yaw-torque row (Luukkonen 2011)."""
ROTOR_SPINS.setflags(write=False)
SINGULAR_COS_THETA = 1e-6
""":func:`dynamics` raises :class:`SingularAttitudeError` when ``|cos theta|`` is below this."""
PITCH_LIMIT = 85.0 * DEG
"""Pitch magnitude at which :func:`simulate_nonlinear` stops with ``SingularAttitude`` (an integrator event)."""
DIVERGENCE_POSITION = 1e3
"""Position norm [m] beyond which :func:`simulate_nonlinear` stops with ``diverged``."""

Status = RunStatus
"""Alias of :class:`uavtrack.status.RunStatus` (kept for old imports); quadrotor runs end ``OK``,
``SINGULAR_ATTITUDE`` or ``DIVERGED``."""


class SingularAttitudeError(UavtrackError, ArithmeticError):
    """The ZYX Euler-angle kinematics are singular (``|cos theta| < 1e-6``, gimbal lock).

    Defined here (not in :mod:`uavtrack.errors`); it derives from :class:`uavtrack.errors.UavtrackError`
    and :class:`ArithmeticError`.
    """


# --- parameters (Luukkonen 2011) ---------------------------------------------------------------
_NONNEGATIVE = ("I_M", "A_x", "A_y", "A_z")


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters of the quadrotor (Luukkonen 2011; docs/theory/quadrotor-experiments.md, parameters).

    Parameters
    ----------
    g : float
        Gravity [m/s^2].
    m : float
        Mass [kg].
    l : float
        Arm length, centre to rotor [m].
    k : float
        Thrust coefficient, ``f = k omega^2`` [N s^2/rad^2].
    b : float
        Rotor drag-torque coefficient, ``tau = b omega^2`` [N m s^2/rad^2].
    I_M : float
        Rotor inertia of the gyroscopic term [kg m^2] (may be 0).
    Ixx, Iyy, Izz : float
        Principal body inertias [kg m^2].
    A_x, A_y, A_z : float
        Linear drag coefficients [kg/s] (may be 0).
    omega_max : float
        Rotor speed limit [rad/s] (our choice, 1000 rad/s).
    name : str
        Label of the parameter set.

    Raises
    ------
    InvalidValueError
        A parameter that is not finite, or not strictly positive (``I_M`` and the drags: negative),
        naming the parameter.
    """

    g: float = 9.81
    m: float = 0.468
    l: float = 0.225  # noqa: E741 (Luukkonen's symbol)
    k: float = 2.980e-6
    b: float = 1.140e-7
    I_M: float = 3.357e-5
    Ixx: float = 4.856e-3
    Iyy: float = 4.856e-3
    Izz: float = 8.801e-3
    A_x: float = 0.25
    A_y: float = 0.25
    A_z: float = 0.25
    omega_max: float = 1000.0
    name: str = "luukkonen2011"

    def __post_init__(self) -> None:
        for item in fields(self):
            if item.name == "name":
                continue
            value = getattr(self, item.name)
            if item.name in _NONNEGATIVE:
                number = _nonnegative_scalar(item.name, value)
            else:
                number = positive_scalar(item.name, value)
            object.__setattr__(self, item.name, number)

    @property
    def inertia(self) -> FloatArray:
        """Body inertia ``I = diag(Ixx, Iyy, Izz)`` [kg m^2]."""
        return np.diag([self.Ixx, self.Iyy, self.Izz])

    @property
    def drag(self) -> FloatArray:
        """Drag matrix ``A_D = diag(A_x, A_y, A_z)`` [kg/s]."""
        return np.diag([self.A_x, self.A_y, self.A_z])

    @property
    def hover_thrust(self) -> float:
        """Hover thrust ``m g`` [N]."""
        return self.m * self.g


def _nonnegative_scalar(name: str, value: float) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be a non-negative number; got {value!r}") from exc
    if not np.isfinite(number) or number < 0.0:
        raise InvalidValueError(f"{name} must be a finite non-negative number; got {value!r}")
    return number


LUUKKONEN_2011 = QuadrotorParams()
"""The parameter set of Luukkonen (2011) (docs/theory/quadrotor-experiments.md), ``omega_max = 1000 rad/s``."""

