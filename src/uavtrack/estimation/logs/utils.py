"""Shared helpers of the flight-log readers (docs/theory/attitude-filters.md, log readers and malformed logs).

* channel validation used by every reader: a missing channel, a length mismatch, a non-numeric or
  all-NaN channel, a time vector that is not 1-D, a gyro that looks like degrees, an accelerometer
  that looks like units of g, each raised as :class:`~uavtrack.errors.LogFormatError` naming the
  channel, what was expected and what was found;
* :func:`fit_hard_iron`, the linear least-squares sphere fit of the Thor preparation (step 2);
* :func:`gps_epochs`, the new-epoch rule of GPS validity (thesis Section 4.2);
* :func:`sha256_of`, the checksum kept in ``FlightLog.meta``.
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io
from numpy.typing import ArrayLike, NDArray
from scipy.io.matlab import MatReadError

from uavtrack._types import FloatArray
from uavtrack.conventions import STANDARD_GRAVITY
from uavtrack.errors import LogFormatError

__all__ = [
    "EARTH_FIELD_G",
    "GYRO_REST_MEDIAN_MAX",
    "HARD_IRON_RESIDUAL_MAX_G",
    "HardIronFitWarning",
    "LogUnitWarning",
    "as_channel",
    "as_time",
    "changed_rows",
    "check_accel_units",
    "check_gyro_units",
    "fit_hard_iron",
    "get_channel",
    "gps_epochs",
    "hard_iron_fit_problem",
    "load_mat",
    "mat_truncation",
    "mat_variables",
    "require_file",
    "sha256_of",
    "zero_rows_to_nan",
]

GYRO_REST_MEDIAN_MAX = 1.0
"""Largest plausible median gyro magnitude at rest in rad/s; above it the gyro is probably in deg/s."""

ACCEL_MEDIAN_RANGE = (0.5 * STANDARD_GRAVITY, 2.0 * STANDARD_GRAVITY)
"""Plausible range of the median specific-force magnitude in m/s² over a whole log."""

_REST_TOLERANCE = 0.5
"""A sample counts as "at rest" for the gyro unit check when ``| |f| - g | <`` this, in m/s²."""

_REST_MIN_SAMPLES = 10


class LogUnitWarning(UserWarning):
    """A reader reinterpreted the unit or sign of a channel because its values said so."""


class HardIronFitWarning(UserWarning):
    """The hard-iron sphere fit does not look like the Earth's field (a disturbed magnetometer in the fit window)."""


EARTH_FIELD_G = (0.22, 0.67)
"""Range of the Earth's field magnitude at the surface in gauss (World Magnetic Model: about 22-67 µT)."""

HARD_IRON_RESIDUAL_MAX_G = 0.05
"""Largest RMS of ``|m - c| - R`` in gauss that a sphere fit of an undisturbed magnetometer shows (about a
tenth of the field; UMN Thor flight 75: 0.011 G)."""

_GAUSS_PER_UNIT = {"G": 1.0, "mG": 1e-3, "T": 1e4, "mT": 10.0, "uT": 1e-2, "µT": 1e-2, "nT": 1e-5}


def sha256_of(path: str | Path) -> str:
    """Hex SHA-256 of a file, for ``FlightLog.meta["sha256"]``.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    str
        The 64-character lower-case hex digest.
    """
    digest = hashlib.sha256()
    with Path(path).open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


MAT_LOAD_ERRORS = (OSError, ValueError, NotImplementedError, TypeError, MatReadError)
"""What ``scipy.io.loadmat`` / ``whosmat`` raise on a file that is not a readable MATLAB v5 file."""


def require_file(path: str | Path) -> Path:
    """``path`` as a :class:`~pathlib.Path`, or a :class:`LogFormatError` naming it when it is no readable file.

    The message says whether the path does not exist, is a directory, or is something else (a device, a
    pipe).
    """
    source = Path(path)
    if source.is_file():
        return source
    if source.is_dir():
        raise LogFormatError(f"{source}: is a directory, not a flight-log file; name the log file in it")
    if source.exists():
        raise LogFormatError(f"{source}: not a regular file (a device, pipe or socket); expected a flight-log file")
    raise LogFormatError(f"{source}: no such flight-log file")


_MAT_HEADER = 128
_MAT_COMPRESSED = 15


def mat_truncation(source: Path) -> str | None:
    """Why a MATLAB v5 file is cut short, or None when it is complete (or not a v5 file at all).

    Walks the top-level data elements after the 128-byte header: each tag gives its type and byte count
    (uncompressed elements are padded to 8 bytes; a "small" element packs its data into the tag). A file
    whose last element runs past its end was truncated, for example by an interrupted copy.

    Parameters
    ----------
    source : Path
        The file.

    Returns
    -------
    str or None
        ``"truncated: ..."`` with the element, its declared size and the bytes left; None otherwise.
    """
    try:
        with source.open("rb") as handle:
            header = handle.read(_MAT_HEADER)
            size = source.stat().st_size
            if len(header) < _MAT_HEADER:
                return None if not header.startswith(b"MATLAB") else (
                    f"truncated: {size} bytes, shorter than the {_MAT_HEADER}-byte MATLAB header")
            order = {b"IM": "<", b"MI": ">"}.get(header[126:128])
            if order is None or struct.unpack(order + "H", header[124:126])[0] != 0x0100:
                return None
            position, index = _MAT_HEADER, 0
            while position < size:
                handle.seek(position)
                tag = handle.read(8)
                if len(tag) < 8:
                    return (f"truncated: data element {index + 1} at byte {position} has only {len(tag)} of the "
                            f"8 bytes of its tag ({size} bytes in all)")
                kind, count = struct.unpack(order + "II", tag)
                if kind >> 16:  # small data element: the data is in the tag
                    position, index = position + 8, index + 1
                    continue
                end = position + 8 + count + (0 if kind == _MAT_COMPRESSED else -count % 8)
                if position + 8 + count > size:
                    return (f"truncated: data element {index + 1} at byte {position} declares {count} bytes, "
                            f"only {size - position - 8} remain ({size} bytes in all)")
                position, index = end, index + 1
    except OSError:
        return None
    return None


def load_mat(source: Path, layout: str, **options: Any) -> dict[str, Any]:
    """``scipy.io.loadmat(source, **options)``, with load failures raised as :class:`LogFormatError`.

    ``layout`` names the expected layout in the message ("UMN Thor", "InertialNav", ...); a file cut short
    is reported as truncated (:func:`mat_truncation`).
    """
    cut = mat_truncation(source)
    if cut is not None:
        raise LogFormatError(f"{source}: unreadable MATLAB file, {cut}; copy the log again")
    try:
        return dict(scipy.io.loadmat(str(source), **options))
    except MAT_LOAD_ERRORS as exc:
        raise LogFormatError(
            f"{source}: expected a MATLAB v5 file of the {layout} layout, could not load it (damaged or "
            f"unreadable): {exc}"
        ) from exc


def mat_variables(source: Path) -> set[str] | None:
    """The variable names of a MATLAB v5 file (``scipy.io.whosmat``), or None when it is not one."""
    try:
        return {entry[0] for entry in scipy.io.whosmat(str(source))}
    except MAT_LOAD_ERRORS:
        return None


def get_channel(source: Mapping[str, Any], name: str, where: str) -> Any:
    """Return ``source[name]`` or raise a :class:`LogFormatError` naming the missing channel.

    Parameters
    ----------
    source
        The channels of a log (a loaded ``.mat`` dictionary, a struct's fields, a topic's fields).
    name
        The channel looked for.
    where
        Where it was looked for, for the message (``"flight_data"``, a file name, a topic).

    Returns
    -------
    object
        The raw value, unconverted.
    """
    if name not in source:
        found = sorted(key for key in source if not str(key).startswith("__"))
        shown = ", ".join(found[:12]) + (", ..." if len(found) > 12 else "")
        raise LogFormatError(f"{where}: missing channel {name!r}; found {len(found)} channels: {shown or 'none'}")
    return source[name]


def _numeric(name: str, value: Any) -> FloatArray:
    array = np.asarray(value)
    if array.dtype.kind not in "biuf":
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise LogFormatError(
                f"{name}: expected a numeric channel, found values of type {np.asarray(value).dtype}"
            ) from exc
    return np.array(array, dtype=float)


def as_time(name: str, value: Any, *, allow_empty: bool = False) -> FloatArray:
    """A time vector in s: numeric, 1-D, not all NaN.

    Parameters
    ----------
    name
        The channel name for messages.
    value
        The raw values.
    allow_empty
        Accept zero samples (a GPS table with no epochs); otherwise at least one sample is required.

    Returns
    -------
    FloatArray
        A float64 copy.
    """
    t = _numeric(name, value)
    if t.ndim != 1:
        raise LogFormatError(f"{name}: expected a 1-D time vector (N,), found shape {t.shape}")
    if t.size == 0 and not allow_empty:
        raise LogFormatError(f"{name}: expected at least one time stamp, found none")
    if t.size and np.all(np.isnan(t)):
        raise LogFormatError(f"{name}: expected time stamps in s, found only NaN")
    return t


def as_channel(name: str, value: Any, length: int, columns: int | None = None) -> FloatArray:
    """A data channel: numeric, ``(length,)`` or ``(length, columns)``, not all NaN.

    Parameters
    ----------
    name
        The channel name for messages.
    value
        The raw values.
    length
        The number of samples of its time vector.
    columns
        The number of columns, or None for a 1-D channel.

    Returns
    -------
    FloatArray
        A float64 copy.
    """
    array = _numeric(name, value)
    if columns is None and array.ndim == 0 and length == 1:
        array = array.reshape(1)
    if columns is not None and array.ndim == 1 and length == 1 and array.size == columns:
        array = array.reshape(1, columns)
    expected = f"({length},)" if columns is None else f"({length}, {columns})"
    ndim = 1 if columns is None else 2
    if array.ndim != ndim or (columns is not None and array.shape[1] != columns):
        raise LogFormatError(f"{name}: expected shape {expected}, found {array.shape}")
    if array.shape[0] != length:
        raise LogFormatError(
            f"{name}: expected {length} samples to match its time vector, found {array.shape[0]} (length mismatch)"
        )
    if array.size and np.all(np.isnan(array)):
        raise LogFormatError(f"{name}: expected numeric samples, found only NaN")
    return array


def _median_norm(rows: FloatArray) -> float:
    finite = rows[np.all(np.isfinite(rows), axis=1)]
    norms = np.linalg.norm(finite, axis=1)
    norms = norms[norms > 0.0]
    return float(np.median(norms)) if norms.size else float("nan")


def check_accel_units(name: str, accel: FloatArray) -> None:
    """Raise unless the median ``|f|`` of an (N, 3) accelerometer lies within 0.5–2 g.

    A median near 1 means the channel is in units of g; near 1000 in milli-g. Zero rows (placeholders)
    and non-finite rows are left out of the median.
    """
    median = _median_norm(accel)
    low, high = ACCEL_MEDIAN_RANGE
    if np.isfinite(median) and not low <= median <= high:
        hint = "units of g?" if median < low else "a unit smaller than m/s²?"
        raise LogFormatError(
            f"{name}: expected specific force in m/s² with a median |f| near g = {STANDARD_GRAVITY:.2f} "
            f"(within {low:.2f} to {high:.2f}), found {median:.4g} ({hint})"
        )


def check_gyro_units(name: str, gyro: FloatArray, accel: FloatArray) -> None:
    """Raise when the median ``|ω|`` at rest exceeds 1 rad/s, which suggests deg/s.

    "At rest" are the samples whose specific-force magnitude is within 0.5 m/s² of g; with fewer than
    10 of them every finite sample is used. ``accel`` has the rows of ``gyro``.
    """
    finite = np.all(np.isfinite(gyro), axis=1) & np.all(np.isfinite(accel), axis=1)
    rest = finite & (np.abs(np.linalg.norm(np.where(finite[:, None], accel, 0.0), axis=1) - STANDARD_GRAVITY)
                     < _REST_TOLERANCE)
    rows = gyro[rest] if np.count_nonzero(rest) >= _REST_MIN_SAMPLES else gyro
    finite_rows = rows[np.all(np.isfinite(rows), axis=1)]
    if finite_rows.size == 0:
        return
    median = float(np.median(np.linalg.norm(finite_rows, axis=1)))
    if median > GYRO_REST_MEDIAN_MAX:
        raise LogFormatError(
            f"{name}: expected rad/s with a median |ω| at rest ≤ {GYRO_REST_MEDIAN_MAX:g} rad/s, "
            f"found {median:.4g} (degrees?)"
        )


def zero_rows_to_nan(rows: FloatArray) -> FloatArray:
    """Copy of (N, 3) ``rows`` with the all-zero rows (a logger's placeholder, Thor sample 0) set to NaN."""
    out = np.array(rows, dtype=float)
    out[np.all(out == 0.0, axis=1)] = np.nan
    return out


def _differs(a: FloatArray, b: FloatArray) -> NDArray[np.bool_]:
    """Element-wise "changed" with NaN equal to NaN."""
    return (a != b) & ~(np.isnan(a) & np.isnan(b))


def changed_rows(values: FloatArray, *, include_first: bool = True) -> NDArray[np.intp]:
    """Indices of the rows of ``values`` (N,) or (N, k) that differ from the previous row (NaN equals NaN).

    Used to find new samples in sample-and-hold channels (SwissLog1's magnetometer).
    """
    array = np.asarray(values, dtype=float)
    if array.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    flat = array.reshape(array.shape[0], -1)
    new = np.any(_differs(flat[1:], flat[:-1]), axis=1)
    first = np.array([include_first])
    return np.flatnonzero(np.concatenate([first, new]))


def gps_epochs(
    t: ArrayLike,
    tow: ArrayLike | None,
    lat: ArrayLike,
    lon: ArrayLike,
    alt: ArrayLike,
    vel_ned: ArrayLike,
    *,
    include_first: bool = True,
) -> NDArray[np.intp]:
    """Indices of the samples that start a new GPS epoch (thesis Section 4.2; Thor preparation step 3).

    A sample is a new epoch when the receiver time of week changed, where it is finite at both this
    and the previous sample; otherwise when any of (lat, lon, alt, v_ned) changed, since
    sample-and-hold logs repeat values. Validity (placeholders, frozen receivers) is judged later
    by the filter, not here.

    Parameters
    ----------
    t
        Sample times (N,), used for the length check.
    tow
        Receiver time of week (N,) in s, NaN where unknown, or None.
    lat, lon, alt
        Position (N,) in degrees and metres.
    vel_ned
        Velocity (N, 3) in m/s.
    include_first
        Whether sample 0 opens an epoch. True for logs with one row per GPS message; False for
        sample-and-hold logs, whose first sample holds a value of unknown age (Thor: TOW 0).

    Returns
    -------
    numpy.ndarray
        Increasing indices (K,) of the epoch samples.
    """
    time = as_time("gps.t", t, allow_empty=True)
    n = time.size
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    fields = np.column_stack(
        [
            as_channel("gps.lat", lat, n),
            as_channel("gps.lon", lon, n),
            as_channel("gps.alt", alt, n),
            as_channel("gps.vel_ned", vel_ned, n, 3),
        ]
    )
    other = np.any(_differs(fields[1:], fields[:-1]), axis=1)
    if tow is None:
        new = other
    else:
        week = np.array(tow, dtype=float).reshape(-1)
        if week.size != n:
            raise LogFormatError(f"gps.tow: expected {n} samples to match gps.t, found {week.size} (length mismatch)")
        known = np.isfinite(week[1:]) & np.isfinite(week[:-1])
        new = np.where(known, week[1:] != week[:-1], other)
    return np.flatnonzero(np.concatenate([np.array([include_first]), new]))


def fit_hard_iron(
    field: ArrayLike, mask: ArrayLike | None = None
) -> tuple[FloatArray, float, float]:
    """Hard-iron offset by a linear least-squares sphere fit (Thor preparation step 2).

    Solves ``|m|² = 2 c·m + (R² − |c|²)`` for the centre ``c`` and radius ``R`` over the finite rows
    of ``field`` selected by ``mask``.

    Parameters
    ----------
    field
        Magnetometer samples (M, 3), body FRD, any unit.
    mask
        Boolean (M,) selecting the samples to fit (for Thor, the 213–380 s window); None uses all.

    Returns
    -------
    offset : FloatArray
        The sphere centre (3,), to be subtracted from every sample.
    radius : float
        The sphere radius (the local field magnitude), in the unit of ``field``.
    residual_rms : float
        RMS of ``|m − c| − R`` over the fitted samples.

    Examples
    --------
    Samples of a 0.5 G field in random directions, shifted by a hard-iron offset:

    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> directions = rng.normal(size=(200, 3))
    >>> field = 0.5 * directions / np.linalg.norm(directions, axis=1, keepdims=True) + [0.1, -0.2, 0.05]
    >>> offset, radius, residual_rms = fit_hard_iron(field)
    >>> offset.round(3).tolist(), round(radius, 3), bool(residual_rms < 1e-9)
    ([0.1, -0.2, 0.05], 0.5, True)
    """
    samples = _numeric("mag.field", field)
    if samples.ndim != 2 or samples.shape[1] != 3:
        raise LogFormatError(f"mag.field: expected shape (M, 3), found {samples.shape}")
    selected = np.ones(samples.shape[0], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if selected.shape != (samples.shape[0],):
        raise LogFormatError(f"hard-iron mask: expected shape ({samples.shape[0]},), found {selected.shape}")
    rows = samples[selected & np.all(np.isfinite(samples), axis=1)]
    design = np.column_stack([2.0 * rows, np.ones(rows.shape[0])])
    if rows.shape[0] < 4 or np.linalg.matrix_rank(design) < 4:
        raise LogFormatError(
            f"hard-iron fit: expected at least 4 finite, non-coplanar samples, found {rows.shape[0]} "
            "(rank-deficient); widen the fit window"
        )
    solution, *_ = np.linalg.lstsq(design, np.sum(rows**2, axis=1), rcond=None)
    offset = solution[:3]
    radius = float(np.sqrt(max(float(solution[3] + offset @ offset), 0.0)))  # = mean |m - c|² >= 0
    residual = np.linalg.norm(rows - offset, axis=1) - radius
    return np.array(offset, dtype=float), radius, float(np.sqrt(np.mean(residual**2)))


def hard_iron_fit_problem(radius: float, residual_rms: float, unit: str) -> str | None:
    """Why a hard-iron fit does not describe the Earth's field, or None when it does.

    The sphere's radius is the local field magnitude and must lie within :data:`EARTH_FIELD_G` (with a
    margin of a quarter); the RMS residual must stay below :data:`HARD_IRON_RESIDUAL_MAX_G`. A
    magnetometer disturbed in the fit window (a spike, a motor's field) breaks one or both.

    Parameters
    ----------
    radius : float
        The fitted radius in ``unit``.
    residual_rms : float
        The fit's RMS residual in ``unit``.
    unit : str
        The magnetometer's unit (``"G"``, ``"mG"``, ``"uT"``...); an unknown unit skips the check.

    Returns
    -------
    str or None
        The numbers that fail, in gauss, or None.

    Examples
    --------
    >>> hard_iron_fit_problem(0.54, 0.011, "G") is None
    True
    >>> hard_iron_fit_problem(5.0, 0.096, "G")
    'radius 5.000 G outside the Earth field range 0.22-0.67 G; RMS residual 0.096 G above 0.05 G'
    """
    scale = _GAUSS_PER_UNIT.get(unit)
    if scale is None:
        return None
    radius_g, residual_g = radius * scale, residual_rms * scale
    low, high = EARTH_FIELD_G
    problems = []
    if not (0.75 * low <= radius_g <= 1.25 * high):
        problems.append(f"radius {radius_g:.3f} G outside the Earth field range {low:g}-{high:g} G")
    if not residual_g <= HARD_IRON_RESIDUAL_MAX_G:
        problems.append(f"RMS residual {residual_g:.3f} G above {HARD_IRON_RESIDUAL_MAX_G:g} G")
    return "; ".join(problems) or None
