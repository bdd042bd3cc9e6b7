"""Validation helpers used once at every public entry point.

Each helper returns a float64 array (a copy) and raises a :mod:`uavtrack.errors` exception whose
message names the argument, the expected shape in problem terms and what was found.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from ._types import FloatArray
from .conventions import DEFINITENESS_RTOL, SYMMETRY_RTOL
from .errors import DimensionError, InvalidValueError


def _to_float(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a new float64 array; complex input is refused, not cast (which drops the imaginary part)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be a numeric array; got {value!r}") from exc
    if np.iscomplexobj(raw) or (raw.dtype == object and any(isinstance(v, complex) for v in raw.flat)):
        raise InvalidValueError(_complex_message(name, raw))
    try:
        array = np.array(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be a numeric array; got {value!r}") from exc
    return array


def _complex_message(name: str, raw: np.ndarray) -> str:
    advice = "complex values are not cast to real; pass the real part explicitly if that is what is meant"
    try:
        values = np.asarray(raw, dtype=complex)
    except (TypeError, ValueError):
        return f"{name} must be real; got complex entries; {advice}"
    bad = np.argwhere(values.imag != 0.0)
    if bad.size:
        where = tuple(int(i) for i in bad[0])
        return f"{name} must be real; entry {where} is complex ({complex(values[where])}); {advice}"
    return f"{name} must be real; got a complex array (dtype {raw.dtype}, imaginary parts zero); {advice}"


def _reject_complex(name: str, value: object, expected: str) -> None:
    if isinstance(value, complex | np.complexfloating) or (isinstance(value, np.ndarray) and np.iscomplexobj(value)):
        raise InvalidValueError(f"{name} must be {expected} (real); got the complex value {value!r}")


def real_float(name: str, value: object, expected: str = "a number") -> float:
    """``float(value)`` for a real number; complex values (Python or NumPy), strings and bools are refused.

    ``expected`` describes the value in the message, e.g. ``"a finite gain >= 0"``.
    """
    _reject_complex(name, value, expected)
    if isinstance(value, bool | str | bytes):
        raise InvalidValueError(f"{name} must be {expected}; got {value!r}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be {expected}; got {value!r}") from exc


def real_array(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a new float64 array of any shape; complex or non-numeric input raises :class:`InvalidValueError`."""
    return _to_float(name, value)


def _require_finite(name: str, array: FloatArray) -> None:
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise InvalidValueError(
            f"{name} must have only finite entries; entry {tuple(int(i) for i in bad)} "
            f"is {array[tuple(bad)]}"
        )


def as_vector(name: str, value: ArrayLike, size: int | None = None, meaning: str = "") -> FloatArray:
    """Return ``value`` as a finite 1-D float array, optionally of a given ``size``.

    Scalars are accepted when ``size`` is 1 or ``None``.
    """
    array = np.atleast_1d(_to_float(name, value))
    if array.ndim != 1 or (size is not None and array.shape[0] != size):
        expected = f"({size},)" if size is not None else "1-D"
        detail = f" {meaning}" if meaning else ""
        raise DimensionError(f"{name} must be {expected}{detail}; got shape {array.shape}")
    _require_finite(name, array)
    return array


def as_matrix(
    name: str,
    value: ArrayLike,
    shape: tuple[int | None, int | None] | None = None,
    meaning: str = "",
) -> FloatArray:
    """Return ``value`` as a finite 2-D float array with the given ``shape`` (``None`` = any).

    ``meaning`` explains the expected shape in problem terms, e.g. ``"(n, m) = (8, 2)"``.
    """
    array = _to_float(name, value)
    if array.ndim != 2:
        raise DimensionError(
            f"{name} must be a 2-D matrix{_describe(shape, meaning)}; got {array.ndim}-D array "
            f"of shape {array.shape}"
        )
    if shape is not None:
        for axis, expected in enumerate(shape):
            if expected is not None and array.shape[axis] != expected:
                raise DimensionError(
                    f"{name} must be {_describe(shape, meaning).strip()}; got {array.shape}"
                )
    _require_finite(name, array)
    return array


def _describe(shape: tuple[int | None, int | None] | None, meaning: str) -> str:
    if meaning:
        return f" {meaning}"
    if shape is None:
        return ""
    dims = ", ".join("any" if s is None else str(s) for s in shape)
    return f" ({dims})"


def as_square(name: str, value: ArrayLike, size: int | None = None, meaning: str = "") -> FloatArray:
    """Return a finite square matrix, of ``size`` x ``size`` when ``size`` is given."""
    array = as_matrix(name, value, (size, size), meaning)
    if array.shape[0] != array.shape[1]:
        raise DimensionError(f"{name} must be square{_describe(None, meaning)}; got {array.shape}")
    return array


def check_symmetric(name: str, matrix: FloatArray) -> FloatArray:
    """Raise unless ``matrix`` is symmetric to a tolerance relative to its norm; return it symmetrized."""
    scale = max(float(np.linalg.norm(matrix)), np.finfo(float).tiny)
    asymmetry = float(np.linalg.norm(matrix - matrix.T))
    if asymmetry > SYMMETRY_RTOL * scale:
        raise InvalidValueError(
            f"{name} must be symmetric; ||{name} - {name}^T|| / ||{name}|| = {asymmetry / scale:.3g}"
        )
    return 0.5 * (matrix + matrix.T)


def weight_matrix(
    name: str,
    value: ArrayLike,
    size: int,
    meaning: str,
    *,
    definite: bool,
) -> FloatArray:
    """Validate a weight: square ``size`` x ``size``, finite, symmetric, and PD or PSD.

    A 1-D ``value`` of length ``size`` is taken as the diagonal. ``definite=True`` requires a
    positive definite matrix, otherwise positive semidefinite; both relative to the norm.
    """
    raw = _to_float(name, value)
    if raw.ndim == 1 and raw.shape[0] == size:
        raw = np.diag(raw)
    elif raw.ndim == 0 and size == 1:
        raw = raw.reshape(1, 1)
    matrix = check_symmetric(name, as_square(name, raw, size, meaning))
    eigenvalues = np.linalg.eigvalsh(matrix)
    scale = max(float(np.max(np.abs(eigenvalues))), np.finfo(float).tiny)
    smallest = float(eigenvalues[0])
    if definite and smallest <= DEFINITENESS_RTOL * scale:
        raise InvalidValueError(
            f"{name} must be positive definite; its smallest eigenvalue is {smallest:.3g}"
        )
    if not definite and smallest < -DEFINITENESS_RTOL * scale:
        raise InvalidValueError(
            f"{name} must be positive semidefinite; its smallest eigenvalue is {smallest:.3g}"
        )
    return matrix


def positive_scalar(name: str, value: float) -> float:
    """Return ``value`` as a float after checking it is finite and strictly positive (and not complex)."""
    _reject_complex(name, value, "a positive number")
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be a positive number; got {value!r}") from exc
    if not np.isfinite(number) or number <= 0.0:
        raise InvalidValueError(f"{name} must be a finite positive number; got {value!r}")
    return number


def finite_number(name: str, value: object, meaning: str = "") -> float:
    """Return ``value`` as a finite float; the error names ``name`` and, when given, what it means.

    Booleans, strings and bytes are refused even though ``float()`` would take some of them.
    """
    expected = f"{name} must be a finite number{f' ({meaning})' if meaning else ''}; got {value!r}"
    _reject_complex(name, value, f"a finite number{f' ({meaning})' if meaning else ''}")
    if isinstance(value, bool | str | bytes):
        raise InvalidValueError(expected)
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(expected) from exc
    if not np.isfinite(number):
        raise InvalidValueError(expected)
    return number


def whole_number(name: str, value: object, minimum: int = 0) -> int:
    """Return ``value`` as an ``int`` after checking it is a whole number ``>= minimum``."""
    _reject_complex(name, value, f"a whole number >= {minimum}")
    if isinstance(value, str | bytes | bool):
        raise InvalidValueError(f"{name} must be a whole number >= {minimum}; got {value!r}")
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{name} must be a whole number >= {minimum}; got {value!r}") from exc
    if not np.isfinite(number) or number != int(number) or number < minimum:
        raise InvalidValueError(f"{name} must be a whole number >= {minimum}; got {value!r}")
    return int(number)


def names_tuple(name: str, value: Sequence[str] | None, size: int, default_prefix: str) -> tuple[str, ...]:
    """Return signal names as a tuple of ``size`` strings (defaults ``prefix0, prefix1, ...``)."""
    if value is None:
        return tuple(f"{default_prefix}{i}" for i in range(size))
    names = tuple(str(item) for item in value)
    if len(names) != size:
        raise DimensionError(f"{name} must hold {size} names; got {len(names)}: {names}")
    return names


def readonly(array: ArrayLike, dtype: DTypeLike | None = None, *, copy: bool = True) -> NDArray[Any]:
    """Return ``array`` as a read-only NumPy array (the arrays inside frozen result objects).

    Parameters
    ----------
    array : array_like
        The values, any shape.
    dtype : data-type, optional
        Cast to this type; ``None`` keeps the array's own dtype (or NumPy's choice for a list).
    copy : bool, default True
        ``True`` always makes a new array, so the caller's array stays writeable. ``False`` copies
        only when ``np.asarray`` must (a list, or a dtype cast) and otherwise marks ``array`` itself
        read-only; for arrays built just for the result.

    Returns
    -------
    ndarray
        Same shape as ``array``, ``flags.writeable`` false.

    Examples
    --------
    >>> import numpy as np
    >>> from uavtrack._validation import readonly
    >>> source = np.arange(3.0)
    >>> frozen = readonly(source)
    >>> frozen.flags.writeable, source.flags.writeable, frozen.dtype
    (False, True, dtype('float64'))
    >>> readonly([1, 0], bool)
    array([ True, False])
    >>> readonly(source, copy=False) is source, source.flags.writeable
    (True, False)
    """
    out = np.array(array, dtype=dtype) if copy else np.asarray(array, dtype=dtype)
    out.setflags(write=False)
    return out
