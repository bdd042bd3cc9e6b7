"""Multi-mode quaternion attitude EKF with wind / airspeed-scale estimation (thesis Chapter 4).

A whole log at once (:func:`run_attitude_ekf`) or one IMU sample at a time (:class:`AttitudeFilter`,
:func:`init_state` / :func:`step`): the same step underneath.

See docs/theory/attitude-filters.md.
"""

from .config import AttitudeEKFConfig
from .flags import EventReason, Mode, Sensor, StatusFlag, Submode
from .parameters import FilterParameters, filter_parameters
from .registry import ESTIMATORS, estimator, run_estimators
from .replay import run_streaming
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
from .state import FilterState
from .streaming import AttitudeFilter, Calibration, StepOutput, StepSample, init_state, step

__all__ = [
    "BACKENDS",
    "ESTIMATORS",
    "AttitudeEKFConfig",
    "AttitudeFilter",
    "AttitudeResult",
    "Backend",
    "Calibration",
    "EventReason",
    "FilterParameters",
    "FilterState",
    "Mode",
    "ModeEvent",
    "PreparedSamples",
    "Sensor",
    "StatusFlag",
    "StepOutput",
    "StepSample",
    "Submode",
    "WindTrack",
    "available_backends",
    "check_backend",
    "estimator",
    "filter_parameters",
    "init_state",
    "parameter_vector",
    "prepare_samples",
    "run_attitude_ekf",
    "run_estimators",
    "run_prepared",
    "run_ref42",
    "run_streaming",
    "step",
]
