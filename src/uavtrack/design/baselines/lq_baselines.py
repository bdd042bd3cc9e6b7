"""Simple LQ and LQ servo baselines (thesis Section 2.5; docs/theory/baseline-controllers.md, Simple LQ and LQ servo).

- Simple LQ: ``u~ = -K (x - x_ref)`` with ``x_ref`` carrying ``phi_ref`` in the roll-angle state
  only; ``K`` the LQR gain of the design model with a weight on ``p``, ``phi`` and ``r_bar``
  (``p`` as a roll-rate limiter).
- LQ servo: the design model augmented with the roll-error integral
  ``x_I[k+1] = x_I[k] + dt (phi - phi_ref)``; LQR weighting ``p``, ``r_bar`` and the integral;
  ``u~ = -K x - K_I x_I``.
"""

from __future__ import annotations

import numpy as np

from ..._types import FloatArray
from ..._validation import positive_scalar, real_float, weight_matrix
from ...errors import InvalidValueError
from ...linalg import solve_dare
from ...models.linear import LinearSystem
from .state_feedback import TRACKED_ROLL, StateFeedbackDesign, finish, require_discrete, roll_integrator_augmented

WASHED_YAW = 1
"""Index of ``r_bar`` among the tracked outputs."""


def _nonnegative(name: str, value: float) -> float:
    number = real_float(name, value, "a finite weight >= 0")
    if not np.isfinite(number) or number < 0.0:
        raise InvalidValueError(f"{name} must be a finite weight >= 0; got {value!r}")
    return number


def _state_index(system: LinearSystem, name: str) -> int:
    if name not in system.state_names:
        raise InvalidValueError(f"the design model has no state {name!r}; states: {system.state_names}")
    return system.state_names.index(name)


def _output_weight(system: LinearSystem, w_p: float, w_phi: float, w_rbar: float) -> FloatArray:
    """``w_p e_p e_p^T + w_phi c_phi^T c_phi + w_rbar c_rbar^T c_rbar`` on the design state."""
    c_p = np.zeros(system.n)
    c_p[_state_index(system, "p")] = 1.0
    c_phi, c_rbar = system.C[TRACKED_ROLL], system.C[WASHED_YAW]
    return w_p * np.outer(c_p, c_p) + w_phi * np.outer(c_phi, c_phi) + w_rbar * np.outer(c_rbar, c_rbar)


def design_simple_lq(system: LinearSystem, *, w_p: float, w_phi: float, w_rbar: float,
                     R: FloatArray) -> StateFeedbackDesign:
    """Design the Simple LQ baseline (docs/theory/baseline-controllers.md, Simple LQ).

    Parameters
    ----------
    system
        Discrete design model with tracked outputs ``[phi, r_bar]``.
    w_p, w_phi, w_rbar
        Weights of the roll rate, the roll error and the washed-out yaw rate (``w_phi > 0``).
    R
        ``(m, m)`` PD input weight (a 1-D array is the diagonal).
    """
    require_discrete("simple-lq", system)
    Q = _output_weight(system, _nonnegative("w_p", w_p), positive_scalar("w_phi", w_phi),
                       _nonnegative("w_rbar", w_rbar))
    R_w = weight_matrix("R", R, system.m, f"(m, m) = ({system.m}, {system.m})", definite=True)
    K = solve_dare(system.A, system.B, Q, R_w, what="the Simple LQ DARE", state_names=system.state_names).K
    K_ref = np.zeros((system.m, system.p))
    K_ref[:, TRACKED_ROLL] = K[:, _state_index(system, "phi")]
    return finish("simple-lq", system, K, np.zeros((system.m, 0)), K_ref, {"Q": Q, "R": R_w})


def design_lq_servo(system: LinearSystem, *, w_p: float, w_rbar: float, w_integral: float,
                    R: FloatArray) -> StateFeedbackDesign:
    """Design the LQ servo baseline (docs/theory/baseline-controllers.md, LQ servo).

    ``w_integral > 0`` weights the roll-error integral, ``w_p`` and ``w_rbar`` the roll rate and
    the washed-out yaw rate; ``R`` is the ``(m, m)`` input weight.
    """
    require_discrete("lq-servo", system)
    n = system.n
    Q_x = _output_weight(system, _nonnegative("w_p", w_p), 0.0, _nonnegative("w_rbar", w_rbar))
    Q = np.zeros((n + 1, n + 1))
    Q[:n, :n] = Q_x
    Q[n, n] = positive_scalar("w_integral", w_integral)
    R_w = weight_matrix("R", R, system.m, f"(m, m) = ({system.m}, {system.m})", definite=True)
    A_a, B_a = roll_integrator_augmented(system, system.A)
    K_a = solve_dare(A_a, B_a, Q, R_w, what="the LQ servo DARE",
                     state_names=(*system.state_names, "roll_error_integral")).K
    return finish("lq-servo", system, K_a[:, :n], K_a[:, n:], np.zeros((system.m, system.p)), {"Q": Q, "R": R_w})
