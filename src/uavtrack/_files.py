"""Files as every command writes them: the output-folder check, atomic writes, the folder lock.

Each function here turns an ``OSError`` into an :class:`~uavtrack.errors.OutputPathError` whose
one-line message names the path and the operating system's reason, so the command line can print
it without a traceback. Writes go to a temporary file beside the target, are flushed to disk and
then renamed over it (``os.replace`` is atomic on POSIX): an interrupted or failed write never
leaves a file that looks complete. Only the layers that own files (``experiments``, ``reporting``,
the log readers) use this module.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from .errors import FolderLockedError, OutputPathError

__all__ = [
    "FolderLock",
    "atomic_open",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "os_error_text",
    "prepare_output_dir",
]

LOCK_NAME = ".uavtrack.lock"
"""File in an output folder whose ``flock`` marks the folder as in use (it holds the owner's pid)."""


def os_error_text(exc: OSError) -> str:
    """``"PATH: reason"`` for an ``OSError`` (the errno text, not Python's repr)."""
    reason = exc.strerror or (errno.errorcode.get(exc.errno or 0) if exc.errno else None) or str(exc)
    where = exc.filename if exc.filename is not None else ""
    return f"{where}: {reason}" if where else str(reason)


def prepare_output_dir(path: Path | str, *, argument: str = "--out") -> Path:
    """Create the output folder ``path`` (and its parents) and check that files can be written in it.

    Run before any work, so that a bad path costs nothing.

    Parameters
    ----------
    path : Path or str
        The folder a command writes into.
    argument : str
        The option the path came from, for the message.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    OutputPathError
        ``path`` is an existing file, lies under a file, or cannot be created or written.

    Examples
    --------
    >>> import tempfile
    >>> folder = prepare_output_dir(Path(tempfile.mkdtemp()) / "run")
    >>> folder.is_dir()
    True
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"{argument} {folder}: exists and is not a folder")
    for parent in folder.parents:
        if parent.exists() and not parent.is_dir():
            raise OutputPathError(f"{argument} {folder}: {parent} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-"):
            pass
    except OSError as exc:
        raise OutputPathError(f"{argument} {folder}: cannot write there ({exc.strerror or exc})") from exc
    return folder


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed over ``path`` when the block succeeds.

    For writers that take a file name (``savefig``, ``np.savez``). The temporary file keeps the
    target's suffix, so such writers pick the same format. On an error it is removed and the
    target is left as it was.

    Examples
    --------
    >>> import tempfile
    >>> target = Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_text("done")
    >>> target.read_text()
    'done'
    """
    target = Path(path)
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=f".tmp{target.suffix}")
    os.close(fd)
    tmp = Path(name)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; the target gets the usual mode of a new file
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError) and not isinstance(exc, OutputPathError):
            raise OutputPathError(f"writing {target}: {exc.strerror or exc}") from exc
        raise


@contextlib.contextmanager
def atomic_open(path: Path | str, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """``open`` for writing whose result appears at ``path`` only when the block succeeds.

    Examples
    --------
    >>> import csv, tempfile
    >>> target = Path(tempfile.mkdtemp()) / "rows.csv"
    >>> with atomic_open(target, newline="") as handle:
    ...     csv.writer(handle).writerow([1, 2])
    5
    >>> target.read_bytes()
    b'1,2\\r\\n'
    """
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as handle:
        yield handle
        handle.flush()


def atomic_write_bytes(path: Path | str, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_open(path, "wb") as handle:
        handle.write(data)
    return Path(path)


def atomic_write_text(path: Path | str, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path.

    Examples
    --------
    >>> import tempfile
    >>> atomic_write_text(Path(tempfile.mkdtemp()) / "note.md", "# title").read_text()
    '# title'
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


class FolderLock:
    """An exclusive lock on an output folder for as long as a command writes into it.

    ``fcntl.flock`` on ``DIR/.uavtrack.lock``; the file holds the owner's pid and command. The
    kernel releases the lock when the owner exits or dies, so a killed run never leaves a stale
    lock. A second command on the same folder is refused with the holder's pid.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> with FolderLock(folder, "demo"):
    ...     (folder / LOCK_NAME).exists()
    True
    """

    def __init__(self, folder: Path | str, command: str) -> None:
        self.folder = Path(folder)
        self.command = command
        self._handle: IO[str] | None = None

    def __enter__(self) -> FolderLock:
        path = self.folder / LOCK_NAME
        try:
            handle = open(path, "a+", encoding="utf-8")
        except OSError as exc:
            raise OutputPathError(f"{path}: cannot create the folder lock ({exc.strerror or exc})") from exc
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as exc:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise FolderLockedError(f"{self.folder} is in use by {holder}; wait for it to finish or use "
                                    "another folder") from exc
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()} ({self.command})\n")
        handle.flush()
        self._handle = handle
        return self

    def __exit__(self, *exc_info: object) -> None:
        if self._handle is not None:
            with contextlib.suppress(OSError):
                self._handle.seek(0)
                self._handle.truncate()
            self._handle.close()
            self._handle = None
