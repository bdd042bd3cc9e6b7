"""uavtrack: optimal tracking control and state estimation of small UAVs.

The curated public API; the subpackages hold the rest (``uavtrack.linalg``, ``uavtrack.models``,
``uavtrack.design``, ``uavtrack.sim``, ``uavtrack.analysis``, ``uavtrack.reporting``,
``uavtrack.experiments``).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .analysis import roll_doublet_metrics, settling_time
from .design import (
    LQTracker,
    NoPrestabilization,
    PolePlacement,
    PrestabilizeLQR,
    design_lq_tracker,
    finite_horizon_lq_tracker,
    finite_horizon_lqr,
)
from .errors import (
    DimensionError,
    InfeasibleAttenuationError,
    InvalidValueError,
    LogFormatError,
    NotStabilizableError,
    RiccatiError,
    UavtrackError,
)
from .linalg import DareDiagnosis, diagnose_dare, solve_dare
from .models import LinearSystem
from .models.plant import SampledPlant
from .models.ultrastick import NOMINAL, design_model, truth_plant
from .sim import PlantBatch, Scenario, SimulationResult, roll_doublet, simulate

__all__ = [
    "NOMINAL",
    "DareDiagnosis",
    "DimensionError",
    "InfeasibleAttenuationError",
    "InvalidValueError",
    "LQTracker",
    "LinearSystem",
    "LogFormatError",
    "NoPrestabilization",
    "NotStabilizableError",
    "PlantBatch",
    "PolePlacement",
    "PrestabilizeLQR",
    "RiccatiError",
    "SampledPlant",
    "Scenario",
    "SimulationResult",
    "UavtrackError",
    "__version__",
    "design_lq_tracker",
    "design_model",
    "diagnose_dare",
    "finite_horizon_lq_tracker",
    "finite_horizon_lqr",
    "roll_doublet",
    "roll_doublet_metrics",
    "settling_time",
    "simulate",
    "solve_dare",
    "truth_plant",
]
