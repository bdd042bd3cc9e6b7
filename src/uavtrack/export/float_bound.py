"""A bound on how far the single-precision C module can stray from the Python controller (docs/theory/c-export.md).

Along a trajectory of the Python (double) controller, memory ``m_k``, inputs ``y_k, r_k, r_k+1`` and
commands ``u_k``, the float module makes in sample ``k`` the local errors (each a dot product of at most
``K = n_c + p + 2 n_r + m`` terms, with the matrix entries and the inputs rounded to float first; Higham's
``gamma_n = n u / (1 - n u)``, ``u = 2^-24``, with ``n = K + 3``)

    |du_k| <= gamma (|C| |m_k| + |D_y| |y_k| + |D_now| |r_k| + |D_next| |r_k+1|)
    |dm_k| <= gamma (|A| |m_k| + |B_y| |y_k| + |B_now| |r_k| + |B_next| |r_k+1| + |B_u| |u_k|).

The clamp is 1-Lipschitz, so the memory error obeys ``e_k+1 = (A + B_u T_k C) e_k + w_k`` with ``T_k`` diagonal
in ``[0, 1]`` and ``|w_k| <= |B_u| du_k + dm_k``: ``T_k,ii = 1`` where command ``i`` is inside its limit in both
runs, ``0`` where it is clamped in both, and either where the Python demand lies within the bound of a limit
(the float run may be on the other side). In the norm ``||e||_P = ||L^T e||`` (``P = L L^T`` the Lyapunov
matrix of the unsaturated loop, scaled when that loop has a mode on the unit circle) each corner ``T`` of
``{0, 1}^m`` has the gain ``g_T = ||L^T (A + B_u T C) L^-T||``; the norm is convex in ``T``, so sample ``k``
amplifies the error by at most ``lam_k``, the largest ``g_T`` over the corners the sample allows. Hence
``E_0 = 0``, ``E_k+1 = lam_k E_k + || |L^T| (|B_u| du_k + dm_k) ||`` and

    |u_k,i(float) - u_k,i(Python)| <= ||C_i L^-T|| E_k + du_k,i,

a first-order bound (products of rounding errors dropped) that holds sample by sample over the horizon.

A piecewise form (:mod:`uavtrack.export.piecewise`) has two branches ``b`` (integrating, frozen) and a switching
test ``z`` against caps ``c``. :func:`piecewise_float_bound` runs the same recursion with ``L`` from the
integrating branch's unsaturated loop and the corner gains of both branches. The float run takes Python's branch
``b_k`` unless a test value lies within its bound of its cap, ``| |z_k,j| - c_j | <= ||G_j L^-T|| E_k + dz_k,j
+ u |c_j|`` (``dz`` the local rounding of the test, ``u |c_j|`` the rounding of the cap). In such an
*ambiguous* sample the other branch ``b'`` is allowed too, and its candidate adds the jump from evaluating
``b'`` instead of ``b_k`` at the Python point, exactly: ``|sat(d_b') - u_k|`` to the command and
``||L^T (m_b'+ - m_k+1)||`` to ``E``; the bound and ``E`` are the largest over the allowed branches. Alongside,
a componentwise bound ``e_k >= |memory error|`` runs, ``e_k+1 = |A_b| e_k + |B_u,b| t (|C_b| e_k) + |B_u,b| du + dm
+ |jump|`` (``t_i = 0`` where command ``i`` is clamped in both runs, else 1); both are valid, so every
demand and test error is bounded by the smaller of ``||C_i L^-T|| E_k`` and ``|C_i| e_k`` (plus ``du``), and to
first order ``|u_k,i(float) - u_k,i(Python)| <= max_b' (min(||C_b',i L^-T|| E_k, |C_b',i| e_k) + du_b',k,i +
jump_b',k,i)``.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from .._types import FloatArray
from ..sim.robust.linear_form import LinearForm
from .piecewise import PiecewiseForm, branch_step

__all__ = ["FLOAT_UNIT_ROUNDOFF", "corner_gains", "float_command_bound", "piecewise_float_bound"]

FLOAT_UNIT_ROUNDOFF = 2.0**-24 + 2.0**-53
"""Unit roundoff of IEEE single precision, plus double's for the Python side."""


def _norm_factor(form: LinearForm) -> FloatArray:
    """``L`` with ``P = L L^T`` the Lyapunov matrix of ``A + B_u C`` (scaled when its spectral radius is >= 1)."""
    nc = form.A.shape[0]
    unsaturated = form.A + form.B_u @ form.C
    scale = max(1.0, float(np.abs(np.linalg.eigvals(unsaturated)).max())) * 1.001
    P = solve_discrete_lyapunov((unsaturated / scale).T, np.eye(nc))
    return np.linalg.cholesky((P + P.T) / 2)


def corner_gains(form: LinearForm, L: FloatArray | None = None) -> tuple[dict[tuple[int, ...], float], FloatArray]:
    """``({T: g_T}, L)``: the gain of ``A + B_u T C`` in the norm ``||L^T e||`` for each corner ``T`` (0 clamped);
    ``L`` from ``form``'s own unsaturated loop unless given."""
    L = _norm_factor(form) if L is None else L
    L_inv_T = np.linalg.inv(L.T)
    gains = {corner: float(np.linalg.norm(L.T @ (form.A + form.B_u @ np.diag(corner) @ form.C) @ L_inv_T, 2))
             for corner in itertools.product((0, 1), repeat=form.limits.size)}
    return gains, L


def float_command_bound(form: LinearForm, memory: FloatArray, y: FloatArray, r_now: FloatArray, r_next: FloatArray,
                        u: FloatArray) -> FloatArray:
    """The per-sample bound ``(T, m)`` on ``|u(float C) - u(Python)|`` along a Python trajectory (module docstring).

    Parameters
    ----------
    form : LinearForm
        The controller's linear form.
    memory : array (T, n_c)
        The Python controller's memory at the start of each sample.
    y, r_now, r_next, u : arrays (T, p), (T, 2), (T, 2), (T, m)
        Its inputs and commands.

    Returns
    -------
    array (T, m)
        The bound per sample and command.

    Examples
    --------
    >>> from uavtrack.experiments.config import CONFIGS
    >>> from uavtrack.sim.robust.linear_form import linear_form
    >>> form = linear_form(CONFIGS["lq-tracker"]().controller(), n_measured=3)
    >>> T = 4
    >>> bound = float_command_bound(form, np.zeros((T, 5)), np.full((T, 3), 0.1), np.zeros((T, 2)),
    ...                             np.zeros((T, 2)), np.zeros((T, 2)))
    >>> bound.shape, bool(np.all(bound > 0) and np.all(bound < 1e-5))
    ((4, 2), True)
    """
    nu = form.limits.size
    abs_in = [np.abs(np.asarray(a, dtype=float)) for a in (memory, y, r_now, r_next)]
    du, dm = _rounding(form, _gamma(form), abs_in, np.abs(np.asarray(u, dtype=float)))
    gains, L = corner_gains(form)
    local = np.linalg.norm((du @ np.abs(form.B_u).T + dm) @ np.abs(L), axis=1)  # || |L^T| w_k ||
    gain_u = np.linalg.norm(form.C @ np.linalg.inv(L.T), axis=1)  # ||C_i L^-T||
    demand = (np.asarray(memory, dtype=float) @ form.C.T + np.asarray(y, dtype=float) @ form.D_y.T
              + np.asarray(r_now, dtype=float) @ form.D_now.T + np.asarray(r_next, dtype=float) @ form.D_next.T)
    margin = np.abs(np.abs(demand) - form.limits)
    inside = np.abs(demand) <= form.limits
    bound = np.empty_like(du)
    E = 0.0
    for k in range(du.shape[0]):
        bound[k] = gain_u * E + du[k]
        ambiguous = ~(margin[k] > bound[k])  # NaN counts as ambiguous
        choices = [(0, 1) if ambiguous[i] else (int(inside[k, i]),) for i in range(nu)]
        lam = max(gains[corner] for corner in itertools.product(*choices))
        E = lam * E + local[k]
    return bound


_VACUOUS = 1e30
"""Where the componentwise memory bound is capped (it then no longer tightens the norm bound)."""


def _gamma(form: LinearForm) -> float:
    terms = form.A.shape[0] + form.D_y.shape[1] + 2 * form.D_now.shape[1] + form.limits.size + 3
    return terms * FLOAT_UNIT_ROUNDOFF / (1.0 - terms * FLOAT_UNIT_ROUNDOFF)


def _rounding(form: LinearForm, gamma: float, abs_in: list[FloatArray], abs_u: FloatArray
              ) -> tuple[FloatArray, FloatArray]:
    """The rounding of one float step of ``form``: command ``du`` (T, m) and memory ``dm`` (T, n_c) bounds.

    ``abs_in`` are ``|memory|, |y|, |r_now|, |r_next|`` and ``abs_u`` ``|u|`` along the trajectory.
    """
    m, y, rn, rx = abs_in
    du = gamma * (m @ np.abs(form.C).T + y @ np.abs(form.D_y).T + rn @ np.abs(form.D_now).T
                  + rx @ np.abs(form.D_next).T)
    dm = gamma * (m @ np.abs(form.A).T + y @ np.abs(form.B_y).T + rn @ np.abs(form.B_now).T
                  + rx @ np.abs(form.B_next).T + abs_u @ np.abs(form.B_u).T)
    return du, dm


def piecewise_float_bound(form: PiecewiseForm, memory: FloatArray, y: FloatArray, r_now: FloatArray,
                          r_next: FloatArray, u: FloatArray) -> tuple[FloatArray, int]:
    """The per-sample bound on ``|u(float C) - u(Python)|`` of a piecewise form and the ambiguous samples.

    Parameters
    ----------
    form : PiecewiseForm
        The controller's piecewise form.
    memory : array (T, n_c)
        The Python controller's memory at the start of each sample.
    y, r_now, r_next, u : arrays (T, p), (T, 2), (T, 2), (T, m)
        Its inputs and commands.

    Returns
    -------
    bound : array (T, m)
        The bound per sample and command (module docstring).
    ambiguous : int
        The samples where the float run might take the other branch (the bound then adds the jump).

    Examples
    --------
    >>> from uavtrack.experiments.config import CONFIGS
    >>> from uavtrack.export.piecewise import piecewise_form
    >>> form = piecewise_form(CONFIGS["lq-servo"]().controller())
    >>> T = 4
    >>> bound, ambiguous = piecewise_float_bound(form, np.zeros((T, 6)), np.full((T, 3), 0.01), np.zeros((T, 2)),
    ...                                          np.zeros((T, 2)), np.zeros((T, 2)))
    >>> bound.shape, bool(np.all(bound > 0) and np.all(bound < 1e-5)), ambiguous
    ((4, 2), True, 0)
    """
    memory, y, r_now, r_next, u = (np.asarray(a, dtype=float) for a in (memory, y, r_now, r_next, u))
    L = _norm_factor(form.integrating)
    L_inv_T = np.linalg.inv(L.T)
    gamma = _gamma(form.integrating)
    abs_in = [np.abs(a) for a in (memory, y, r_now, r_next)]
    t = form.tests
    z = form.test_values(memory, y, r_now, r_next)
    python_frozen = t.frozen(z)
    dz = gamma * (abs_in[0] @ np.abs(t.G).T + abs_in[1] @ np.abs(t.H_y).T + abs_in[2] @ np.abs(t.H_now).T
                  + abs_in[3] @ np.abs(t.H_next).T)
    gain_z = np.linalg.norm(t.G @ L_inv_T, axis=1)
    test_margin = np.abs(np.abs(z) - t.caps)
    python_next = np.empty_like(memory)
    python_next[:-1] = memory[1:]
    branches = {}
    for frozen in (False, True):
        linear, touch = form.branch(frozen)
        u_b, next_b = branch_step(linear, touch, memory, y, r_now, r_next)
        demand = memory @ linear.C.T + y @ linear.D_y.T + r_now @ linear.D_now.T + r_next @ linear.D_next.T
        du, dm = _rounding(linear, gamma, abs_in, np.abs(u_b))
        gains, _ = corner_gains(linear, L)
        branches[frozen] = {
            "du": du, "gains": gains, "gain_u": np.linalg.norm(linear.C @ L_inv_T, axis=1),
            "local": np.linalg.norm((du @ np.abs(linear.B_u).T + dm) @ np.abs(L), axis=1), "dm": dm,
            "jump_u": np.abs(u_b - u), "next": next_b, "margin": np.abs(np.abs(demand) - linear.limits),
            "inside": np.abs(demand) <= linear.limits}
    nu = form.limits.size
    bound = np.empty_like(u)
    E, e, ambiguous = 0.0, np.zeros(memory.shape[1]), 0
    abs_G = np.abs(t.G)
    for k in range(u.shape[0]):
        test_error = np.minimum(gain_z * E, abs_G @ e) + dz[k] + FLOAT_UNIT_ROUNDOFF * t.caps
        switch = ~(test_margin[k] > test_error)  # NaN counts as ambiguous
        allowed = (bool(python_frozen[k]), not python_frozen[k]) if np.any(switch) else (bool(python_frozen[k]),)
        ambiguous += len(allowed) > 1
        candidates_u, candidates_E, candidates_e = [], [], []
        for frozen in allowed:
            b = branches[frozen]
            linear, _ = form.branch(frozen)
            other = frozen != python_frozen[k]
            jump = b["next"][k] - python_next[k] if other and k + 1 < u.shape[0] else np.zeros_like(e)
            jump_u = b["jump_u"][k] if other else 0.0
            demand_error = np.minimum(b["gain_u"] * E, np.abs(linear.C) @ e) + b["du"][k]
            candidates_u.append(demand_error + jump_u)
            ambiguous_i = ~(b["margin"][k] > demand_error)
            choices = [(0, 1) if ambiguous_i[i] else (int(b["inside"][k, i]),) for i in range(nu)]
            lam = max(b["gains"][corner] for corner in itertools.product(*choices))
            candidates_E.append(lam * E + b["local"][k] + float(np.linalg.norm(L.T @ jump)))
            passing = np.array([max(choice) for choice in choices], dtype=float)  # T_ii <= 1 where it may pass
            candidates_e.append(np.abs(linear.A) @ e + np.abs(linear.B_u) @ (passing * (np.abs(linear.C) @ e))
                                + np.abs(linear.B_u) @ b["du"][k] + b["dm"][k] + np.abs(jump))
        bound[k] = np.max(candidates_u, axis=0)
        E = max(candidates_E)
        e = np.max(candidates_e, axis=0)
        if not np.all(np.isfinite(e)) or e.max() > _VACUOUS:
            e = np.full_like(e, _VACUOUS)  # the componentwise bound says nothing more; the norm bound goes on
    return bound, ambiguous
