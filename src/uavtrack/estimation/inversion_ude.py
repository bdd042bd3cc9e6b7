"""The thesis' unknown-input estimator in its special inversion form (thesis Section 3.1, eq. 3.3).

See docs/theory/minimax-tracker.md (disturbance estimation).

The Gillijns-De Moor filter with the stable 2-state ``[p, r]`` part of the aircraft as model,
``C = I``, ``M = (C G)^-1`` and ``K = 0`` (thesis eq. 3.3) reduces to one line::

    d^[k-1] = G^-1 (y[k] - Phi y[k-1] - B u[k-1])

where ``u[k-1]`` is the input that actually reached the plant: the command delayed by the known
integer input delay (a command buffer in the memory; predicting it with the Padé model instead made
the estimation-cancellation loop unstable on the truth model with a pure delay). The estimate is
smoothed by the low-pass ``1 / (T_f s + 1)`` (``T_f = 0.32`` s, cut-off about 0.5 Hz) with the pole
``a = exp(-dt / T_f)`` of its ZOH discretization, ``d_f[k] = a d_f[k-1] + (1 - a) d^[k-1]``, used in the
same sample (``(1 - a) z / (z - a)``: one sample less lag than the plain ZOH form), and held
(``A_d = I``) between samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from .._validation import positive_scalar, readonly, whole_number
from ..errors import InvalidValueError
from ..linalg import matrix_rank
from ..models.linear import LinearSystem
from .unknown_input import LOWPASS_TIME_CONSTANT, lowpass_coefficient


@dataclass(frozen=True, eq=False)
class InversionUDE:
    """The inversion-form estimator of ``d`` from the measured states ``[p, r]``.

    Memory layout (per batch member): ``[y_prev (n), sent commands u[k-1-delay .. k-1] ((delay + 1) m),
    d_filtered (q)]``. Each control sample calls :meth:`update` with the new measurement (before the
    control law uses :meth:`estimate`) and :meth:`push` with the command it sent.
    """

    Phi: FloatArray
    B: FloatArray
    G_inv: FloatArray
    input_delay: int
    lowpass_pole: float
    dt: float

    @property
    def n(self) -> int:
        """Estimator model states (the measured ``p, r``)."""
        return int(self.Phi.shape[0])

    @property
    def m(self) -> int:
        """Inputs."""
        return int(self.B.shape[1])

    @property
    def q(self) -> int:
        """Disturbances."""
        return int(self.G_inv.shape[0])

    @property
    def buffer_size(self) -> int:
        """Width of the command buffer."""
        return (self.input_delay + 1) * self.m

    @property
    def memory_size(self) -> int:
        """Width of the estimator's memory."""
        return self.n + self.buffer_size + self.q

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """Zero history (the aircraft starts at rest with zero commands)."""
        return np.zeros((*batch_shape, self.memory_size))

    def estimate(self, memory: FloatArray) -> FloatArray:
        """The filtered estimate ``d^`` stored in ``memory``."""
        return memory[..., self.n + self.buffer_size:]

    def update(self, memory: FloatArray, y: FloatArray) -> FloatArray:
        """Estimate ``d^[k-1]`` from ``y[k]`` and the command that reached the plant over ``[k-1, k]``."""
        n, m, width = self.n, self.m, self.buffer_size
        y_prev, buffer, d_filtered = memory[..., :n], memory[..., n:n + width], memory[..., n + width:]
        reached = buffer[..., :m]  # u[k-1-delay]
        d_raw = (y - y_prev @ self.Phi.T - reached @ self.B.T) @ self.G_inv.T
        d_next = self.lowpass_pole * d_filtered + (1.0 - self.lowpass_pole) * d_raw
        return np.concatenate([y, buffer, d_next], axis=-1)

    def push(self, memory: FloatArray, u_sent: FloatArray) -> FloatArray:
        """Record the command sent at ``k`` (dropping ``u[k-1-delay]``)."""
        n, m, width = self.n, self.m, self.buffer_size
        buffer = memory[..., n:n + width]
        return np.concatenate([memory[..., :n], buffer[..., m:], u_sent, memory[..., n + width:]], axis=-1)


def design_inversion_ude(model: LinearSystem, *, measured: tuple[int, ...] = (0, 1), input_delay: int = 0,
                         lowpass_time_constant: float = LOWPASS_TIME_CONSTANT) -> InversionUDE:
    """The inversion-form UDE on the states ``measured`` of a discrete model (thesis eq. 3.3).

    Parameters
    ----------
    model
        Discrete model whose states ``measured`` form a closed subsystem (their rows of ``A`` do not
        depend on the other states), e.g. ``[p, r]`` of the 3-state lateral model.
    measured
        Indices of the measured states used by the estimator; ``G[measured]`` must be square and
        invertible (``rank(C G) = q``).
    input_delay
        Whole samples between a command and its effect on the plant.
    lowpass_time_constant
        ``T_f`` [s] of the smoothing low-pass.
    """
    if not model.is_discrete:
        raise InvalidValueError("model must be discrete (dt set); use model.discretize(dt)")
    index = list(measured)
    others = [i for i in range(model.n) if i not in index]
    if others and np.any(model.A[np.ix_(index, others)] != 0.0):
        raise InvalidValueError(f"measured states {tuple(measured)} must not depend on the other states of the model")
    G = model.G[index]
    if G.shape[0] != G.shape[1] or matrix_rank(G) < G.shape[1]:
        raise InvalidValueError(
            f"the inversion UDE needs G[measured] square and invertible (rank(C G) = q); got shape {G.shape} "
            f"and rank {matrix_rank(G)}"
        )
    delay = whole_number("input_delay", input_delay)
    dt = float(model.dt or 0.0)
    pole = lowpass_coefficient(positive_scalar("lowpass_time_constant", lowpass_time_constant), dt)
    return InversionUDE(Phi=readonly(model.A[np.ix_(index, index)]), B=readonly(model.B[index]),
                        G_inv=readonly(np.linalg.inv(G)), input_delay=delay, lowpass_pole=pole, dt=dt)
