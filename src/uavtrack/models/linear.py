"""``LinearSystem``: a validated, frozen state-space model with named signals.

``x' = A x + B u + G d`` (continuous, ``dt is None``) or ``x[k+1] = A x[k] + B u[k] + G d[k]``
(discrete, sample time ``dt``), with outputs ``y = C x + D u``. ``G`` (disturbance input) is
optional and stored as an ``(n, 0)`` matrix when absent.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._types import FloatArray
from .._validation import as_matrix, as_square, names_tuple, positive_scalar, readonly, whole_number
from ..errors import DimensionError, InvalidValueError
from ..linalg.discretize import pade2_matrices, zoh


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """State-space model ``(A, B, C, D, G)`` with sample time ``dt`` (``None`` = continuous).

    Parameters
    ----------
    A, B, C, D
        ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``; ``D`` defaults to zeros.
    G
        ``(n, q)`` disturbance input matrix; defaults to no disturbance (``q = 0``).
    dt
        Sample time [s] of a discrete model, ``None`` for continuous time.
    state_names, input_names, output_names, disturbance_names
        Signal names (defaults ``x0..``, ``u0..``, ``y0..``, ``d0..``).
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray = None  # type: ignore[assignment]
    G: FloatArray = None  # type: ignore[assignment]
    dt: float | None = None
    state_names: tuple[str, ...] = None  # type: ignore[assignment]
    input_names: tuple[str, ...] = None  # type: ignore[assignment]
    output_names: tuple[str, ...] = None  # type: ignore[assignment]
    disturbance_names: tuple[str, ...] = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        A = as_square("A", self.A, meaning="(n, n)")
        n = A.shape[0]
        B = as_matrix("B", self.B, (n, None), f"(n, m) with n = {n} states")
        m = B.shape[1]
        C = as_matrix("C", self.C, (None, n), f"(p, n) with n = {n} states")
        p = C.shape[0]
        D = np.zeros((p, m)) if self.D is None else as_matrix("D", self.D, (p, m), f"(p, m) = ({p}, {m})")
        G = np.zeros((n, 0)) if self.G is None else as_matrix("G", self.G, (n, None), f"(n, q) with n = {n} states")
        if self.dt is not None:
            object.__setattr__(self, "dt", positive_scalar("dt", self.dt))
        for name, value in (("A", A), ("B", B), ("C", C), ("D", D), ("G", G)):
            object.__setattr__(self, name, readonly(value))
        object.__setattr__(self, "state_names", names_tuple("state_names", self.state_names, n, "x"))
        object.__setattr__(self, "input_names", names_tuple("input_names", self.input_names, m, "u"))
        object.__setattr__(self, "output_names", names_tuple("output_names", self.output_names, p, "y"))
        object.__setattr__(
            self, "disturbance_names", names_tuple("disturbance_names", self.disturbance_names, G.shape[1], "d")
        )

    # sizes -----------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Number of control inputs."""
        return self.B.shape[1]

    @property
    def p(self) -> int:
        """Number of outputs."""
        return self.C.shape[0]

    @property
    def q(self) -> int:
        """Number of disturbance inputs."""
        return self.G.shape[1]

    @property
    def is_discrete(self) -> bool:
        """True for a sampled model."""
        return self.dt is not None

    def eigenvalues(self) -> NDArray[np.complex128]:
        """Eigenvalues of ``A``."""
        return np.asarray(np.linalg.eigvals(self.A), dtype=complex)

    # transformations -------------------------------------------------------------------------
    def discretize(self, dt: float) -> LinearSystem:
        """Zero-order-hold discretization of inputs and disturbances together at sample time ``dt``.

        ``C`` and ``D`` are unchanged. Raises :class:`InvalidValueError` for a model that is
        already discrete or a non-positive ``dt``.
        """
        if self.is_discrete:
            raise InvalidValueError(f"the system is already discrete (dt = {self.dt}); discretize a continuous one")
        step = positive_scalar("dt", dt)
        Ad, BGd = zoh(self.A, np.hstack([self.B, self.G]), step)
        return replace(self, A=Ad, B=BGd[:, : self.m], G=BGd[:, self.m :], dt=step)

    def reorder_states(self, order: Sequence[str]) -> LinearSystem:
        """The same system with its states permuted into ``order`` (a permutation of the names)."""
        if sorted(order) != sorted(self.state_names):
            raise InvalidValueError(
                f"order must be a permutation of the state names {self.state_names}; got {tuple(order)}"
            )
        index = [self.state_names.index(name) for name in order]
        return replace(
            self, A=self.A[np.ix_(index, index)], B=self.B[index], C=self.C[:, index], G=self.G[index],
            state_names=tuple(order),
        )

    def select_outputs(self, names: Sequence[str]) -> LinearSystem:
        """The same system keeping only the outputs ``names`` (in that order)."""
        index = [_index_of("names", name, self.output_names) for name in names]
        return replace(self, C=self.C[index], D=self.D[index], output_names=tuple(names))

    def with_outputs(
        self, C: ArrayLike, D: ArrayLike | None = None, names: Sequence[str] | None = None
    ) -> LinearSystem:
        """The same dynamics with new outputs ``y = C x + D u``."""
        C_new = np.asarray(C, dtype=float)
        D_new = np.zeros((C_new.shape[0], self.m)) if D is None else np.asarray(D, dtype=float)
        names_new = tuple(f"y{i}" for i in range(C_new.shape[0])) if names is None else tuple(names)
        return replace(self, C=C_new, D=D_new, output_names=names_new)

    def state_index(self, name: str) -> int:
        """Position of the state called ``name``."""
        return _index_of("name", name, self.state_names)

    # python-control interop ------------------------------------------------------------------
    def to_control(self, *, include_disturbances: bool = False) -> Any:
        """Convert to :class:`control.StateSpace` (with ``G`` appended to ``B`` on request)."""
        import control

        B, D = self.B, self.D
        inputs = list(self.input_names)
        if include_disturbances:
            B = np.hstack([self.B, self.G])
            D = np.hstack([self.D, np.zeros((self.p, self.q))])
            inputs += list(self.disturbance_names)
        return control.ss(
            self.A, B, self.C, D, 0 if self.dt is None else self.dt,
            states=list(self.state_names), inputs=inputs, outputs=list(self.output_names),
        )

    @classmethod
    def from_control(cls, system: Any, *, disturbance_inputs: int = 0) -> LinearSystem:
        """Build from a :class:`control.StateSpace`; its last ``disturbance_inputs`` inputs become ``G``."""
        A, B, C, D = (np.asarray(getattr(system, name), dtype=float) for name in "ABCD")
        total = B.shape[1]
        disturbance_inputs = whole_number("disturbance_inputs", disturbance_inputs)
        if disturbance_inputs > total:
            raise DimensionError(f"disturbance_inputs must be between 0 and {total} inputs; got {disturbance_inputs}")
        m = total - disturbance_inputs
        dt = None if not system.dt else float(system.dt)
        if system.dt is True:
            raise InvalidValueError("the control.StateSpace has an unspecified sample time (dt=True); give dt")
        names = list(system.input_labels)
        return cls(A=A, B=B[:, :m], C=C, D=D[:, :m], G=B[:, m:], dt=dt,
                   state_names=tuple(system.state_labels), input_names=tuple(names[:m]),
                   output_names=tuple(system.output_labels), disturbance_names=tuple(names[m:]))


def _index_of(argument: str, name: str, names: tuple[str, ...]) -> int:
    if name not in names:
        raise InvalidValueError(f"{argument}: unknown signal {name!r}; known: {names}")
    return names.index(name)


def _check_same_time_base(first: LinearSystem, second: LinearSystem) -> None:
    if first.dt != second.dt:
        raise InvalidValueError(f"systems must share a time base; got dt = {first.dt} and dt = {second.dt}")


def series(first: LinearSystem, second: LinearSystem) -> LinearSystem:
    """``u -> first -> second -> y``: the outputs of ``first`` drive the inputs of ``second``.

    States are ``[x_first; x_second]``; disturbances of both are kept (stacked).
    """
    _check_same_time_base(first, second)
    if first.p != second.m:
        raise DimensionError(
            f"series: first has {first.p} outputs but second has {second.m} inputs; they must match"
        )
    n1, n2 = first.n, second.n
    A = np.block([[first.A, np.zeros((n1, n2))], [second.B @ first.C, second.A]])
    B = np.vstack([first.B, second.B @ first.D])
    C = np.hstack([second.D @ first.C, second.C])
    D = second.D @ first.D
    G = np.block([[first.G, np.zeros((n1, second.q))], [np.zeros((n2, first.q)), second.G]])
    return LinearSystem(A=A, B=B, C=C, D=D, G=G, dt=first.dt,
                        state_names=first.state_names + second.state_names,
                        input_names=first.input_names, output_names=second.output_names,
                        disturbance_names=first.disturbance_names + second.disturbance_names)


def append_output_filter(system: LinearSystem, filt: LinearSystem, outputs: Sequence[str]) -> LinearSystem:
    """Augment ``system`` with a filter driven by some of its outputs (e.g. a washout).

    The filter's inputs are the outputs ``outputs`` of ``system``; the result has states
    ``[x; x_filter]`` and outputs ``[y; y_filter]``.
    """
    _check_same_time_base(system, filt)
    if filt.m != len(outputs):
        raise DimensionError(f"outputs must name {filt.m} outputs (the filter's inputs); got {len(outputs)}")
    index = [_index_of("outputs", name, system.output_names) for name in outputs]
    Cs, Ds = system.C[index], system.D[index]
    n, nf = system.n, filt.n
    A = np.block([[system.A, np.zeros((n, nf))], [filt.B @ Cs, filt.A]])
    B = np.vstack([system.B, filt.B @ Ds])
    C = np.block([[system.C, np.zeros((system.p, nf))], [filt.D @ Cs, filt.C]])
    D = np.vstack([system.D, filt.D @ Ds])
    G = np.vstack([system.G, np.zeros((nf, system.q))])
    return LinearSystem(A=A, B=B, C=C, D=D, G=G, dt=system.dt,
                        state_names=system.state_names + filt.state_names, input_names=system.input_names,
                        output_names=system.output_names + filt.output_names,
                        disturbance_names=system.disturbance_names)


def block_diagonal(*systems: LinearSystem) -> LinearSystem:
    """Independent systems side by side (inputs, outputs, states and disturbances stacked)."""
    from scipy.linalg import block_diag

    if not systems:
        raise InvalidValueError("block_diagonal needs at least one system")
    for other in systems[1:]:
        _check_same_time_base(systems[0], other)

    def join(attribute: str) -> tuple[str, ...]:
        return tuple(name for s in systems for name in getattr(s, attribute))

    return LinearSystem(
        A=block_diag(*(s.A for s in systems)), B=block_diag(*(s.B for s in systems)),
        C=block_diag(*(s.C for s in systems)), D=block_diag(*(s.D for s in systems)),
        G=block_diag(*(s.G for s in systems)), dt=systems[0].dt,
        state_names=join("state_names"), input_names=join("input_names"),
        output_names=join("output_names"), disturbance_names=join("disturbance_names"),
    )


def pade_delay(delay: float, signals: Sequence[str]) -> LinearSystem:
    """Second-order Padé delay (fixed realisation of ``linalg.pade2_matrices``), one per signal.

    States of signal ``s`` are named ``s_z1`` (low-passed command) and ``s_z2`` (its derivative).
    """
    A, B, C, D = pade2_matrices(positive_scalar("delay", delay))
    parts = [
        LinearSystem(A=A, B=B, C=C, D=D, state_names=(f"{s}_z1", f"{s}_z2"), input_names=(f"{s}_cmd",),
                     output_names=(s,))
        for s in signals
    ]
    return block_diagonal(*parts)


def second_order_lag(natural_frequency: float, damping: float, signals: Sequence[str]) -> LinearSystem:
    """Unit-DC-gain second-order actuator per signal: ``y'' = w^2 (u - y) - 2 zeta w y'``."""
    w = positive_scalar("natural_frequency", natural_frequency)
    zeta = positive_scalar("damping", damping)
    parts = [
        LinearSystem(A=np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]]), B=np.array([[0.0], [w * w]]),
                     C=np.array([[1.0, 0.0]]),
                     state_names=(f"{s}_act", f"{s}_act_rate"), input_names=(f"{s}_cmd",), output_names=(s,))
        for s in signals
    ]
    return block_diagonal(*parts)


def first_order_washout(corner: float, signal: str, output: str) -> LinearSystem:
    """Washout ``s / (s + a)``: ``xF' = -a xF + u``, ``y = -a xF + u`` (docs/theory/ultrastick-model.md, washout)."""
    a = positive_scalar("corner", corner)
    return LinearSystem(A=np.array([[-a]]), B=np.array([[1.0]]), C=np.array([[-a]]), D=np.array([[1.0]]),
                        state_names=(f"{signal}_washout",),
                        input_names=(signal,), output_names=(output,))
