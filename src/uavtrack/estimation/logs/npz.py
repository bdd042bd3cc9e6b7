"""The ``.npz`` flight-log format of ``uavtrack fly`` (docs/theory/nonlinear-flight.md, output).

See also docs/theory/attitude-filters.md (flight logs).

A log is two files side by side:

* ``<stem>.npz``, a compressed NumPy archive (no pickles) with one array per stream field, named
  ``<stream>.<field>`` (``imu.t``, ``imu.gyro``, ``gps.tow``, ``truth.on_ground``…), the extras as
  ``extras.<k>.t`` and ``extras.<k>.value`` (``k`` the position of the channel in the sidecar's list of
  names), and the format marker :data:`MARKER_KEY`, a string ``"uavtrack-npz <version>"``;
* ``<stem>.json``, the sidecar: ``format`` (:data:`FORMAT_NAME`), ``version`` (:data:`FORMAT_VERSION`),
  ``npz`` (the archive's file name), ``npz_sha256``, ``streams`` (stream -> its array fields present in
  the archive; the optional streams that the log lacks are absent), ``strings`` (``mag.unit``,
  ``air.kind``, ``reference.label``), ``extras`` (the channel names in order), ``events`` and ``meta``.

Arrays are stored as they are in the log, so :func:`read_npz_log` returns every stream bitwise equal to the
one saved (float64, the bool ``valid`` and ``on_ground`` flags, NaN payloads and signed zeros included).
``events`` and ``meta`` go through JSON: numbers and strings round-trip exactly, tuples come back as lists.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from uavtrack._files import atomic_open, atomic_write_text
from uavtrack.errors import InvalidValueError, LogFormatError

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
from .utils import require_file

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "MARKER_KEY",
    "check_npz_log",
    "read_npz_log",
    "save_flight_log",
    "sidecar_path",
]

FORMAT_NAME = "uavtrack-npz"
"""Format name of the sidecar and of ``FORMATS`` in :mod:`uavtrack.estimation.logs`."""

FORMAT_VERSION = 1
"""Version of the layout written by :func:`save_flight_log`; the reader accepts only this one."""

MARKER_KEY = "__uavtrack_format__"
"""Archive entry holding ``"uavtrack-npz <version>"``: what tells our ``.npz`` from any other."""

_FIELDS: dict[str, tuple[str, ...]] = {
    "imu": ("t", "gyro", "accel"),
    "mag": ("t", "field"),
    "gps": ("t", "lat_deg", "lon_deg", "alt_m", "vel_ned", "tow", "fix"),
    "air": ("t", "speed", "aoa", "aos"),
    "throttle": ("t", "value"),
    "reference": ("t", "q_wxyz", "valid"),
    "truth": ("t", "q_wxyz", "bias", "wind_ned", "pos_ned", "vel_ned", "airspeed", "on_ground"),
}
_STRINGS = {"mag": ("unit",), "air": ("kind",), "reference": ("label",)}
_REQUIRED = ("imu", "mag", "gps")
_LOAD_ERRORS = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error)
_OPTIONAL_FIELDS = {"air": ("aoa", "aos")}
_TYPES: dict[str, type] = {
    "imu": ImuStream,
    "mag": MagStream,
    "gps": GpsStream,
    "air": AirStream,
    "throttle": ThrottleStream,
    "reference": ReferenceStream,
    "truth": TruthStream,
}


def sidecar_path(path: str | Path) -> Path:
    """The JSON sidecar ``<stem>.json`` next to the archive ``<stem>.npz``."""
    return Path(path).with_suffix(".json")


def _marker() -> str:
    return f"{FORMAT_NAME} {FORMAT_VERSION}"


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def save_flight_log(log: FlightLog, path: str | Path) -> Path:
    """Save a flight log as a compressed ``.npz`` plus its JSON sidecar (docs/theory/nonlinear-flight.md, output).

    Parameters
    ----------
    log : FlightLog
        Any flight log (simulated or read from a real file).
    path : str or pathlib.Path
        The archive, ending in ``.npz``; the sidecar is written to :func:`sidecar_path` (both overwritten).

    Returns
    -------
    pathlib.Path
        The archive's path.

    Raises
    ------
    InvalidValueError
        ``log`` is not a :class:`FlightLog`, ``path`` does not end in ``.npz``, or ``meta`` / ``events`` are not
        JSON-serializable.
    OutputPathError
        A file cannot be written (full disk, a folder that is a file); neither file is left half written.
    """
    if not isinstance(log, FlightLog):
        raise InvalidValueError(f"log must be a FlightLog; got {type(log).__name__}")
    target = Path(path)
    if target.suffix.lower() != ".npz":
        raise InvalidValueError(f"path must name a .npz file (the sidecar goes next to it as .json); got {str(path)!r}")
    arrays: dict[str, np.ndarray] = {MARKER_KEY: np.array(_marker())}
    streams: dict[str, list[str]] = {}
    strings: dict[str, str] = {}
    for stream, names in _FIELDS.items():
        value = getattr(log, stream)
        if value is None:
            continue
        present = []
        for name in names:
            array = getattr(value, name)
            if array is None:
                continue
            arrays[f"{stream}.{name}"] = np.asarray(array)
            present.append(name)
        streams[stream] = present
        for name in _STRINGS.get(stream, ()):
            strings[f"{stream}.{name}"] = str(getattr(value, name))
    extras = list(log.extras)
    for k, name in enumerate(extras):
        arrays[f"extras.{k}.t"] = np.asarray(log.extras[name].t)
        arrays[f"extras.{k}.value"] = np.asarray(log.extras[name].value)
    header: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "npz": target.name,
        "streams": streams,
        "strings": strings,
        "extras": extras,
        "events": dict(log.events),
        "meta": dict(log.meta),
    }
    try:
        json.dumps(header, default=_json_default)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"log.meta and log.events must be JSON-serializable: {exc}") from exc
    target.parent.mkdir(parents=True, exist_ok=True)
    # each file appears whole or not at all; a sidecar left from an earlier save no longer matches the new
    # archive's sha256, so a crash between the two renames is detected by the reader
    with atomic_open(target, "wb") as handle:
        np.savez_compressed(handle, allow_pickle=False, **arrays)
    header["npz_sha256"] = _sha256(target)
    atomic_write_text(sidecar_path(target), json.dumps(header, indent=1, default=_json_default) + "\n")
    return target


def _open_archive(source: Path) -> Any:
    # np.load takes any file without the zip or .npy magic for a pickle, and says so ("allow_pickle"): an .npz
    # is a zip archive, so anything else is refused here by its first bytes
    try:
        with source.open("rb") as handle:
            head = handle.read(4)
    except OSError as exc:
        raise LogFormatError(f"{source}: cannot read it: {exc.strerror or exc}") from exc
    if head != b"PK\x03\x04" and head != b"PK\x05\x06":
        shown = "an empty file" if not head else f"it starts with {head!r}"
        raise LogFormatError(
            f"{source}: not a NumPy .npz archive (a zip file starting with b'PK\\x03\\x04'); {shown}. A "
            f"{FORMAT_NAME} log is the .npz that uavtrack fly writes, with its .json sidecar"
        )
    try:
        archive = np.load(source, allow_pickle=False)
    except _LOAD_ERRORS as exc:
        raise LogFormatError(
            f"{source}: expected a NumPy .npz archive ({FORMAT_NAME}), could not open it (truncated or damaged): "
            f"{exc}"
        ) from exc
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise LogFormatError(f"{source}: expected a NumPy .npz archive ({FORMAT_NAME}), found a single array")
    return archive


def _archive_marker(source: Path) -> str:
    with _open_archive(source) as archive:
        if MARKER_KEY not in archive.files:
            found = ", ".join(sorted(archive.files)[:8]) or "none"
            raise LogFormatError(
                f"{source}: a .npz file that is not a uavtrack fly log: no {MARKER_KEY} entry (found arrays {found})"
            )
        try:
            return str(archive[MARKER_KEY][()])
        except _LOAD_ERRORS as exc:
            raise LogFormatError(f"{source}: unreadable {MARKER_KEY} entry: {exc}") from exc


def _read_sidecar(source: Path) -> dict[str, Any]:
    sidecar = sidecar_path(source)
    if not sidecar.is_file():
        raise LogFormatError(f"{source}: a {FORMAT_NAME} log needs its JSON sidecar {sidecar.name}; not found")
    try:
        header = json.loads(sidecar.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise LogFormatError(
            f"{sidecar}: expected the JSON sidecar of {source.name}, could not parse it: {exc}"
        ) from exc
    if not isinstance(header, dict):
        raise LogFormatError(f"{sidecar}: expected a JSON object, found {type(header).__name__}")
    if header.get("format") != FORMAT_NAME:
        raise LogFormatError(f"{sidecar}: expected format {FORMAT_NAME!r}, found {header.get('format')!r}")
    if header.get("version") != FORMAT_VERSION:
        raise LogFormatError(
            f"{sidecar}: expected {FORMAT_NAME} version {FORMAT_VERSION}, found version {header.get('version')!r}"
        )
    for key, kind in (("streams", dict), ("strings", dict), ("extras", list), ("events", dict), ("meta", dict)):
        if not isinstance(header.get(key), kind):
            raise LogFormatError(f"{sidecar}: expected {key!r} as a JSON {kind.__name__}, found {header.get(key)!r}")
    return header


def check_npz_log(path: str | Path) -> Path:
    """Check that ``path`` is a ``uavtrack fly`` log (archive marker and sidecar) without reading its arrays.

    Parameters
    ----------
    path
        The ``.npz`` archive.

    Returns
    -------
    pathlib.Path
        The archive's path.

    Raises
    ------
    LogFormatError
        A missing file, an archive that NumPy cannot open, a ``.npz`` without the marker (not ours), a missing
        or unparsable sidecar, or a format name or version other than :data:`FORMAT_NAME`
        :data:`FORMAT_VERSION` in the sidecar or the marker.
    """
    source = require_file(path)
    marker = _archive_marker(source)
    _read_sidecar(source)
    if marker != _marker():
        raise LogFormatError(f"{source}: expected the archive marker {_marker()!r}, found {marker!r}")
    return source


def read_npz_log(path: str | Path) -> FlightLog:
    """Read a ``uavtrack fly`` log written by :func:`save_flight_log` (``uavtrack estimate --format auto``).

    Parameters
    ----------
    path
        The ``.npz`` archive; its sidecar ``<stem>.json`` must lie next to it.

    Returns
    -------
    FlightLog
        Every stream bitwise equal to the saved one; ``events`` and ``meta`` as saved (through JSON).

    Raises
    ------
    LogFormatError
        Any error of :func:`check_npz_log`; a sidecar that does not belong to the archive (its SHA-256
        differs); an array named in the sidecar that the archive lacks; an unreadable (corrupt) entry; a
        stream that fails the checks of :mod:`uavtrack.estimation.logs.types`.
    """
    source = check_npz_log(path)
    header = _read_sidecar(source)
    sidecar = sidecar_path(source)
    expected_sha = header.get("npz_sha256")
    if expected_sha is not None and expected_sha != _sha256(source):
        raise LogFormatError(
            f"{sidecar}: the sidecar does not belong to {source.name} (its npz_sha256 differs from the archive's); "
            "the archive was rewritten or corrupted after it was saved"
        )
    streams: dict[str, Any] = header["streams"]
    unknown = sorted(set(streams) - set(_FIELDS))
    if unknown:
        raise LogFormatError(f"{sidecar}: unknown streams {', '.join(unknown)}; expected some of {', '.join(_FIELDS)}")
    missing = [name for name in _REQUIRED if name not in streams]
    if missing:
        raise LogFormatError(f"{sidecar}: the required streams {', '.join(missing)} are missing")
    with _open_archive(source) as archive:

        def array(key: str) -> np.ndarray:
            if key not in archive.files:
                raise LogFormatError(f"{source}: the sidecar lists the array {key!r}, which the archive lacks")
            try:
                return np.asarray(archive[key])
            except _LOAD_ERRORS as exc:
                raise LogFormatError(f"{source}: corrupt archive entry {key!r}: {exc}") from exc

        built: dict[str, Any] = {}
        for stream, present in streams.items():
            if not isinstance(present, list):
                raise LogFormatError(f"{sidecar}: expected streams[{stream!r}] as a list of fields, found {present!r}")
            needed = [name for name in _FIELDS[stream] if name not in _OPTIONAL_FIELDS.get(stream, ())]
            if stream == "gps":
                needed = [name for name in needed if name not in ("tow", "fix")]
            lacking = [name for name in needed if name not in present]
            if lacking:
                raise LogFormatError(f"{sidecar}: stream {stream!r} lacks the fields {', '.join(lacking)}")
            values: dict[str, Any] = {name: array(f"{stream}.{name}") for name in present}
            for name in _STRINGS.get(stream, ()):
                key = f"{stream}.{name}"
                if key in header["strings"]:
                    values[name] = str(header["strings"][key])
            built[stream] = _TYPES[stream](**values)
        extras = {}
        for k, name in enumerate(header["extras"]):
            extras[str(name)] = TimedChannel(array(f"extras.{k}.t"), array(f"extras.{k}.value"))
    try:
        events = {str(name): float(time) for name, time in header["events"].items()}
    except (TypeError, ValueError) as exc:
        raise LogFormatError(f"{sidecar}: expected events as name -> time in s, found {header['events']!r}") from exc
    return FlightLog(**built, extras=extras, events=events, meta=header["meta"])
