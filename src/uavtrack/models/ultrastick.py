"""The Ultrastick 25e lateral-directional models (thesis eqs. 1.3 and 1.7; docs/theory/ultrastick-model.md).

Every number is a cited constant from the public, flight-identified UMN UAV-lab data, as
collected with its derivation in the project's Ultrastick data set (docs/theory/ultrastick-model.md,
data provenance; sources: UASLab/OpenFlight ``UltraStick25e_config.m`` and UASLab/OpenFlightAnalysis
``UltraStick25e_Lin17.mat``, MIT licensed). The thesis' own Table 1.1 is not public.

Sign convention: ``delta_a > 0`` gives ``p > 0`` (UMN's ``Lda`` and ``Nda`` negated);
``delta_r > 0`` is trailing edge left, giving ``Ndr < 0`` as in the UMN data.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from .._types import FloatArray
from ..conventions import DEG
from ..errors import InvalidValueError
from .linear import (
    LinearSystem,
    append_output_filter,
    first_order_washout,
    pade_delay,
    second_order_lag,
    series,
)
from .plant import SampledPlant

# --- sampling, delay, limits, actuators, washout (docs/theory/ultrastick-model.md) -------------
SAMPLE_TIME = 0.04
"""Control sample time [s] (25 Hz)."""
INPUT_DELAY = 0.2
"""Input delay [s]: a 5-sample delay in simulation, a 2nd-order Padé model in design."""
INPUT_DELAY_STEPS = 5
"""The input delay in whole samples at :data:`SAMPLE_TIME`."""
AILERON_LIMIT = 25.0 * DEG
"""Aileron saturation [rad]."""
RUDDER_LIMIT = 10.0 * DEG
"""Rudder saturation [rad]."""
INPUT_LIMITS = np.array([AILERON_LIMIT, RUDDER_LIMIT])
"""``[delta_a, delta_r]`` limits [rad]."""
ACTUATOR_NATURAL_FREQUENCY = 2.0 * np.pi * 4.0
"""Servo natural frequency [rad/s] (4 Hz; the thesis' time constant 0.0398 s = 1 / (2 pi 4 Hz))."""
ACTUATOR_DAMPING = 0.7
"""Servo damping ratio."""
MEASURED_SERVO_NATURAL_FREQUENCY = 2.0 * np.pi * 5.94211
"""UMN HS225BB measured servo bandwidth [rad/s] (OpenFlight ``Config_Servo.m``)."""
MEASURED_SERVO_DAMPING = 0.8
"""Damping of the measured-servo preset (UMN's own guess)."""
WASHOUT_CORNER = 15.0
"""Yaw-rate washout ``s / (s + 15)`` corner [rad/s]."""

# --- inertias and the disturbance matrix (thesis eq. 1.3) -------------------------------------
IX, IZ, IXZ = 0.07151, 0.15364, 0.014
"""Roll and yaw inertias and product of inertia [kg m^2] (OpenFlight ``UltraStick25e_config.m``)."""
_GAMMA = IX * IZ - IXZ**2
DISTURBANCE_MATRIX = np.array([[IZ, IXZ], [IXZ, IX]]) / _GAMMA
"""``G`` rows of ``p'`` and ``r'`` for the torques ``[d_L, d_N]`` [N m] (``[[14.2381, 1.2974], [1.2974, 6.6269]]``)."""


@dataclass(frozen=True)
class LateralParameters:
    """Stability and control derivatives of the 3-state lateral model (thesis eq. 1.3), per rad."""

    Lp: float
    Lr: float
    Np: float
    Nr: float
    Lda: float
    Ldr: float
    Nda: float
    Ndr: float

    def __post_init__(self) -> None:
        for item in fields(self):
            try:
                value = float(getattr(self, item.name))
            except (TypeError, ValueError) as exc:
                raise InvalidValueError(f"{item.name} must be a number; got {getattr(self, item.name)!r}") from exc
            if not np.isfinite(value):
                raise InvalidValueError(f"{item.name} must be finite; got {value}")
            object.__setattr__(self, item.name, value)

    def scaled(self, **factors: float) -> LateralParameters:
        """Copy with some derivatives multiplied by factors, e.g. ``scaled(Lp=1.3)``."""
        values = asdict(self)
        for name, factor in factors.items():
            if name not in values:
                raise InvalidValueError(f"unknown derivative {name!r}; known: {tuple(values)}")
            values[name] *= _finite_factor(name, factor)
        return LateralParameters(**values)

    def state_matrix(self) -> FloatArray:
        """``A`` of ``x = [p, r, phi]``."""
        return np.array([[self.Lp, self.Lr, 0.0], [self.Np, self.Nr, 0.0], [1.0, 0.0, 0.0]])

    def input_matrix(self) -> FloatArray:
        """``B`` of ``u = [delta_a, delta_r]``."""
        return np.array([[self.Lda, self.Ldr], [self.Nda, self.Ndr], [0.0, 0.0]])


MOD1 = LateralParameters(Lp=-15.1466, Lr=3.1693, Np=0.4838, Nr=-2.6118,
                         Lda=138.6031, Ldr=-4.4365, Nda=-10.1906, Ndr=-72.6731)
"""UMN 17 m/s linearization rescaled to 16 m/s (damping ~ V, control ~ V^2)."""
MOD2 = LateralParameters(Lp=-17.0399, Lr=3.5654, Np=0.5442, Nr=-2.9383,
                         Lda=175.4195, Ldr=-5.6149, Nda=-12.8975, Ndr=-91.9768)
"""UMN 17 m/s linearization rescaled to 18 m/s."""
NOMINAL = LateralParameters(Lp=-16.0933, Lr=3.3673, Np=0.5140, Nr=-2.7750,
                            Lda=157.0113, Ldr=-5.0257, Nda=-11.5441, Ndr=-82.3249)
"""(MOD1 + MOD2) / 2, as the thesis defines the nominal model."""
MOD3 = LateralParameters(Lp=-11.2653, Lr=4.7143, Np=1.0280, Nr=-1.9425,
                         Lda=109.5289, Ldr=-7.0117, Nda=-16.1060, Ndr=-57.4287)
"""Synthetic worst corner (17 m/s values times 0.7 / 1.4 / 2.0 factors), not identified."""

def _finite_factor(name: str, factor: object) -> float:
    """A finite scaling factor for :meth:`LateralParameters.scaled`."""
    try:
        value = float(factor)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"factor of {name} must be a number; got {factor!r}") from exc
    if not np.isfinite(value):
        raise InvalidValueError(f"factor of {name} must be finite; got {factor!r}")
    return value


PARAMETER_SETS: dict[str, LateralParameters] = {"MOD1": MOD1, "MOD2": MOD2, "NOMINAL": NOMINAL, "MOD3": MOD3}
"""The four parameter sets by name."""

DEFAULT_UNCERTAINTY = {"Lp": 0.3, "Lr": 0.4, "Np": 1.0, "Nr": 0.4, "Lda": 0.3, "Ldr": 0.5, "Nda": 0.5, "Ndr": 0.5}
"""Half-widths (fractions of NOMINAL) of the default uniform Monte Carlo box."""

# UMN 4-state model [v, p, r, phi] at 17 m/s (derived_models.17_linearization), delta_a sign flipped.
SIDESLIP_A = np.array([
    [-0.872591, 0.896756, -16.818943, 9.79068],
    [-2.823361, -16.093282, 3.367333, 0.0],
    [1.701517, 0.514002, -2.775022, 0.0],
    [0.0, 1.0, 0.055111, 0.0],
])
"""``A`` of the UMN 4-state lateral model at 17 m/s (Dutch roll 5.6 rad/s, damping 0.33)."""
SIDESLIP_B = np.array([[0.0, 5.302141], [156.469879, -5.008374], [-11.504284, -82.041062], [0.0, 0.0]])
"""``B`` of the 4-state model for ``[delta_a, delta_r]`` (uavtrack sign of ``delta_a``)."""

STATES = ("p", "r", "phi")
INPUTS = ("delta_a", "delta_r")
DISTURBANCES = ("d_L", "d_N")
TRACKED = ("phi", "r_bar")
"""Tracked outputs of the design model: roll angle and washed-out yaw rate."""


def lateral_model(params: LateralParameters = NOMINAL, *,
                  disturbance: FloatArray = DISTURBANCE_MATRIX) -> LinearSystem:
    """Continuous 3-state model ``[p, r, phi]`` (thesis eq. 1.3), outputs ``p, r, phi``.

    ``disturbance`` is the 2 x 2 block of ``G`` (rows ``p'``, ``r'``; default :data:`DISTURBANCE_MATRIX`).
    """
    G = np.vstack([disturbance, np.zeros((1, 2))])
    return LinearSystem(A=params.state_matrix(), B=params.input_matrix(), C=np.eye(3), G=G,
                        state_names=STATES, input_names=INPUTS, output_names=STATES,
                        disturbance_names=DISTURBANCES)


def sideslip_model(*, A: FloatArray = SIDESLIP_A, B: FloatArray = SIDESLIP_B,
                   disturbance: FloatArray = DISTURBANCE_MATRIX) -> LinearSystem:
    """Continuous 4-state model ``[v, p, r, phi]`` (default the UMN one at 17 m/s), outputs ``p, r, phi``.

    ``A`` (4, 4) and ``B`` (4, 2) default to :data:`SIDESLIP_A` and :data:`SIDESLIP_B`, ``disturbance``
    (the ``p'``, ``r'`` block of ``G``) to :data:`DISTURBANCE_MATRIX`.
    """
    G = np.vstack([np.zeros((1, 2)), disturbance, np.zeros((1, 2))])
    C = np.eye(4)[1:]
    return LinearSystem(A=A, B=B, C=C, G=G, state_names=("v", *STATES),
                        input_names=INPUTS, output_names=STATES, disturbance_names=DISTURBANCES)


def design_model(params: LateralParameters = NOMINAL, dt: float = SAMPLE_TIME,
                 delay: float = INPUT_DELAY, *, washout: float = WASHOUT_CORNER,
                 disturbance: FloatArray = DISTURBANCE_MATRIX) -> LinearSystem:
    """The 8-state augmented design model (thesis eq. 1.7), ZOH-discretized at ``dt``.

    States ``[p, r, phi, delta_a_z1, delta_a_z2, delta_r_z1, delta_r_z2, r_washout]`` (plant,
    Padé states per input, washout); inputs the commanded surfaces ``[delta_a_cmd, delta_r_cmd]``;
    disturbances ``[d_L, d_N]``; outputs ``C_r`` for ``[phi, r_bar]``. See
    docs/theory/ultrastick-model.md (delay, washout, parameter sets).

    Parameters
    ----------
    params : LateralParameters
        Lateral derivatives (default :data:`NOMINAL`, the mean of MOD1 and MOD2).
    dt : float
        Sample time [s] (default :data:`SAMPLE_TIME`, 0.04 s).
    delay : float
        Input delay [s] of the second-order Padé approximation (default :data:`INPUT_DELAY`, 0.2 s).
    washout : float
        Corner [rad/s] of the yaw-rate washout (default :data:`WASHOUT_CORNER`, 15 rad/s).
    disturbance : ndarray, shape (2, 2)
        Rows ``p'``, ``r'`` of ``G`` for ``[d_L, d_N]`` (default :data:`DISTURBANCE_MATRIX`).

    Returns
    -------
    LinearSystem
        Discrete model with ``A`` (8, 8), ``B`` (8, 2), ``G`` (8, 2) and ``C`` (2, 8).

    Examples
    --------
    >>> import numpy as np
    >>> from uavtrack.models.ultrastick import design_model
    >>> model = design_model()
    >>> model.A.shape, model.B.shape, model.G.shape, model.C.shape
    ((8, 8), (8, 2), (8, 2), (2, 8))
    >>> model.output_names
    ('phi', 'r_bar')
    >>> bool(np.isclose(np.abs(np.linalg.eigvals(model.A)).max(), 1.0))  # the roll integrator
    True
    """
    delayed = series(pade_delay(delay, INPUTS), lateral_model(params, disturbance=disturbance))
    washed = append_output_filter(delayed, first_order_washout(washout, "r", "r_bar"), ["r"])
    order = (*STATES, "delta_a_z1", "delta_a_z2", "delta_r_z1", "delta_r_z2", "r_washout")
    return washed.reorder_states(order).select_outputs(TRACKED).discretize(dt)


TRUTH_PLANTS = ("design", "thesis", "sideslip")
"""Plant ids of the linear truth models."""


def truth_plant(kind: str, params: LateralParameters = NOMINAL, *, dt: float = SAMPLE_TIME,
                natural_frequency: float = ACTUATOR_NATURAL_FREQUENCY,
                damping: float = ACTUATOR_DAMPING, delay_steps: int = INPUT_DELAY_STEPS,
                delay: float = INPUT_DELAY, washout: float = WASHOUT_CORNER,
                disturbance: FloatArray = DISTURBANCE_MATRIX, input_limits: FloatArray = INPUT_LIMITS,
                sideslip: LinearSystem | None = None, actuator: LinearSystem | None = None) -> SampledPlant:
    """A truth plant for simulation, measuring ``[p, r, phi]``.

    ``design``
        the design model itself (Padé delay of ``delay``, washout state inside, no extra delay);
    ``thesis``
        the 3-state plant with 2nd-order actuators and a ``delay_steps``-sample delay (thesis Fig. 1.2);
    ``sideslip``
        the 4-state model ``sideslip`` (default :func:`sideslip_model`, the UMN one at 17 m/s) with the
        same actuators and delay (``params`` unused).

    ``actuator`` replaces the second-order lag of ``natural_frequency`` and ``damping`` by another
    continuous actuator system from ``[delta_a_cmd, delta_r_cmd]`` to ``[delta_a, delta_r]`` (its
    states follow the airframe's). The defaults of every keyword are the package's constants.
    """
    if kind == "design":
        model = design_model(params, dt, delay, washout=washout, disturbance=disturbance)
        measured = model.with_outputs(np.eye(model.n)[:3], names=STATES)
        return SampledPlant(measured, 0, input_limits, "design")
    if kind not in TRUTH_PLANTS:
        raise InvalidValueError(f"kind must be one of {TRUTH_PLANTS}; got {kind!r}")
    if kind == "thesis":
        airframe = lateral_model(params, disturbance=disturbance)
    else:
        airframe = sideslip_model(disturbance=disturbance) if sideslip is None else sideslip
    lag = second_order_lag(natural_frequency, damping, INPUTS) if actuator is None else actuator
    actuated = series(lag, airframe)
    actuator_states = actuated.state_names[:lag.n]
    actuated = actuated.reorder_states((*airframe.state_names, *actuator_states))
    return SampledPlant(actuated.discretize(dt), delay_steps, input_limits, kind)
