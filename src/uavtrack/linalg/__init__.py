"""Linear algebra of the designs: Riccati equations, discretization and structural tests."""

from .discretize import pade2_matrices, zoh
from .riccati import (
    DareSolution,
    RiccatiIteration,
    dare_residual,
    dare_residual_matrix,
    iterate_riccati,
    lq_gain,
    riccati_recursion,
    solve_dare,
)
from .solvability import DareDiagnosis, OutputStructure, UnitCircleMode, diagnose_dare, output_structure
from .structure import (
    is_reachable,
    is_schur_stable,
    is_stabilizable,
    matrix_rank,
    pbh_uncontrollable_modes,
    pbh_unobservable_modes,
    reachability_matrix,
    spectral_radius,
)

__all__ = [
    "DareDiagnosis",
    "DareSolution",
    "OutputStructure",
    "RiccatiIteration",
    "UnitCircleMode",
    "dare_residual",
    "dare_residual_matrix",
    "diagnose_dare",
    "is_reachable",
    "is_schur_stable",
    "is_stabilizable",
    "iterate_riccati",
    "lq_gain",
    "matrix_rank",
    "output_structure",
    "pade2_matrices",
    "pbh_uncontrollable_modes",
    "pbh_unobservable_modes",
    "reachability_matrix",
    "riccati_recursion",
    "solve_dare",
    "spectral_radius",
    "zoh",
]
