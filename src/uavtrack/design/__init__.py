"""Controller designs: the causal LQ tracker, finite-horizon LQ, pre-stabilization."""

from .controller import Controller, ModelBasedController, StateReconstruction, saturate
from .finite_horizon import (
    FiniteHorizonLQR,
    FiniteHorizonTracker,
    PreviewTrackerController,
    finite_horizon_lq_tracker,
    finite_horizon_lqr,
)
from .lq_tracker import LeastSquaresTrackingWarning, LQTracker, LQTrackerController, design_lq_tracker
from .prestabilize import (
    NoPrestabilization,
    PolePlacement,
    Prestabilization,
    PrestabilizeLQR,
    prestabilizing_gain,
)
from .weights import TrackingWeights, tracking_weights

__all__ = [
    "Controller",
    "FiniteHorizonLQR",
    "FiniteHorizonTracker",
    "LQTracker",
    "LQTrackerController",
    "LeastSquaresTrackingWarning",
    "ModelBasedController",
    "NoPrestabilization",
    "PolePlacement",
    "Prestabilization",
    "PrestabilizeLQR",
    "PreviewTrackerController",
    "StateReconstruction",
    "TrackingWeights",
    "design_lq_tracker",
    "finite_horizon_lq_tracker",
    "finite_horizon_lqr",
    "prestabilizing_gain",
    "saturate",
    "tracking_weights",
]
