"""One control sample of an affine controller on Python floats, for loops that run one sample at a time.

A :class:`~uavtrack.design.controller.ModelBasedController` whose law is affine in the reconstructed
state and the references, and whose only memory is the reconstructed (Padé, washout) states, is
one matrix product per sample::

    u~[k]        = L_x x^[k] + L_now r[k] + L_next r[k+1]
    x_int[k + 1] = A[int, :] x^[k] + B[int, :] sat(u~[k])

(for the LQ tracker, thesis eq. 2.47: ``L_x = -K_x``, ``L_now = K_S2``, ``L_next = K_r - K_S2``).
The batched protocol pays NumPy's call overhead on every small product, which dominates a loop
that steps one aircraft at 25 Hz; :class:`AffineStep` does the same products on tuples of floats.
The sums run in another order than NumPy's, so the commands agree with the array path to rounding
(a few ulp), not bit for bit.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..errors import DimensionError

__all__ = ["AffineStep"]

Row = tuple[float, ...]


@dataclass(frozen=True, eq=False)
class AffineStep:
    """The affine law and model update of a controller, as rows of floats (module docstring).

    The columns are in the order the loop has the values, measured states first: ``v = [y, x_int]``
    is the design state ``x^`` permuted (``x^[measured] = y``, ``x^[internal] = x_int``).

    Attributes
    ----------
    law : tuple of rows
        ``(m, n + 2 r)``: each command's coefficients on ``[y, x_int, r[k], r[k+1]]``.
    propagation : tuple of rows
        ``(n_int, n + m)``: each internal state's coefficients on ``[y, x_int, sat(u~)]``.
    limits : tuple of float or None
        Saturation bound of each command (``None``: not saturated inside the controller).

    Examples
    --------
    >>> import numpy as np
    >>> step = AffineStep.from_matrices(
    ...     measured=(0,), internal=(1,), L_x=np.array([[-2.0, -1.0]]), L_now=np.zeros((1, 1)),
    ...     L_next=np.array([[3.0]]), A_internal=np.array([[0.0, 0.5]]), B_internal=np.array([[1.0]]))
    >>> step.step((0.25,), (1.0,), (0.0,), (1.0,))
    ((0.75,), (0.875,))
    """

    law: tuple[Row, ...]
    propagation: tuple[Row, ...]
    limits: Row | None = None

    @classmethod
    def from_matrices(cls, *, measured: tuple[int, ...], internal: tuple[int, ...], L_x: FloatArray,
                      L_now: FloatArray, L_next: FloatArray, A_internal: FloatArray, B_internal: FloatArray,
                      limits: FloatArray | None = None) -> AffineStep:
        """Build the rows from the law's gains ``(m, n)``, ``(m, r)``, ``(m, r)`` and the model's internal
        rows ``A[int, :]`` ``(n_int, n)``, ``B[int, :]`` ``(n_int, m)``, with the design state's
        indices ``measured`` and ``internal`` (together a permutation of ``0 .. n - 1``)."""
        order = [*measured, *internal]
        n, m, r = len(order), L_x.shape[0], L_now.shape[1]
        if sorted(order) != list(range(n)):
            raise DimensionError(f"measured and internal must split 0..{n - 1}; got {measured} and {internal}")
        k = len(internal)
        shapes = {"L_x": (L_x.shape, (m, n)), "L_now": (L_now.shape, (m, r)), "L_next": (L_next.shape, (m, r)),
                  "A_internal": (A_internal.shape, (k, n)), "B_internal": (B_internal.shape, (k, m))}
        for name, (shape, expected) in shapes.items():
            if shape != expected:
                raise DimensionError(f"{name} must have shape {expected}; got {shape}")
        law = np.hstack([L_x[:, order], L_now, L_next])
        propagation = np.hstack([A_internal[:, order], B_internal])
        return cls(tuple(tuple(row) for row in law.tolist()), tuple(tuple(row) for row in propagation.tolist()),
                   None if limits is None else tuple(np.broadcast_to(limits, (m,)).tolist()))

    def step(self, internal: Sequence[float], measurement: Sequence[float], ref_now: Sequence[float],
             ref_next: Sequence[float]) -> tuple[Row, Row]:
        """One sample: ``(u, internal_next)`` from the internal states, the measurement and the references.

        ``u`` is saturated to :attr:`limits` when they are set (as the array path saturates it).
        """
        mul = operator.mul
        terms = (*measurement, *internal, *ref_now, *ref_next)
        if len(terms) != len(self.law[0]):
            raise DimensionError(f"internal, measurement and the references must have {len(self.law[0])} entries "
                                 f"together; got {len(terms)}")
        u = tuple([sum(map(mul, row, terms)) for row in self.law])
        if self.limits is not None:
            u = tuple([min(max(value, -limit), limit) for value, limit in zip(u, self.limits, strict=True)])
        terms = (*measurement, *internal, *u)
        return u, tuple([sum(map(mul, row, terms)) for row in self.propagation])
