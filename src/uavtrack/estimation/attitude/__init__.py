"""Multi-mode quaternion attitude EKF with wind / airspeed-scale estimation (thesis Chapter 4).

See docs/theory/attitude-filters.md.
"""

from .config import AttitudeEKFConfig
from .flags import EventReason, Mode, Sensor, StatusFlag, Submode
from .result import AttitudeResult, ModeEvent, WindTrack
from .runner import (
    BACKENDS,
    Backend,
    available_backends,
    check_backend,
    parameter_vector,
    run_attitude_ekf,
    run_prepared,
    run_ref42,
)
from .samples import PreparedSamples, prepare_samples

__all__ = [
    "BACKENDS",
    "AttitudeEKFConfig",
    "AttitudeResult",
    "Backend",
    "EventReason",
    "Mode",
    "ModeEvent",
    "PreparedSamples",
    "Sensor",
    "StatusFlag",
    "Submode",
    "WindTrack",
    "available_backends",
    "check_backend",
    "parameter_vector",
    "prepare_samples",
    "run_attitude_ekf",
    "run_prepared",
    "run_ref42",
]
