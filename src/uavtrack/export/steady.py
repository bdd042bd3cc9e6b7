"""The bumpless start of an exported controller: its own steady state at an operating point.

With the measurement ``y`` and the reference ``r`` held constant and the command unsaturated, the linear form
(:mod:`uavtrack.sim.robust.linear_form`) has the fixed point

    m = (A + B_u C) m + (B_y + B_u D_y) y + (B_now + B_next + B_u (D_now + D_next)) r,

so ``m = M_y y + M_r r`` with ``M = (I - A - B_u C)^-1 [...]``. Started there, the controller's first command is
the command it would give after resting at that operating point for ever: no bump on engagement. When
``I - A - B_u C`` is singular (an integrator or another mode at 1 in the controller's own loop), there is no unique
steady state; the start then falls back to zero memory and :attr:`BumplessStart.steady` says so.

A controller with a roll-error integrator (:mod:`uavtrack.export.piecewise`) has no unique steady state of
its own loop (the integrator rests wherever the error is zero), so :func:`piecewise_start` takes the
integrator from the plant instead: ``x_I = N r`` is its value in the closed-loop steady state of the design
model at the reference ``r = r_now`` (integrating branch, unsaturated), and the other memory states are the
controller's own steady state with the integrator held at that value (frozen branch). At a trimmed operating
point of the design model this is the closed loop's steady memory, so the first command is the steady one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from .._validation import readonly
from ..sim.robust.linear_form import LinearForm
from .piecewise import PiecewiseForm

__all__ = ["SINGULAR_CONDITION", "BumplessStart", "bumpless_start", "piecewise_start"]

SINGULAR_CONDITION = 1e10
"""Condition number of ``I - A - B_u C`` above which the steady state is taken as not unique."""


@dataclass(frozen=True, eq=False)
class BumplessStart:
    """``memory = M_y y + M_r r_now`` (zero matrices when ``steady`` is False) and why."""

    M_y: FloatArray
    M_r: FloatArray
    steady: bool
    reason: str

    def memory(self, y: FloatArray, r_now: FloatArray) -> FloatArray:
        """The start memory at the operating point ``(y, r_now)``."""
        return self.M_y @ np.asarray(y, dtype=float) + self.M_r @ np.asarray(r_now, dtype=float)


def bumpless_start(form: LinearForm) -> BumplessStart:
    """The steady-state start of ``form`` (module docstring), or the zero start when none is unique.

    Parameters
    ----------
    form : LinearForm
        The controller's linear form.

    Returns
    -------
    BumplessStart
        The matrices ``M_y (n_c, p)``, ``M_r (n_c, 2)`` and whether they are the steady state.

    Examples
    --------
    >>> from uavtrack.experiments.config import CONFIGS
    >>> from uavtrack.sim.robust.linear_form import linear_form
    >>> form = linear_form(CONFIGS["lq-tracker"]().controller(), n_measured=3)
    >>> start = bumpless_start(form)
    >>> start.steady, start.M_y.shape, start.M_r.shape
    (True, (5, 3), (5, 2))
    >>> m = start.memory(np.array([0.0, 0.0, 0.1]), np.array([0.1, 0.0]))
    >>> u = form.C @ m + form.D_y @ [0.0, 0.0, 0.1] + (form.D_now + form.D_next) @ [0.1, 0.0]
    >>> bool(np.allclose(form.A @ m + form.B_y @ [0.0, 0.0, 0.1] + (form.B_now + form.B_next) @ [0.1, 0.0]
    ...                  + form.B_u @ u, m))
    True
    """
    nc = form.A.shape[0]
    loop = np.eye(nc) - form.A - form.B_u @ form.C
    rhs_y = form.B_y + form.B_u @ form.D_y
    rhs_r = form.B_now + form.B_next + form.B_u @ (form.D_now + form.D_next)
    condition = float(np.linalg.cond(loop))
    if not np.isfinite(condition) or condition > SINGULAR_CONDITION:
        zero_y, zero_r = np.zeros_like(rhs_y), np.zeros_like(rhs_r)
        return BumplessStart(readonly(zero_y), readonly(zero_r), False,
                             f"I - A - B_u C is singular (condition {condition:.2g}): the controller has no unique "
                             "steady state, so init sets the memory to zero")
    M_y, M_r = np.linalg.solve(loop, rhs_y), np.linalg.solve(loop, rhs_r)
    return BumplessStart(readonly(M_y), readonly(M_r), True,
                         f"init sets the memory to the steady state of the operating point (condition of "
                         f"I - A - B_u C: {condition:.3g})")


def piecewise_start(form: PiecewiseForm, A_p: FloatArray, B_p: FloatArray, measured: tuple[int, ...]
                    ) -> BumplessStart:
    """The start of a conditional-integration controller: the integrator from the design model (module docstring).

    Parameters
    ----------
    form : PiecewiseForm
        The controller's piecewise form.
    A_p, B_p : arrays (n, n), (n, m)
        The discrete design model ``x+ = A_p x + B_p u``.
    measured : tuple of int
        The design-model states the controller measures (``y = x[measured]``).

    Returns
    -------
    BumplessStart
        ``memory = M_y y + M_r r_now``; ``steady`` False (zero start) when the design model's closed loop or the
        controller's loop with the integrator held has no unique steady state.

    Examples
    --------
    >>> from uavtrack.experiments.config import CONFIGS, MEASURED_STATES
    >>> from uavtrack.export.piecewise import piecewise_form
    >>> settings = CONFIGS["integral-ff"]()
    >>> form, model = piecewise_form(settings.controller()), settings.model()
    >>> start = piecewise_start(form, model.A, model.B, MEASURED_STATES)
    >>> start.steady, start.M_y.shape, start.M_r.shape, bool(np.all(start.M_y[form.integrator] == 0))
    (True, (6, 3), (6, 2), True)
    """
    linear, held = form.integrating, form.frozen
    nc, p, nr = form.n_memory, linear.D_y.shape[1], linear.D_now.shape[1]
    n = A_p.shape[0]
    C_p = np.eye(n)[list(measured)]
    D = linear.D_now + linear.D_next
    A_cl = np.block([[A_p + B_p @ linear.D_y @ C_p, B_p @ linear.C],
                     [(linear.B_y + linear.B_u @ linear.D_y) @ C_p, linear.A + linear.B_u @ linear.C]])
    B_cl = np.vstack([B_p @ D, linear.B_now + linear.B_next + linear.B_u @ D])
    loop = np.eye(n + nc) - A_cl
    others = [i for i in range(nc) if i != form.integrator]
    own = np.eye(nc) - held.A - held.B_u @ held.C
    own_oo = own[np.ix_(others, others)]
    conditions = (float(np.linalg.cond(loop)), float(np.linalg.cond(own_oo)) if others else 1.0)
    if not all(np.isfinite(c) and c <= SINGULAR_CONDITION for c in conditions):
        return BumplessStart(readonly(np.zeros((nc, p))), readonly(np.zeros((nc, nr))), False,
                             f"no unique steady state (conditions {conditions[0]:.2g}, {conditions[1]:.2g}), so init "
                             "sets the memory to zero")
    N = np.linalg.solve(loop, B_cl)[n + form.integrator]  # (nr,): x_I of the closed-loop steady state per r
    rhs_y = held.B_y + held.B_u @ held.D_y
    rhs_r = held.B_now + held.B_next + held.B_u @ (held.D_now + held.D_next)
    rhs_r = rhs_r - own[:, [form.integrator]] @ N[None, :]  # the held integrator as an input of the other rows
    M_y, M_r = np.zeros((nc, p)), np.zeros((nc, nr))
    M_r[form.integrator] = N
    if others:
        M_y[others] = np.linalg.solve(own_oo, rhs_y[others])
        M_r[others] = np.linalg.solve(own_oo, rhs_r[others])
    return BumplessStart(readonly(M_y), readonly(M_r), True,
                         f"init sets the integrator m[{form.integrator}] to its value in the design model's "
                         "closed-loop steady state at r_now and the other memory to the controller's own steady "
                         f"state with the integrator held (conditions {conditions[0]:.3g}, {conditions[1]:.3g})")
