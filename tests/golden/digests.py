"""Normalised digests of the files a command writes, for the check that a refactor changes no output.

Every file under an output folder gets one sha256 of its normalised content:

- JSON and JSON-lines: parsed, with the fields that change from run to run masked (the git
  revision, dates, timings such as ``wall_s`` and ``realtime_factor``, the campaign hash and the
  chunks' file hashes, which cover zip time stamps), paths replaced by ``<out>`` / ``<data>``, then
  dumped with sorted keys;
- TOML: parsed (a layout change with equal content keeps its digest);
- ``.npz``: each array's name, dtype, shape and bytes (not the zip container and its time stamps);
- PDF: the bytes without the creation and modification dates;
- anything else (CSV, Markdown, PNG): the bytes, with paths replaced.

The folder lock (``.uavtrack.lock``, which holds a pid) is left out.
"""

from __future__ import annotations

import hashlib
import io
import json
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

MASKED_KEYS = frozenset({"git_revision", "wall_s", "realtime_factor", "campaign_hash", "sha256", "created",
                         "created_at", "started_at", "finished_at", "date", "timestamp", "elapsed_s"})
"""JSON fields whose values change from run to run (masked wherever they appear)."""
SKIPPED = frozenset({".uavtrack.lock"})
_PDF_DATES = re.compile(rb"/(CreationDate|ModDate) \(D:[^)]*\)")


def _mask(value: Any, replacements: dict[str, str]) -> Any:
    if isinstance(value, dict):
        return {key: "<masked>" if key in MASKED_KEYS else _mask(item, replacements) for key, item in value.items()}
    if isinstance(value, list):
        return [_mask(item, replacements) for item in value]
    if isinstance(value, str):
        for old, new in replacements.items():
            value = value.replace(old, new)
        return value
    return value


def _replace_paths(data: bytes, replacements: dict[str, str]) -> bytes:
    for old, new in replacements.items():
        data = data.replace(old.encode(), new.encode())
    return data


def normalised(path: Path, replacements: dict[str, str]) -> bytes:
    """The normalised content of one output file (module docstring)."""
    suffix = path.suffix.lower()
    if suffix == ".json":
        return json.dumps(_mask(json.loads(path.read_text()), replacements), sort_keys=True).encode()
    if suffix == ".jsonl":
        lines = [json.dumps(_mask(json.loads(line), replacements), sort_keys=True)
                 for line in path.read_text().splitlines() if line.strip()]
        return "\n".join(lines).encode()
    if suffix == ".toml":
        return json.dumps(_mask(tomllib.loads(path.read_text()), replacements), sort_keys=True).encode()
    if suffix == ".npz":
        out = io.BytesIO()
        with np.load(path, allow_pickle=False) as archive:
            for name in sorted(archive.files):
                array = archive[name]
                out.write(f"{name}:{array.dtype.str}:{array.shape}:".encode())
                out.write(np.ascontiguousarray(array).tobytes())
        return out.getvalue()
    data = path.read_bytes()
    if suffix == ".pdf":
        data = _PDF_DATES.sub(b"", data)
    return _replace_paths(data, replacements)


def folder_digests(folder: Path, replacements: dict[str, str]) -> dict[str, str]:
    """``{relative path: sha256 of the normalised content}`` of every file under ``folder``."""
    return {path.relative_to(folder).as_posix(): hashlib.sha256(normalised(path, replacements)).hexdigest()
            for path in sorted(folder.rglob("*")) if path.is_file() and path.name not in SKIPPED}
