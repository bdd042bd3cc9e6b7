"""Running a command under a fault and judging how it ended.

A command that meets a fault must end with the documented exit code and a one-line message
without a traceback, and must leave no file that looks complete but is not.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

from typer.testing import CliRunner

from uavtrack.cli import app

runner = CliRunner()


@dataclass(frozen=True)
class Outcome:
    """Exit code and the text a command printed."""

    exit_code: int
    stdout: str
    stderr: str

    @property
    def error_lines(self) -> list[str]:
        """The lines of standard error that are not blank."""
        return [line for line in self.stderr.splitlines() if line.strip()]


def invoke(args: list[str]) -> Outcome:
    """Run ``uavtrack ARGS`` in this process."""
    result = runner.invoke(app, args)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise AssertionError(f"uavtrack {' '.join(args)} raised {result.exception!r}") from result.exception
    return Outcome(result.exit_code, result.stdout, result.stderr)


def invoke_with_file_size_limit(args: list[str], limit_bytes: int, cwd: Path) -> Outcome:
    """Run ``uavtrack ARGS`` in a subprocess that may write no file beyond ``limit_bytes`` (EFBIG).

    SIGXFSZ is ignored, so a write past the limit fails with ``OSError(EFBIG)`` as on a full disk.
    """

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    env = {**os.environ, "COLUMNS": "200", "MPLBACKEND": "Agg"}
    completed = subprocess.run([sys.executable, "-m", "uavtrack.cli", *args], capture_output=True, text=True,
                               preexec_fn=limit, cwd=cwd, env=env, timeout=600, check=False)
    return Outcome(completed.returncode, completed.stdout, completed.stderr)


def assert_one_line_error(outcome: Outcome, *, code: int = 2, mentions: tuple[str, ...] = ()) -> str:
    """The command failed with ``code`` and one ``error:`` line naming ``mentions``; returns the line."""
    text = outcome.stdout + outcome.stderr
    assert "Traceback" not in text, text
    assert outcome.exit_code == code, text
    lines = [line for line in outcome.error_lines if line.startswith("error:")]
    assert len(lines) == 1, text
    for word in mentions:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def looks_complete(path: Path) -> bool:
    """Whether a written file is whole: JSON parses, PNG and PDF end with their trailer, zips open."""
    data = path.read_bytes()
    suffix = path.suffix
    if suffix == ".json":
        try:
            json.loads(data)
        except ValueError:
            return False
        return True
    if suffix == ".png":
        return data.endswith(b"IEND\xaeB`\x82")
    if suffix == ".pdf":
        return data.rstrip().endswith(b"%%EOF")
    if suffix == ".npz":
        try:
            with zipfile.ZipFile(path) as archive:
                return archive.testzip() is None
        except zipfile.BadZipFile:
            return False
    if suffix in {".csv", ".md", ".toml", ".jsonl"}:
        return data.endswith(b"\n")
    return True


def assert_no_partial_files(folder: Path) -> None:
    """Every file left in ``folder`` is whole, and no temporary file of an atomic write is left."""
    for path in folder.rglob("*"):
        if path.is_file():
            assert ".tmp" not in path.name, f"temporary file left behind: {path}"
            assert looks_complete(path), f"{path} looks cut off ({path.stat().st_size} bytes)"
