"""The linear form of a saturating controller, found by probing it.

See docs/theory/robustness-campaign.md (closed-loop assembly, batched engine).

A controller of the package (:class:`~uavtrack.design.controller.ModelBasedController`) is linear apart from
the saturation of its command, which its own memory sees:

    u_k  = sat(C m_k + D_y y_k + D_now r_k + D_next r_{k+1})
    m_k+1 = A m_k + B_y y_k + B_now r_k + B_next r_{k+1} + B_u u_k

:func:`linear_form` recovers these matrices from calls of the controller itself, with its limits removed
(the columns of ``C, D``) and with zero limits (``u = 0``: the columns of ``A, B``); ``B_u`` follows from
the difference. The result is checked against the controller on random, partly saturating inputs. The
engine then applies the shared matrices with ``einsum``, whose per-row result does not depend on how
many corners a chunk holds (docs/theory/robustness-campaign.md: batched engine, determinism).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..._types import FloatArray
from ...design.controller import Controller

__all__ = ["LinearForm", "closed_loop_from_form", "linear_form"]

_PROBE = 1e-3
_CHECK_TOLERANCE = 1e-9


@dataclass(frozen=True, eq=False)
class LinearForm:
    """Matrices of a controller's linear form and its input limits (see the module docstring)."""

    A: FloatArray
    B_y: FloatArray
    B_now: FloatArray
    B_next: FloatArray
    B_u: FloatArray
    C: FloatArray
    D_y: FloatArray
    D_now: FloatArray
    D_next: FloatArray
    limits: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "_command", np.ascontiguousarray(np.hstack([self.C, self.D_y])))
        object.__setattr__(self, "_update", np.ascontiguousarray(np.hstack([self.A, self.B_y, self.B_u])))

    def step(self, memory: FloatArray, y: FloatArray, ref_now: FloatArray, ref_next: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
        """One sample for a batch ``memory (N, n_c)``, ``y (N, p)``: ``(u, memory_next)``."""
        nc, p = self.A.shape[0], self.D_y.shape[1]
        stacked = np.empty((memory.shape[0], nc + p + self.limits.size))
        stacked[:, :nc] = memory
        stacked[:, nc:nc + p] = y
        demand = np.einsum("nj,kj->nk", stacked[:, :nc + p], self._command)  # type: ignore[attr-defined]
        demand += self.D_now @ ref_now + self.D_next @ ref_next
        u = np.clip(demand, -self.limits, self.limits)
        stacked[:, nc + p:] = u
        memory_next = np.einsum("nj,kj->nk", stacked, self._update)  # type: ignore[attr-defined]
        memory_next += self.B_now @ ref_now + self.B_next @ ref_next
        return u, memory_next


def _with_limits(controller: Controller, limits: FloatArray | None) -> Controller:
    variant = copy.copy(controller)
    variant.input_limits = limits  # type: ignore[attr-defined]
    return variant


def linear_form(controller: Controller, n_measured: int, rng_seed: int = 0) -> LinearForm | None:
    """The linear form of ``controller`` (measuring ``n_measured`` signals), or None when it has none.

    None is returned for a controller without ``input_limits`` or whose probed form does not reproduce its
    own steps to 1e-9 (a controller that is not linear-with-saturation).
    """
    limits = getattr(controller, "input_limits", None)
    if limits is None:
        return None
    limits = np.asarray(limits, dtype=float)
    nc = controller.initial_memory(()).shape[-1]
    m = limits.size
    q = nc + n_measured + 4
    basis = _PROBE * np.eye(q)
    memory, y = basis[:, :nc], basis[:, nc:nc + n_measured]
    ref_now, ref_next = basis[:, nc + n_measured:nc + n_measured + 2], basis[:, nc + n_measured + 2:]
    free, zero = _with_limits(controller, None), _with_limits(controller, np.zeros(m))
    columns_u, columns_free, columns_zero = [], [], []
    for i in range(q):  # one probe at a time: the reference is a shared (2,) vector in the protocol
        u, m_free = free.step(memory[i:i + 1], y[i:i + 1], ref_now[i], ref_next[i])
        _, m_zero = zero.step(memory[i:i + 1], y[i:i + 1], ref_now[i], ref_next[i])
        columns_u.append(u[0] / _PROBE)
        columns_free.append(m_free[0] / _PROBE)
        columns_zero.append(m_zero[0] / _PROBE)
    U = np.array(columns_u).T  # (m, q)
    M_free, M_zero = np.array(columns_free).T, np.array(columns_zero).T  # (nc, q)
    B_u = np.linalg.lstsq(U.T, (M_free - M_zero).T, rcond=None)[0].T
    split = np.cumsum([nc, n_measured, 2])
    C, D_y, D_now, D_next = np.split(U, split, axis=1)
    A, B_y, B_now, B_next = np.split(M_zero, split, axis=1)
    form = LinearForm(A=A, B_y=B_y, B_now=B_now, B_next=B_next, B_u=B_u, C=C, D_y=D_y, D_now=D_now,
                      D_next=D_next, limits=limits)
    rng = np.random.default_rng(rng_seed)
    test_memory = rng.normal(scale=0.2, size=(16, nc))
    test_y = rng.normal(scale=0.5, size=(16, n_measured))
    ref_a, ref_b = rng.normal(scale=0.3, size=2), rng.normal(scale=0.3, size=2)
    u_ref, m_ref = controller.step(test_memory, test_y, ref_a, ref_b)
    u_lin, m_lin = form.step(test_memory, test_y, ref_a, ref_b)
    scale = 1.0 + np.abs(m_ref).max()
    if np.abs(u_ref - u_lin).max() > _CHECK_TOLERANCE * scale or np.abs(m_ref - m_lin).max() > _CHECK_TOLERANCE * scale:
        return None
    return form


def closed_loop_from_form(A_p: FloatArray, B_p: FloatArray, C_p: FloatArray, form: LinearForm
                          ) -> tuple[FloatArray, FloatArray]:
    """``A_cl (N, n + n_c, n + n_c)`` and the constant-reference input ``(N, n + n_c, 2)`` of the unsaturated loops.

    With ``y = C_p x`` and ``u = C m + D_y y + D r``: ``x⁺ = (A_p + B_p D_y C_p) x + B_p C m + B_p D r`` and
    ``m⁺ = (B_y + B_u D_y) C_p x + (A + B_u C) m + (B_r + B_u D) r``, each product per corner with ``einsum``.
    """
    N, n = A_p.shape[0], A_p.shape[-1]
    nc = form.A.shape[0]
    A_cl = np.empty((N, n + nc, n + nc))
    A_cl[:, :n, :n] = A_p + np.einsum("nij,jk,nkl->nil", B_p, form.D_y, C_p)
    A_cl[:, :n, n:] = np.einsum("nij,jk->nik", B_p, form.C)
    A_cl[:, n:, :n] = np.einsum("ij,njk->nik", form.B_y + form.B_u @ form.D_y, C_p)
    A_cl[:, n:, n:] = form.A + form.B_u @ form.C
    D_ref = form.D_now + form.D_next
    B_ref = np.empty((N, n + nc, 2))
    B_ref[:, :n] = np.einsum("nij,jk->nik", B_p, D_ref)
    B_ref[:, n:] = form.B_now + form.B_next + form.B_u @ D_ref
    return A_cl, B_ref
