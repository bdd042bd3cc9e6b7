"""Analysis of simulation results: comparison metrics and theory properties."""

from .comparison import Comparison, ComparisonRun
from .metrics import RollDoubletMetrics, roll_doublet_metrics, settling_time, washout

__all__ = ["Comparison", "ComparisonRun", "RollDoubletMetrics", "roll_doublet_metrics", "settling_time", "washout"]
