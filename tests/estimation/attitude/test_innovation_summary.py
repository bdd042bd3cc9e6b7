"""The innovation summary's lag-1 correlation: a constant stretch gives NaN, not a warning."""

from __future__ import annotations

import math

import numpy as np

from uavtrack.estimation.attitude.result import _nis_row, innovation_array
from uavtrack.estimation.attitude.updates import INNOVATION_COLUMNS


def _rows(nu: list[float]) -> np.ndarray:
    raw = np.zeros((len(nu), len(INNOVATION_COLUMNS)))
    column = INNOVATION_COLUMNS.index
    raw[:, column("dof")] = 1.0
    raw[:, column("s_0")] = 4.0
    raw[:, column("accepted")] = 1.0
    raw[:, column("nu_0")] = nu
    raw[:, column("nis")] = np.square(nu) / 4.0
    return innovation_array(raw)


def test_a_constant_stretch_has_no_lag1_correlation() -> None:
    # the first four values equal: corrcoef's first series has zero spread (a noiseless log's innovations);
    # pyproject's filterwarnings turns a RuntimeWarning into a failure here
    row = _nis_row(_rows([0.0, 0.0, 0.0, 0.0, 1.0]), "GRAVITY", 2)
    assert math.isnan(row["lag1_autocorrelation"])


def test_an_alternating_sequence_has_lag1_correlation_minus_one() -> None:
    row = _nis_row(_rows([1.0, -1.0, 1.0, -1.0, 1.0, -1.0]), "GRAVITY", 2)
    assert abs(row["lag1_autocorrelation"] + 1.0) < 1e-12
