"""The design-result protocol: what every lateral design of :mod:`uavtrack.design` offers.

A design function returns a frozen result object; whatever its type (LQ tracker, minimax tracker,
a baseline), it offers the same five members, which ``uavtrack design``, ``compare``, ``tune``, the
export and the robustness campaign rely on instead of branching on types::

    design.gains()                    # every gain by name (arrays)
    design.closed_loop_eigenvalues    # on the design model; empty for an output-feedback design (PID)
    design.residuals                  # named Riccati residuals ({"DARE": ...}); empty when none is solved
    design.to_json()                  # plain JSON types, what ``uavtrack design --json`` writes
    design.controller(measured=..., input_limits=..., name=..., estimator=...)  # on the controller protocol

Results that run no disturbance estimator refuse an ``estimator`` (:func:`no_estimator`); those with a
fixed measurement (PID, the disturbance MPC) refuse another ``measured`` (:func:`fixed_measurement`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

from numpy.typing import ArrayLike

from .._types import ComplexArray
from ..errors import InvalidValueError
from .controller import Controller

__all__ = ["DesignResult", "fixed_measurement", "no_estimator"]


@runtime_checkable
class DesignResult(Protocol):
    """What every design result offers (see the module docstring)."""

    @property
    def closed_loop_eigenvalues(self) -> ComplexArray:
        """Eigenvalues of the closed loop on the design model (empty for an output-feedback design)."""
        ...

    @property
    def residuals(self) -> Mapping[str, float]:
        """Relative residuals of the Riccati equations the design solved, by name (``"DARE"``,
        ``"game DARE"``); empty for a design that solves none."""
        ...

    def gains(self) -> Mapping[str, ArrayLike]:
        """Every gain of the design by name."""
        ...

    def to_json(self) -> dict[str, Any]:
        """The design as plain JSON types (:mod:`uavtrack.design.json_values`)."""
        ...

    def controller(self, *, measured: tuple[int, ...] | None = None, input_limits: ArrayLike | None = None,
                   name: str = ..., estimator: Any = None) -> Controller:
        """This design on the controller protocol.

        Parameters
        ----------
        measured : tuple of int, optional
            Design-model states taken from the measurement (the others are reconstructed).
        input_limits : array_like, optional
            Symmetric saturation limits of the command.
        name : str
            Controller id.
        estimator : optional
            The disturbance estimator of a design that cancels an estimate (minimax, the disturbance
            H-infinity design); any other design refuses one.
        """
        ...


def no_estimator(design: str, estimator: object) -> None:
    """Refuse an ``estimator`` for a design that runs none.

    Raises
    ------
    InvalidValueError
        When ``estimator`` is not ``None``.

    Examples
    --------
    >>> no_estimator("lq-tracker", None)
    """
    if estimator is not None:
        raise InvalidValueError(f"{design} runs no disturbance estimator; got estimator={estimator!r}")


def fixed_measurement(design: str, measured: tuple[int, ...] | None, expected: tuple[int, ...]) -> None:
    """Refuse a ``measured`` other than ``None`` or ``expected`` for a design with a fixed measurement.

    Raises
    ------
    InvalidValueError
        When ``measured`` is given and differs from ``expected``.

    Examples
    --------
    >>> fixed_measurement("pid", (0, 1, 2), (0, 1, 2))
    """
    if measured is not None and tuple(int(i) for i in measured) != tuple(expected):
        raise InvalidValueError(f"{design} measures the design states {tuple(expected)} ([p, r, phi]); "
                                f"got measured={tuple(measured)}")
