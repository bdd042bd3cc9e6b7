"""Lateral-directional system identification from flight logs (docs/theory/identification.md).

- :mod:`.channels`: the lateral channels of a log on one time base, surfaces in the package's signs;
- :mod:`.structure`: the 4-state (with sideslip) or 3-state model and its fixed kinematic terms;
- :mod:`.actuator`: surface positions from commands through the known actuator and the delay;
- :mod:`.windows`: models scored on re-initialised windows, nuisance parameters by linear least squares;
- :mod:`.equation_error`: start values by regression on smoothed derivatives;
- :mod:`.output_error`: the output-error fit;
- :mod:`.covariance`: Cramér-Rao and coloured-residual standard errors;
- :mod:`.lateral`: the whole method, :func:`identify_lateral`.
"""

from .actuator import surface_positions
from .channels import LateralChannels, lateral_channels
from .covariance import ParameterCovariance, parameter_covariance
from .lateral import ActuatorSpec, IdentificationOptions, LateralIdentification, identify_lateral
from .structure import LateralStructure
from .windows import DiscreteLTI, WindowData, fit_windows, nrmse_fit_percent, window_data

__all__ = [
    "ActuatorSpec",
    "DiscreteLTI",
    "IdentificationOptions",
    "LateralChannels",
    "LateralIdentification",
    "LateralStructure",
    "ParameterCovariance",
    "WindowData",
    "fit_windows",
    "identify_lateral",
    "lateral_channels",
    "nrmse_fit_percent",
    "parameter_covariance",
    "surface_positions",
    "window_data",
]
