"""``uavtrack estimate``: attitude and wind estimation on flight logs, with targets and baselines.

See docs/theory/attitude-filters.md and docs/index.md (the commands).
"""

from .outputs import ATTITUDE_COLUMNS, WIND_COLUMNS, write_estimate
from .runner import (
    AHRS_TUNED_NOISES,
    COMPARABLE,
    TARGET_SETS,
    EstimateRun,
    estimate_config,
    parse_drop_gps,
    parse_window,
    require_estimate,
    run_estimate,
)
from .targets import Target, generic_targets, is_swisslog1, swisslog_targets, thor_targets

__all__ = [
    "AHRS_TUNED_NOISES",
    "ATTITUDE_COLUMNS",
    "COMPARABLE",
    "TARGET_SETS",
    "WIND_COLUMNS",
    "EstimateRun",
    "Target",
    "estimate_config",
    "generic_targets",
    "is_swisslog1",
    "parse_drop_gps",
    "parse_window",
    "require_estimate",
    "run_estimate",
    "swisslog_targets",
    "thor_targets",
    "write_estimate",
]
