"""The black-box baseline of ``uavtrack identify``: an N4SID subspace model of the same order.

``nfoursid`` (Van Overschee & De Moor 1994, the PO-MOESP variant of Verhaegen & Verdult 2007) fits a
discrete state-space model to the same identification segments, fed with the same surface positions (the
commands through the known actuator and the identified delay) and scored the same way as ours: on the
validation windows, with its initial states, a constant input offset per segment and the same sensor
offsets fitted by least squares (:func:`uavtrack.estimation.identification.windows.fit_windows`). Its
states have no meaning, so every initial state is free; our model is shown scored both ways.

``nfoursid`` imports pandas and matplotlib, so it lives here, above the numerics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ...errors import InvalidValueError, MissingDependencyError
from ...estimation.identification.windows import DiscreteLTI, WindowData, fit_windows, nrmse_fit_percent

__all__ = ["SubspaceBaseline", "subspace_baseline"]

BLOCK_ROWS = 20
"""Block rows of the Hankel matrices (0.4 s of past and future at 50 Hz)."""


@dataclass(frozen=True)
class SubspaceBaseline:
    """The N4SID model and its NRMSE fits (per output) on the identification and validation windows."""

    model: DiscreteLTI
    order: int
    identification_fit: FloatArray
    validation_fit: FloatArray | None


def _n4sid(u: FloatArray, y: FloatArray, order: int) -> DiscreteLTI:
    try:
        import pandas as pd
        from nfoursid.nfoursid import NFourSID
        from nfoursid.utils import Decomposition, Utils
    except ImportError as exc:  # pragma: no cover - the ident extra is in the lock
        raise MissingDependencyError("the subspace baseline needs nfoursid: pip install 'uavtrack[ident]'") from exc

    class ThinNFourSID(NFourSID):
        """``NFourSID`` with a thin SVD of the observability estimate (the same numbers; memory linear in N).

        ``nfoursid`` 1.0 takes the full SVD of a (block rows x N) matrix, whose N x N right factor needs
        8 N^2 bytes (1.8 GB for 300 s at 50 Hz) and is then cut to its first ``rank`` rows.
        """

        def _get_observability_matrix_decomposition(self) -> Decomposition:
            u_hankel = Utils.block_hankel_matrix(self.u_array, self.num_block_rows)
            y_hankel = Utils.block_hankel_matrix(self.y_array, self.num_block_rows)
            observability = self.R32 @ np.linalg.pinv(self.R22) @ np.concatenate([u_hankel, y_hankel])
            left, values, right = np.linalg.svd(observability, full_matrices=False)
            rank = self.x_dim
            return Decomposition(left[:, :rank], np.diag(values[:rank]), right[:rank, :])

    inputs = [f"u{j}" for j in range(u.shape[1])]
    outputs = [f"y{j}" for j in range(y.shape[1])]
    frame = pd.DataFrame(np.hstack([u, y]), columns=inputs + outputs)
    method = ThinNFourSID(frame, output_columns=outputs, input_columns=inputs, num_block_rows=BLOCK_ROWS)
    method.subspace_identification()
    space, _ = method.system_identification(rank=order)
    B = np.asarray(space.b, dtype=float)
    D = np.asarray(space.d, dtype=float)
    return DiscreteLTI(A=np.asarray(space.a, dtype=float), B=B, C=np.asarray(space.c, dtype=float), D=D, K=B, Dk=D)


def _positions_only(data: WindowData) -> WindowData:
    """The windows with the surface positions as inputs (ours get the commands and simulate the actuator)."""
    if data.positions is None:
        raise InvalidValueError("the baseline needs the windows' surface positions (window_data(positions=...))")
    return WindowData(u=data.positions, y=data.y, segment=data.segment, start_index=data.start_index)


def subspace_baseline(identification: WindowData, validation: WindowData | None, order: int, weights: FloatArray,
                      offset_outputs: tuple[int, ...]) -> SubspaceBaseline:
    """Fit an N4SID model of ``order`` states to the identification windows and score it.

    The windows of each segment are joined back (they are consecutive) and de-meaned per segment before
    the subspace fit; the scoring fits the offsets again.

    Parameters
    ----------
    identification, validation : WindowData
        Windows with the surface positions as inputs (validation may be None).
    order : int
        Number of states.
    weights : ndarray, shape (q,)
        Output weights of the scoring.
    offset_outputs : tuple of int
        Outputs with a per-segment offset.

    Returns
    -------
    SubspaceBaseline
    """
    identification = _positions_only(identification)
    validation = None if validation is None else _positions_only(validation)
    u_parts, y_parts = [], []
    for segment in np.unique(identification.segment):
        mine = identification.segment == segment
        u = identification.u[mine].reshape(-1, identification.u.shape[2])
        y = identification.y[mine].reshape(-1, identification.y.shape[2])
        u_parts.append(u - u.mean(axis=0))
        y_parts.append(y - y.mean(axis=0))
    model = _n4sid(np.vstack(u_parts), np.vstack(y_parts), order)

    def score(data: WindowData) -> FloatArray:
        fit = fit_windows(model, data, weights, offset_outputs)
        return nrmse_fit_percent(data.y, fit.simulated)

    return SubspaceBaseline(model=model, order=order, identification_fit=score(identification),
                            validation_fit=None if validation is None else score(validation))
