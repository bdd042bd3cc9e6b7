"""Flight-log readers: every format into one :class:`FlightLog` in uavtrack conventions.

These are the only I/O modules of the estimators (docs/theory/attitude-filters.md, log readers;
docs/conventions.md). :func:`read_log` picks the reader by content (:func:`detect_format`,
``uavtrack estimate --format auto``): a ``.ulg`` file (or the ULog magic bytes) is ULog; a ``.npz`` with its
JSON sidecar and the format marker is a log written by ``uavtrack fly`` (:mod:`.npz`, format
``"uavtrack-npz"``, docs/theory/nonlinear-flight.md, output); a ``.mat`` holding ``flight_data`` and
``flight_info`` is UMN Thor, one holding ``IMUtime`` and ``angRate`` is InertialNav, one holding ``IMU`` and
``IMU_label`` is a Mission Planner export. :func:`save_flight_log` writes any :class:`FlightLog` in the ``.npz``
format.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from uavtrack.errors import LogFormatError

from .apm_mat import read_apm_mat
from .inertialnav import read_inertialnav_mat
from .npz import FORMAT_NAME as NPZ_FORMAT
from .npz import check_npz_log, read_npz_log, save_flight_log, sidecar_path
from .thor import prepare_thor, read_umn_thor
from .types import (
    AirStream,
    FlightLog,
    GpsStream,
    ImuStream,
    MagStream,
    ReferenceStream,
    ThrottleStream,
    TimedChannel,
    TruthStream,
)
from .ulog import PyulogMissingError, read_ulog
from .utils import (
    HardIronFitWarning,
    LogUnitWarning,
    fit_hard_iron,
    gps_epochs,
    mat_truncation,
    mat_variables,
    require_file,
    sha256_of,
)

__all__ = [
    "FORMATS",
    "NPZ_FORMAT",
    "AirStream",
    "FlightLog",
    "GpsStream",
    "HardIronFitWarning",
    "ImuStream",
    "LogUnitWarning",
    "MagStream",
    "PyulogMissingError",
    "ReferenceStream",
    "ThrottleStream",
    "TimedChannel",
    "TruthStream",
    "detect_format",
    "fit_hard_iron",
    "gps_epochs",
    "prepare_thor",
    "read_apm_mat",
    "read_inertialnav_mat",
    "read_log",
    "read_npz_log",
    "read_ulog",
    "read_umn_thor",
    "save_flight_log",
    "sha256_of",
    "sidecar_path",
]

ULOG_MAGIC = b"ULog\x01\x12\x35"

_MAT_SIGNATURES: tuple[tuple[str, tuple[str, str]], ...] = (
    ("thor", ("flight_data", "flight_info")),
    ("inertialnav", ("IMUtime", "angRate")),
    ("apm-mat", ("IMU", "IMU_label")),
)


def _read_thor_prepared(path: str | Path) -> FlightLog:
    return prepare_thor(read_umn_thor(path))


FORMATS: dict[str, Callable[[str | Path], FlightLog]] = {
    "thor": _read_thor_prepared,
    "inertialnav": read_inertialnav_mat,
    "apm-mat": read_apm_mat,
    "ulog": read_ulog,
    NPZ_FORMAT: read_npz_log,
}
"""Format name -> reader; "thor" returns ``prepare_thor(read_umn_thor(path))`` (``--format thor``); "uavtrack-npz" is
:func:`read_npz_log`, the logs of ``uavtrack fly``."""


def detect_format(path: str | Path) -> str:
    """The format name of a log file, decided by its content (``uavtrack estimate --format auto``).

    Parameters
    ----------
    path
        The log file.

    Returns
    -------
    str
        One of ``"thor"``, ``"inertialnav"``, ``"apm-mat"``, ``"ulog"``, ``"uavtrack-npz"``.

    Raises
    ------
    LogFormatError
        A missing file; a ``.npz`` that is not a ``uavtrack fly`` log (no format marker), whose JSON sidecar
        is missing or whose format version is not the one read here (:func:`check_npz_log`); or a file that
        matches no format, with what was looked for.
    """
    source = require_file(path)
    with source.open("rb") as handle:
        head = handle.read(len(ULOG_MAGIC))
    if source.suffix.lower() == ".ulg" or head == ULOG_MAGIC:
        return "ulog"
    if source.suffix.lower() == ".npz":
        check_npz_log(source)
        return NPZ_FORMAT
    looked_for = "; ".join(f"{' and '.join(names)} ({name})" for name, names in _MAT_SIGNATURES)
    cut = mat_truncation(source)
    if cut is not None:
        raise LogFormatError(f"{source}: unreadable MATLAB file, {cut}; copy the log again")
    variables = mat_variables(source)
    if variables is None:
        raise LogFormatError(
            f"{source}: not a known flight log: no ULog header ({ULOG_MAGIC!r}) or .ulg name, and not readable "
            f"as a MATLAB v5 file; looked for .mat variables {looked_for}"
        )
    for name, names in _MAT_SIGNATURES:
        if all(variable in variables for variable in names):
            return name
    found = ", ".join(sorted(variables)[:12]) or "none"
    raise LogFormatError(f"{source}: a .mat file of no known layout: looked for {looked_for}; found variables {found}")


def read_log(path: str | Path, format: str = "auto") -> FlightLog:
    """Read a flight log of any supported format (docs/theory/attitude-filters.md, log readers).

    Parameters
    ----------
    path : str or pathlib.Path
        The log file: a ``.mat`` (UMN Thor, InertialNav, Mission Planner export), a ``.ulg`` (PX4 ULog) or
        the ``.npz`` archive of a ``uavtrack fly`` log (with its ``.json`` sidecar next to it).
    format : str, default "auto"
        ``"auto"`` (decide by content, :func:`detect_format`) or one of :data:`FORMATS`:
        ``"thor"`` (read and prepared, :func:`prepare_thor`), ``"inertialnav"``, ``"apm-mat"``, ``"ulog"``,
        ``"uavtrack-npz"`` (:func:`read_npz_log`).

    Returns
    -------
    FlightLog
        The log in uavtrack conventions, each stream on its own time base: ``imu.t`` (N,), ``imu.gyro`` and
        ``imu.accel`` (N, 3) in rad/s and m/s² (specific force, body FRD), ``mag.field`` (M, 3), one GPS row
        per epoch (``gps.vel_ned`` (K, 3)), and the optional air data, throttle, reference and truth.

    Raises
    ------
    LogFormatError
        An unknown format name, or any error of :func:`detect_format` and the readers.

    Examples
    --------
    Write a two-second standing log of the kinematic generator in the ``.npz`` format and read it back:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from uavtrack.estimation.logs import read_log, save_flight_log
    >>> from uavtrack.sim.logs.kinematic_flight import generate_log
    >>> from uavtrack.sim.logs.kinematic_profiles import still
    >>> log = generate_log(still(2.0))
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = save_flight_log(log, Path(folder) / "still.npz")
    ...     back = read_log(path)
    >>> back.imu.gyro.shape, back.gps.vel_ned.shape, back.mag.unit
    ((101, 3), (9, 3), 'G')
    >>> bool(np.allclose(back.imu.accel[0], [0.0, 0.0, -9.80665]))  # specific force at rest, level
    True
    >>> bool(np.array_equal(back.imu.accel, log.imu.accel))
    True
    """
    name = detect_format(path) if format == "auto" else format
    if name not in FORMATS:
        raise LogFormatError(f"format: expected 'auto' or one of {', '.join(FORMATS)}, found {format!r}")
    return FORMATS[name](path)
