"""``uavtrack estimate``: attitude and wind estimation on flight logs, with targets and baselines (spec §11.4)."""

from .outputs import ATTITUDE_COLUMNS, WIND_COLUMNS, write_estimate
from .runner import AHRS_TUNED_NOISES, COMPARABLE, EstimateRun, parse_drop_gps, run_estimate
from .targets import Target, generic_targets, swisslog_targets, thor_targets

__all__ = [
    "AHRS_TUNED_NOISES",
    "ATTITUDE_COLUMNS",
    "COMPARABLE",
    "WIND_COLUMNS",
    "EstimateRun",
    "Target",
    "generic_targets",
    "parse_drop_gps",
    "run_estimate",
    "swisslog_targets",
    "thor_targets",
    "write_estimate",
]
