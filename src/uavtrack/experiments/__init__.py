"""Experiments: named jobs with frozen configurations, and the writers of their output folders."""

from ..analysis.comparison import Comparison, ComparisonRun
from .compare import COMPARED, default_configs, resolve_plants, run_comparison
from .config import LQTrackerConfig, PrestabilizationConfig, load_lq_tracker_config

__all__ = [
    "COMPARED",
    "Comparison",
    "ComparisonRun",
    "LQTrackerConfig",
    "PrestabilizationConfig",
    "default_configs",
    "load_lq_tracker_config",
    "resolve_plants",
    "run_comparison",
]
