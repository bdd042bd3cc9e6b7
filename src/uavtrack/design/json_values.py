"""Plain JSON values of design results: the building blocks of every ``to_json()`` in :mod:`uavtrack.design`.

A design result's ``to_json()`` returns a mapping of plain JSON types (what :func:`json.dumps`
writes): matrices become nested lists of floats (:func:`matrix_json`), complex eigenvalues become
``[real, imag]`` pairs (:func:`eigenvalues_json`), scalars become Python floats. ``uavtrack design``
writes these mappings (docs/architecture.md, the ``design`` command).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["GAIN_KEYS", "GainsJson", "eigenvalues_json", "gains_json", "matrix_json"]

GAIN_KEYS = ("K_x", "K_x1", "Q", "R")
"""Gains of a baseline that :func:`gains_json` also lifts to the top level of its mapping."""


def matrix_json(value: ArrayLike) -> Any:
    """An array as nested lists of Python numbers (a scalar stays a scalar).

    Parameters
    ----------
    value : array_like
        Any shape; ``()`` gives a float, ``(n,)`` a list, ``(m, n)`` a list of rows.

    Returns
    -------
    float or list
        ``numpy.asarray(value).tolist()``.

    Examples
    --------
    >>> import numpy as np
    >>> matrix_json(np.eye(2))
    [[1.0, 0.0], [0.0, 1.0]]
    >>> matrix_json(np.float64(0.5))
    0.5
    """
    return np.asarray(value).tolist()


def eigenvalues_json(values: ArrayLike) -> list[list[float]]:
    """Complex eigenvalues as ``[real, imag]`` pairs of floats.

    Parameters
    ----------
    values : array_like, shape (k,)
        Eigenvalues (real or complex); an empty sequence gives ``[]``.

    Returns
    -------
    list of [float, float]
        One ``[real, imag]`` per eigenvalue, in the given order.

    Examples
    --------
    >>> eigenvalues_json([0.5, 0.2 + 0.1j])
    [[0.5, 0.0], [0.2, 0.1]]
    >>> eigenvalues_json([])
    []
    """
    return [[float(z.real), float(z.imag)] for z in np.asarray(values, dtype=complex)]


def gains_json(gains: Mapping[str, ArrayLike], eigenvalues: ArrayLike = ()) -> dict[str, Any]:
    """The ``to_json()`` mapping of a baseline design from its ``gains()`` and closed-loop eigenvalues.

    Parameters
    ----------
    gains : mapping of str to array_like
        The design's gains by name (its ``gains()``).
    eigenvalues : array_like, shape (k,), optional
        Closed-loop eigenvalues on the design model (none for an output-feedback design).

    Returns
    -------
    dict
        The gains named in :data:`GAIN_KEYS` that exist, then ``"gains"`` (every gain, nested lists),
        then ``"closed_loop_eigenvalues"`` (``[real, imag]`` pairs); plain JSON types only.

    Examples
    --------
    >>> import json
    >>> import numpy as np
    >>> data = gains_json({"K_x": np.array([[1.0, 2.0]]), "N_u": np.array([[0.5]])}, [0.9])
    >>> data
    {'K_x': [[1.0, 2.0]], 'gains': {'K_x': [[1.0, 2.0]], 'N_u': [[0.5]]}, 'closed_loop_eigenvalues': [[0.9, 0.0]]}
    >>> json.loads(json.dumps(data)) == data
    True
    """
    payload: dict[str, Any] = {key: matrix_json(gains[key]) for key in GAIN_KEYS if key in gains}
    payload["gains"] = {name: matrix_json(value) for name, value in gains.items()}
    payload["closed_loop_eigenvalues"] = eigenvalues_json(eigenvalues)
    return payload


class GainsJson(ABC):
    """Base of the baseline design results: their ``to_json()``, from ``gains()`` and the closed-loop eigenvalues.

    A result class defines ``gains() -> dict[str, ndarray]`` (abstract: a class without it cannot be
    made) and, for a design with a state-feedback loop on the design model, the attribute
    ``closed_loop_eigenvalues`` (an output-feedback design such as the PID has none, and writes an empty
    list). The named residuals (:attr:`residuals`) are empty unless a class reports some.
    """

    @property
    def residuals(self) -> dict[str, float]:
        """Named Riccati residuals (:class:`~uavtrack.design.result.DesignResult`); none by default."""
        return {}

    @abstractmethod
    def gains(self) -> Mapping[str, ArrayLike]:
        """Every gain of the design by name (defined by each result class)."""

    def to_json(self) -> dict[str, Any]:
        """The design as plain JSON types (what :func:`json.dumps` writes), in the form ``uavtrack design`` writes.

        Returns
        -------
        dict
            The gains of :data:`GAIN_KEYS` it has, ``gains`` (every :meth:`gains` entry as nested
            lists) and ``closed_loop_eigenvalues`` as ``[real, imag]`` pairs (:func:`gains_json`).

        Examples
        --------
        >>> import json
        >>> from uavtrack.design.baselines.pid import design_pid
        >>> data = design_pid(K_p=0.5, K_i=0.1, K_d=0.02).to_json()
        >>> data["gains"]["K_p"], data["closed_loop_eigenvalues"]  # output feedback: no design-model loop
        ([[0.5]], [])
        >>> json.loads(json.dumps(data)) == data
        True
        """
        return gains_json(self.gains(), getattr(self, "closed_loop_eigenvalues", ()))
