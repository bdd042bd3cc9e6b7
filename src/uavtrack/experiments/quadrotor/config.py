"""Frozen configuration and the weights of the quadrotor experiments (docs/theory/quadrotor-experiments.md)."""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from ..._types import FloatArray
from ...errors import InvalidValueError
from ...models.quadrotor import LUUKKONEN_2011, SAMPLE_TIME

# defined with the quadrotor loop in sim/quadrotor (sim must not import experiments); re-exported here
from ...sim.quadrotor.loop import OUTPUTS_KF as OUTPUTS_KF
from ...sim.quadrotor.loop import PlantName as PlantName

SCENARIOS = ("open-loop", "lqr-finite", "lqr-steady", "track-waypoint", "track-sine", "track-sine-noise",
             "causal-vs-preview", "lqg", "track-yaw", "saturation")
"""Scenario ids in the order A-E of docs/theory/quadrotor-experiments.md (scenarios)."""
DEFAULT_HORIZONS = {"open-loop": 20.0, "lqr-finite": 20.0, "lqr-steady": 20.0}
"""Scenario horizons [s] other than the default 30 s (A-C run 20 s, D and E 30 s)."""
PLANT_CHOICES: dict[str, tuple[PlantName, ...]] = {
    "linear": ("linear",), "nonlinear": ("nonlinear",), "both": ("linear", "nonlinear")}
"""Values of ``--plant`` and the plants they select."""

# --- initial states (the paper's Section III) ---------------------------------------------------
X0_PAPER = np.zeros(12)
X0_PAPER[0:6] = (10.0, 10.0, 10.0, 0.5, 0.5, 0.05)
X0_PAPER.setflags(write=False)
"""The paper's x0: position (10, 10, 10) m, (phi, theta, psi) = (0.5, 0.5, 0.05) rad, at rest."""
X0_HOVER = np.zeros(12)
X0_HOVER[0:3] = 10.0
X0_HOVER.setflags(write=False)
"""``--x0 hover``: level hover at the paper's position (10, 10, 10) m with zero yaw (our choice)."""

# --- output selections (rows of C, as state indices) ---------------------------------------------
OUTPUTS_TRK = (0, 1, 2, 6, 7, 8)
"""TRK outputs: positions and velocities."""
OUTPUTS_TRK7 = (0, 1, 2, 5, 6, 7, 8)
"""TRK7 outputs: positions, yaw and velocities."""


def selector(outputs: tuple[int, ...]) -> FloatArray:
    """The matrix ``C`` whose rows pick the states ``outputs``."""
    return np.eye(12)[list(outputs)]


def bryson(ranges: list[float] | tuple[float, ...]) -> FloatArray:
    """Bryson's rule ``diag(1 / range_i^2)``."""
    return np.diag(1.0 / np.asarray(ranges, dtype=float) ** 2)


# --- weights (Bryson's rule, our ranges; docs/theory/quadrotor-experiments.md) ------------------
Q_REG = bryson([5.0] * 3 + [0.5] * 3 + [5.0] * 3 + [1.0] * 3)
"""REG state weight ``diag(0.04 I3, 4 I3, 0.04 I3, I3)``."""
R_REG = bryson([1.0, 0.1, 0.1, 0.02])
"""REG input weight ``diag(1, 100, 100, 2500)``."""
QF_FACTOR = 100.0
"""Terminal weights are ``100 Q`` (REG) and ``100 Q_y`` (TRK, TRK7)."""
Q_REG_A = bryson([2.0] * 3 + [0.5] * 3 + [2.0] * 3 + [1.0] * 3)
"""REG-A (aggressive) state weight."""
R_TRK = bryson([2.0, 0.1, 0.1, 0.02])
"""Input weight of TRK, TRK7, CAUSAL and REG-A ``diag(0.25, 100, 100, 2500)``."""
R_REG_A = R_TRK
Q_Y_TRK = bryson([2.0] * 6)
"""TRK output weight ``0.25 I6``."""
Q_Y_TRK7 = bryson([2.0, 2.0, 2.0, 0.2, 2.0, 2.0, 2.0])
"""TRK7 output weight (yaw range 0.2 rad, weight 25)."""
SIGMA_W = np.array([0.01] * 3 + [0.002] * 3 + [0.02] * 3 + [0.002] * 3)
"""Per-step process-noise standard deviations (D3)."""
SIGMA_V = np.array([0.05] * 3 + [0.01] * 3)
"""Sensor-noise standard deviations (E2)."""
W_PROCESS = np.diag(SIGMA_W**2)
V_SENSOR = np.diag(SIGMA_V**2)
for _array in (Q_REG, R_REG, Q_REG_A, R_TRK, Q_Y_TRK, Q_Y_TRK7, SIGMA_W, SIGMA_V, W_PROCESS, V_SENSOR):
    _array.setflags(write=False)

SINE_PERIOD = 7.0
"""Period of the D2 sine reference [s] (the paper's)."""
SWEEP_PERIODS = (7.0, 14.0, 28.0, 56.0)
"""Periods of the causal-vs-preview sweep [s]."""
MONTE_CARLO_RUNS = 200
"""Monte Carlo runs of track-sine-noise (linear plant, batched); the RMS is also reported over the first 50."""
SATURATION_CASE3_OMEGA_MAX = 700.0
"""Rotor limit of saturation case 3 [rad/s] (thrust-to-weight 1.27)."""

MAX_STEPS = 36_000
"""Most control steps of one scenario run (3600 s at the 0.1 s sample time), checked before any work.

The largest arrays grow with the step count ``N``: track-sine-noise keeps the 12 states of its
200-run Monte Carlo (``200 x 12 x 8`` bytes, 19.2 kB per step), causal-vs-preview runs ``2 N``
steps with a preview tracker's ``(2 N + 1, 12, 12)`` Riccati matrices (2.3 kB per step); at the
bound that is about 0.7 GB and 0.2 GB, and the nonlinear runs take minutes."""
MAX_HORIZON_S = MAX_STEPS * SAMPLE_TIME
"""The longest ``--horizon`` [s] at the default sample time (:data:`MAX_STEPS` steps)."""


def step_memory_bytes(steps: int) -> int:
    """Bytes of the largest arrays of a run of ``steps`` steps (the Monte Carlo states, see :data:`MAX_STEPS`)."""
    return (MONTE_CARLO_RUNS * 12 * 8) * (steps + 1)


@dataclass(frozen=True)
class QuadrotorConfig:
    """Options of one ``uavtrack quadrotor`` scenario run (the CLI options).

    Parameters
    ----------
    scenario : str
        Scenario id (one of :data:`SCENARIOS`).
    plants : tuple of {"linear", "nonlinear"}
        Plants to run on (``saturation`` always uses the nonlinear plant).
    seed : int
        Seed of the noise draws (``numpy.random.default_rng(seed)``; Monte Carlo through ``SeedSequence``).
    horizon : float or None
        Horizon [s]; ``None`` is the scenario default (20 s for A-C, 30 s for D and E).
    amp : float
        Sine amplitude ``A_s`` [m].
    omega_max : float
        Rotor speed limit [rad/s].
    gyro : bool
        Gyroscopic rotor term in the nonlinear model.
    kf_inflate : float
        Factor on the velocity and rate blocks of the Kalman filter's ``W`` on the nonlinear plant.
    x0 : {"paper", "hover"}
        Initial state.
    dt : float
        Sample time [s].
    """

    scenario: str
    plants: tuple[PlantName, ...] = ("linear", "nonlinear")
    seed: int = 0
    horizon: float | None = None
    amp: float = 5.0
    omega_max: float = 1000.0
    gyro: bool = True
    kf_inflate: float = 1.0
    x0: Literal["paper", "hover"] = "paper"
    dt: float = SAMPLE_TIME

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise InvalidValueError(f"scenario must be one of {', '.join(SCENARIOS)}; got {self.scenario!r}")
        if not self.plants or any(p not in ("linear", "nonlinear") for p in self.plants):
            raise InvalidValueError(f"plants must be a non-empty tuple of 'linear'/'nonlinear'; got {self.plants!r}")
        for name in ("omega_max", "kf_inflate", "dt"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidValueError(f"{name} must be a positive number; got {value!r}")
        if self.horizon is not None and not (np.isfinite(self.horizon) and self.horizon >= self.dt):
            raise InvalidValueError(f"horizon (--horizon) must be a finite number of seconds, at least one sample "
                                    f"({self.dt} s); got {self.horizon!r}")
        if self.steps > MAX_STEPS:
            raise InvalidValueError(
                f"horizon (--horizon) must be at most {MAX_STEPS * self.dt:g} s ({MAX_STEPS} steps of {self.dt:g} s, "
                f"about {step_memory_bytes(MAX_STEPS) / 1e9:.1f} GB of scenario arrays); got {self.horizon_s:g} s "
                f"({self.steps} steps, about {step_memory_bytes(self.steps) / 1e9:.3g} GB)")
        if not (np.isfinite(self.amp) and self.amp >= 0):
            raise InvalidValueError(f"amp must be a non-negative number [m]; got {self.amp!r}")
        if self.seed < 0:
            raise InvalidValueError(f"seed must be a whole number >= 0; got {self.seed!r}")
        if self.x0 not in ("paper", "hover"):
            raise InvalidValueError(f"x0 must be 'paper' or 'hover'; got {self.x0!r}")

    @property
    def horizon_s(self) -> float:
        """The horizon in seconds (the option or the scenario default)."""
        return DEFAULT_HORIZONS.get(self.scenario, 30.0) if self.horizon is None else float(self.horizon)

    @property
    def steps(self) -> int:
        """Number of control steps ``N = horizon / dt``."""
        return max(1, round(self.horizon_s / self.dt))

    @property
    def initial_state(self) -> FloatArray:
        """The initial state selected by ``x0``."""
        return (X0_PAPER if self.x0 == "paper" else X0_HOVER).copy()

    @property
    def params(self) -> Any:
        """The Luukkonen parameter set with this ``omega_max``."""
        from dataclasses import replace

        return replace(LUUKKONEN_2011, omega_max=self.omega_max)

    def to_json(self) -> dict[str, Any]:
        """The configuration as plain JSON types (what :func:`json.dumps` writes), with the resolved horizon
        ``horizon_s``, the step count ``steps`` and the ``parameter_set`` name.

        Examples
        --------
        >>> import json
        >>> data = QuadrotorConfig(scenario="lqr-steady").to_json()
        >>> json.loads(json.dumps(data)) == data and data["steps"] > 0
        True
        """
        data = asdict(self)
        data.update(plants=list(self.plants), horizon_s=self.horizon_s, steps=self.steps,
                    parameter_set=LUUKKONEN_2011.name)
        return data

    def as_dict(self) -> dict[str, Any]:
        """Deprecated name of :meth:`to_json`."""
        warnings.warn("QuadrotorConfig.as_dict() is deprecated; use to_json()", DeprecationWarning, stacklevel=2)
        return self.to_json()
