"""Pure parts of the LQ and minimax robustness campaigns (Bauer 2013, ch. 5; docs/theory/robustness-campaign.md).

Uncertain parameters, level grids, corner enumeration and Monte Carlo draws, estimator and sensor
effects, Clopper–Pearson bounds of the probability of instability (thesis eq. 5.1) and settling
times. No file I/O and no plotting: the campaign driver lives in
``uavtrack.experiments`` and the batched engine in ``uavtrack.sim``.
"""

from .corners import (
    LAG_CAP,
    LAG_STEP,
    MAX_CORNER_PARAMETERS,
    LevelGrid,
    OffGridLevelWarning,
    check_level,
    corner_count,
    corner_seed,
    corner_signs,
    corner_values,
    lag_time,
    monte_carlo_values,
    parse_levels,
    valid_mask,
)
from .effects import (
    ESTIMATOR_BIAS,
    NOISE_SIGMA,
    SAW_CENTER,
    SAW_GAIN,
    SAW_PERIOD_SAMPLES,
    SAW_TIME_CONSTANT,
    common_noise,
    corner_noise,
    lag_coefficient,
    saw,
    saw_center,
)
from .parameters import LQ_PARAMETERS, MM_PARAMETERS, UncertainParameter, nominal_vector, parameter_index
from .statistics import DOUBLET_WINDOWS, SETTLING_BAND, SettlingTracker, SettlingWindow, clopper_pearson, settling_time

__all__ = [
    "DOUBLET_WINDOWS",
    "ESTIMATOR_BIAS",
    "LAG_CAP",
    "LAG_STEP",
    "LQ_PARAMETERS",
    "MAX_CORNER_PARAMETERS",
    "MM_PARAMETERS",
    "NOISE_SIGMA",
    "SAW_CENTER",
    "SAW_GAIN",
    "SAW_PERIOD_SAMPLES",
    "SAW_TIME_CONSTANT",
    "SETTLING_BAND",
    "LevelGrid",
    "OffGridLevelWarning",
    "SettlingTracker",
    "SettlingWindow",
    "UncertainParameter",
    "check_level",
    "clopper_pearson",
    "common_noise",
    "corner_count",
    "corner_noise",
    "corner_seed",
    "corner_signs",
    "corner_values",
    "lag_coefficient",
    "lag_time",
    "monte_carlo_values",
    "nominal_vector",
    "parameter_index",
    "parse_levels",
    "saw",
    "saw_center",
    "settling_time",
    "valid_mask",
]
