"""The controller protocol shared by every design, and model-based state reconstruction.

A controller is pure and broadcastable over leading batch axes::

    memory = controller.initial_memory(batch_shape)
    u, memory = controller.step(memory, measurement, ref_now, ref_next)

``measurement`` is ``(*batch, p)``, ``ref_now`` and ``ref_next`` are ``(*batch, r)`` (the
reference at the current and at the coming sample) and ``u`` is ``(*batch, m)``. Everything the
controller must remember (delay-model states, washout, integrators, estimates) lives in
``memory``, an array ``(*batch, state_dim + extra)``; nothing is kept in attributes.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol, runtime_checkable

import numpy as np

from .._types import FloatArray
from ..errors import DimensionError
from .affine_step import AffineStep


@runtime_checkable
class Controller(Protocol):
    """What the simulation engine, the Monte Carlo engine and the C export expect."""

    name: str

    @property
    def state_dim(self) -> int:
        """States the controller must run (delay model, washout, estimator, integrator)."""
        ...

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """Memory at ``t = 0`` for a batch of that shape."""
        ...

    def step(self, memory: FloatArray, measurement: FloatArray, ref_now: FloatArray,
             ref_next: FloatArray) -> tuple[FloatArray, FloatArray]:
        """One control sample: ``(u, memory_next)``."""
        ...


class StateReconstruction:
    """Rebuild the full design state from the measured states and a model of the others.

    The design state is ``x`` with the states ``measured`` taken from the measurement and the
    others (here: Padé delay states, washout) propagated with the design model's own rows,
    ``x_int[k+1] = A[int, :] x^[k] + B[int, :] u[k]``, driven by the controller's past commands.
    On the design model itself this reproduces the true state exactly.
    """

    def __init__(self, A: FloatArray, B: FloatArray, measured: tuple[int, ...], G: FloatArray | None = None) -> None:
        n = A.shape[0]
        if len(set(measured)) != len(measured) or not all(0 <= i < n for i in measured):
            raise DimensionError(f"measured must list distinct state indices in 0..{n - 1}; got {measured}")
        self.n = n
        self.measured = np.array(measured, dtype=int)
        self.internal = np.array([i for i in range(n) if i not in measured], dtype=int)
        self._A_int = np.array(A[self.internal])
        self._B_int = np.array(B[self.internal])
        self._G_int = None if G is None else np.array(G[self.internal])

    @property
    def internal_dim(self) -> int:
        """Number of reconstructed states."""
        return int(self.internal.size)

    @property
    def internal_rows(self) -> tuple[FloatArray, FloatArray]:
        """The design model's rows ``(A[int, :], B[int, :])`` that propagate the reconstructed states."""
        return self._A_int, self._B_int

    def full_state(self, measurement: FloatArray, internal: FloatArray) -> FloatArray:
        """Design state ``x^`` from the measurement ``(*b, len(measured))`` and internal states."""
        if measurement.shape[-1] != self.measured.size:
            raise DimensionError(
                f"measurement must have {self.measured.size} entries (the measured states); "
                f"got shape {measurement.shape}"
            )
        x = np.empty((*measurement.shape[:-1], self.n))
        x[..., self.measured] = measurement
        x[..., self.internal] = internal
        return x

    def propagate(self, x_hat: FloatArray, u: FloatArray, d_hat: FloatArray | None = None) -> FloatArray:
        """Internal states of the next sample (with ``G d^`` when a disturbance estimate is given)."""
        internal = x_hat @ self._A_int.T + u @ self._B_int.T
        if d_hat is not None and self._G_int is not None:
            internal = internal + d_hat @ self._G_int.T
        return internal


def saturate(u: FloatArray, limits: FloatArray | None) -> FloatArray:
    """Clip ``u`` to ``[-limits, limits]`` (no-op for ``None``)."""
    return u if limits is None else np.clip(u, -limits, limits)


class ModelBasedController(ABC):
    """Base of the controllers that run a law on the reconstructed design state.

    Memory layout: ``[reconstructed states (Padé, washout), extra memory of the law]``. A subclass
    implements :meth:`law`, which receives the reconstructed state and its own extra memory and
    returns the (unsaturated) command; optionally :meth:`observe`, which updates the extra memory
    with the new measurement first (an estimator), and :meth:`update_extra`, which gets the
    saturated command (for anti-windup or a stored previous input) and returns the next extra memory.
    """

    extra_dim: int = 0
    """Width of the law's own memory."""
    extra_states: int = 0
    """How many of those are dynamic states (counted in :attr:`state_dim`)."""
    extra_description: str = ""
    """What the dynamic extra states are (e.g. ``"1 roll-error integrator"``)."""

    def __init__(self, reconstruction: StateReconstruction, input_limits: FloatArray | None, name: str) -> None:
        self.reconstruction = reconstruction
        self.input_limits = input_limits
        self.name = name

    @property
    def state_dim(self) -> int:
        """Reconstructed states plus the law's dynamic states."""
        return self.reconstruction.internal_dim + self.extra_states

    @property
    def state_description(self) -> str:
        """What the controller's states are (thesis Tables 2.2, 3.2)."""
        internal = self.reconstruction.internal_dim
        parts = [f"{internal} model (delay, washout)"] if internal else []
        if self.extra_states:
            parts.append(self.extra_description or f"{self.extra_states} own")
        return " + ".join(parts) or "none"

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """All zeros."""
        return np.zeros((*batch_shape, self.reconstruction.internal_dim + self.extra_dim))

    def observe(self, x_hat: FloatArray, extra: FloatArray) -> FloatArray:
        """Update the extra memory with the new measurement before the law runs (default: unchanged)."""
        return extra

    @abstractmethod
    def law(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray) -> FloatArray:
        """The command before saturation."""

    def update_extra(self, x_hat: FloatArray, extra: FloatArray, ref_now: FloatArray, ref_next: FloatArray,
                     demand: FloatArray, u: FloatArray) -> FloatArray:
        """Next extra memory (``demand`` before, ``u`` after saturation). Default: unchanged."""
        return extra

    def disturbance_estimate(self, extra: FloatArray) -> FloatArray | None:
        """The disturbance estimate the model update of the reconstructed states uses (default none)."""
        return None

    def affine_law(self) -> tuple[FloatArray, FloatArray, FloatArray] | None:
        """``(L_x, L_now, L_next)`` with ``law = L_x x^ + L_now r[k] + L_next r[k+1]`` where the law is
        affine and ignores the extra memory; ``None`` (the default) otherwise."""
        return None

    def affine_step(self) -> AffineStep | None:
        """This controller's sample on floats (:class:`~uavtrack.design.affine_step.AffineStep`), for a
        loop that steps one system; ``None`` unless the law is affine (:meth:`affine_law`) and the
        reconstructed states are the whole memory."""
        gains = self.affine_law()
        if gains is None or self.extra_dim:
            return None
        reconstruction = self.reconstruction
        return AffineStep.from_matrices(
            measured=tuple(reconstruction.measured.tolist()), internal=tuple(reconstruction.internal.tolist()),
            L_x=gains[0], L_now=gains[1], L_next=gains[2], A_internal=reconstruction.internal_rows[0],
            B_internal=reconstruction.internal_rows[1], limits=self.input_limits)

    def step(self, memory: FloatArray, measurement: FloatArray, ref_now: FloatArray,
             ref_next: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Reconstruct, apply the law, saturate, update the model states and the extra memory."""
        split = self.reconstruction.internal_dim
        x_hat = self.reconstruction.full_state(measurement, memory[..., :split])
        extra = self.observe(x_hat, memory[..., split:])
        demand = self.law(x_hat, extra, ref_now, ref_next)
        u = saturate(demand, self.input_limits)
        internal = self.reconstruction.propagate(x_hat, u, self.disturbance_estimate(extra))
        extra_next = self.update_extra(x_hat, extra, ref_now, ref_next, demand, u)
        return u, np.concatenate([internal, extra_next], axis=-1)
