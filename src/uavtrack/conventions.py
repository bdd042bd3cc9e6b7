"""Conventions used everywhere in uavtrack (written once, here).

Units
    SI units and radians inside the package. Degrees appear only in reports, tables and in
    command-line options whose name ends in ``_deg``.
Frames
    NED world frame, FRD body frame; ``R_nb`` maps body vectors to NED.
Quaternions
    Hamilton convention, scalar first, unit norm, stored as ``(..., 4)`` arrays named ``q_wxyz``.
Feedback sign
    ``u = u_ff - K x``: a gain ``K`` is stabilizing when ``A - B K`` is stable. Every design
    returns its gains in this sign.
Shapes
    Vectors are 1-D ``(n,)``, trajectories ``(T, n)``, batches lead: ``(N, T, n)``. Matrices act
    as ``x @ K.T`` so that batches need no reshape. ``n`` states, ``m`` inputs, ``r`` tracked
    outputs, ``q`` disturbances.
Randomness
    Only through an explicit :class:`numpy.random.Generator`. Monte Carlo streams come from
    ``numpy.random.SeedSequence(seed).spawn(...)`` so that results do not depend on chunking.
Ultrastick lateral channel
    ``delta_a > 0`` gives ``p > 0`` (the UMN data's aileron sign is flipped); ``delta_r > 0`` is
    trailing edge left and gives a negative yaw moment.
"""

from __future__ import annotations

import numpy as np

DEG = np.pi / 180.0
"""One degree in radians: ``angle_rad = angle_deg * DEG``."""

RAD_TO_DEG = 180.0 / np.pi
"""Factor from radians to degrees for reports."""

SCHUR_MARGIN = 1e-9
"""A discrete eigenvalue counts as stable when its modulus is below ``1 - SCHUR_MARGIN``."""

UNIT_CIRCLE_TOL = 1e-6
"""An eigenvalue counts as being on the unit circle when ``| |lambda| - 1 | <= UNIT_CIRCLE_TOL``."""

RANK_RTOL = 1e-9
"""Relative tolerance (to the largest singular value) of the rank tests."""

SYMMETRY_RTOL = 1e-10
"""Relative tolerance (to the matrix norm) of the symmetry check of weights."""

DEFINITENESS_RTOL = 1e-12
"""Relative tolerance (to the matrix norm) of the (semi)definiteness checks of weights."""
