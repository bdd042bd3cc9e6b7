"""Parameter covariance of an output-error fit, corrected for coloured residuals.

The Cramér-Rao bound ``M^-1`` (``M = J^T J``, the Fisher information of the weighted residuals) holds
for white residuals; real residuals are coloured by model-structure error, turbulence and unmodelled
dynamics, and ``M^-1`` then understates the uncertainty, often by a factor of 2 to 5 (Morelli & Klein
1997; Klein & Morelli 2006, Sec. 6.5). The corrected covariance is::

    Cov = M^-1 ( sum_i sum_j J_i^T R(i - j) J_j ) M^-1

with ``R(tau)`` the residuals' estimated auto- and cross-covariance at lag ``tau`` and ``J_i`` the rows of
the sensitivity matrix at sample ``i``; windows are independent (lags never cross a window).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray

__all__ = ["ParameterCovariance", "parameter_covariance"]


@dataclass(frozen=True)
class ParameterCovariance:
    """White (Cramér-Rao) and coloured-residual covariances of the fitted parameters, shape (P, P)."""

    white: FloatArray
    coloured: FloatArray
    max_lag: int

    @property
    def standard_errors(self) -> FloatArray:
        """Coloured-residual standard errors (P,)."""
        return np.sqrt(np.clip(np.diag(self.coloured), 0.0, None))

    @property
    def white_standard_errors(self) -> FloatArray:
        """Cramér-Rao standard errors (P,)."""
        return np.sqrt(np.clip(np.diag(self.white), 0.0, None))

    @property
    def correlation(self) -> FloatArray:
        """Correlation matrix of :attr:`coloured`."""
        s = self.standard_errors
        with np.errstate(divide="ignore", invalid="ignore"):
            out = self.coloured / np.outer(s, s)
        return np.asarray(np.where(np.outer(s, s) > 0, out, 0.0))


def parameter_covariance(jacobian: FloatArray, residual: FloatArray, *, max_lag: int | None = None
                         ) -> ParameterCovariance:
    """Covariances of parameters from the Jacobian (W, L, q, P) and residuals (W, L, q), both weighted.

    Parameters
    ----------
    jacobian : ndarray, shape (W, L, q, P)
        Sensitivities of the weighted residuals to the parameters.
    residual : ndarray, shape (W, L, q)
        Weighted residuals at the optimum.
    max_lag : int or None
        Largest lag of ``R(tau)`` (default ``L - 1``).

    Returns
    -------
    ParameterCovariance

    Examples
    --------
    White residuals: the two covariances agree (to sampling error).

    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> J = rng.normal(size=(20, 100, 1, 2)); e = rng.normal(size=(20, 100, 1))
    >>> c = parameter_covariance(J, e, max_lag=10)
    >>> bool(np.allclose(c.standard_errors, c.white_standard_errors, rtol=0.2))
    True
    """
    J = np.asarray(jacobian, dtype=float)
    e = np.asarray(residual, dtype=float)
    W, L, q, P = J.shape
    N = W * L * q
    flat = J.reshape(N, P)
    M = flat.T @ flat
    M_inv = np.linalg.pinv(M)
    dof = max(N - P, 1)
    white = M_inv * float(e.ravel() @ e.ravel()) / dof
    lag_limit = L - 1 if max_lag is None else min(max_lag, L - 1)
    samples = W * L
    omega = np.zeros((P, P))
    for tau in range(lag_limit + 1):
        R = np.einsum("wka,wkb->ab", e[:, : L - tau], e[:, tau:]) / samples
        RJ = np.einsum("ab,wkbq->wkaq", R, J[:, tau:])
        term = np.einsum("wkap,wkaq->pq", J[:, : L - tau], RJ)
        omega += term if tau == 0 else term + term.T
    coloured = M_inv @ omega @ M_inv
    return ParameterCovariance(white=white, coloured=0.5 * (coloured + coloured.T), max_lag=lag_limit)
