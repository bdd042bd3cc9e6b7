"""The steady-state (DC) gain ``F = C_r (I - Phi)^-1 B`` of the causal trackers and its checks.

The feedforward ``K_r = (K_x2 (I - Phi)^-1 B + I) F^+`` holds a tracked output at a constant
reference only through its row of ``F``. An output whose row is zero (a washed-out or a rate
signal, which is zero in any steady state) gets a zero column of ``K_r``: its constant reference
is not fed forward (it is still followed through the ``S2`` forcing terms). When *every* row is
zero (``B = 0``, or only such outputs are tracked) ``K_r`` would be zero: the designs refuse that.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._types import FloatArray
from ..conventions import RANK_RTOL
from ..errors import InvalidValueError


def zero_dc_gain_outputs(F: FloatArray, C_r: FloatArray, resolvent_B: FloatArray, B: FloatArray,
                         output_names: Sequence[str]) -> tuple[str, ...]:
    """Names of the tracked outputs with zero DC gain from the inputs (zero rows of ``F``).

    A row counts as zero when its norm is at most ``RANK_RTOL`` times the size it would have
    without cancellation, ``||c_i|| ||(I - Phi)^-1 B||_2``.

    Raises
    ------
    InvalidValueError
        When every tracked output has zero DC gain (``F = 0``, so ``K_r`` would be zero); the
        message names the outputs and says whether ``B`` is zero.
    """
    reach = float(np.linalg.norm(resolvent_B, 2)) if resolvent_B.size else 0.0
    zero = [name for row, c_row, name in zip(F, C_r, output_names, strict=True)
            if float(np.linalg.norm(row)) <= RANK_RTOL * float(np.linalg.norm(c_row)) * reach]
    if len(zero) == len(output_names):
        cause = ("B is zero: no input moves the state" if not np.any(B) else
                 "no input moves them at steady state")
        raise InvalidValueError(
            f"the tracked outputs {', '.join(zero)} all have zero DC gain (F = C_r (I - Phi)^-1 B = 0; {cause}), "
            "so no constant reference can be held and K_r would be 0; give inputs that reach the tracked outputs "
            "(B) or track outputs with a nonzero steady-state gain"
        )
    return tuple(zero)
