"""Crash-safe result storage of a robustness campaign (spec robustness.md §4.6).

Layout of a campaign folder::

    <out>/manifest.json                 config, campaign hash, chunk plan; written once, atomically
    <out>/chunks/L07_C002048-004096.npz per-chunk arrays and ``meta`` (JSON string); no pickles
    <out>/done.jsonl                    one line per committed chunk: id, sha256, counts, wall time
    <out>/failed.jsonl                  chunks that failed in the latest run (§4.4)

A chunk file is written to ``*.npz.tmp-<pid>``, fsynced, renamed onto its final name with
``os.replace`` and the directory fsynced; only then is its ``done.jsonl`` line appended (flush +
fsync). The npz files are the truth: :meth:`CampaignStore.completed_chunks` accepts every file that
loads and carries the right id and hash, and :meth:`CampaignStore.repair_index` rebuilds
``done.jsonl`` from them. Chunk files have no timestamps, so equal content gives equal bytes.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import UavtrackError
from .plan import ChunkSpec, canonical_json

__all__ = [
    "MANIFEST_FORMAT",
    "CampaignError",
    "CampaignExistsError",
    "CampaignStore",
    "ChunkRecord",
    "ConfigMismatchError",
    "DeterminismError",
    "config_diff",
]

MANIFEST_FORMAT = "uavtrack.robustness.campaign/1"
CHUNK_FORMAT = "uavtrack.robustness.chunk/1"
META_KEY = "meta"


class CampaignError(UavtrackError, RuntimeError):
    """A campaign folder cannot be used as asked."""


class CampaignExistsError(CampaignError, FileExistsError):
    """The output folder already holds a campaign and neither resume nor force-new was asked."""


class ConfigMismatchError(CampaignError, ValueError):
    """Resume was asked but the stored campaign differs (§4.6, §6).

    Attributes
    ----------
    changed_keys : list of str
        Dotted paths of the config entries that differ (``"plan"`` when only the chunk plan does).
    """

    def __init__(self, message: str, changed_keys: Sequence[str]) -> None:
        super().__init__(message)
        self.changed_keys = list(changed_keys)


class DeterminismError(CampaignError):
    """A re-executed chunk gave bytes other than the committed file: a determinism bug (§4.6)."""


@dataclass(frozen=True)
class ChunkRecord:
    """One line of ``done.jsonl``: a committed chunk.

    Attributes
    ----------
    chunk_id : str
    sha256 : str
        SHA-256 of the chunk file's bytes.
    counts : dict of str to int
        ``corners`` and any integer counts the chunk function reported in ``meta["counts"]``.
    wall_s : float or None
        Wall time of the chunk computation; ``None`` for a line rebuilt from the file alone.
    attempt : int or None
        Attempt that produced the file.
    """

    chunk_id: str
    sha256: str
    counts: dict[str, int]
    wall_s: float | None = None
    attempt: int | None = None

    def to_json(self) -> str:
        return canonical_json(
            {
                "chunk_id": self.chunk_id,
                "sha256": self.sha256,
                "counts": self.counts,
                "wall_s": self.wall_s,
                "attempt": self.attempt,
            }
        )


def config_diff(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted paths where two JSON-like configs differ (both normalised through canonical JSON)."""
    old = json.loads(canonical_json(old)) if prefix == "" else old
    new = json.loads(canonical_json(new)) if prefix == "" else new
    if isinstance(old, dict) and isinstance(new, dict):
        changed: list[str] = []
        for key in sorted(set(old) | set(new)):
            path = f"{prefix}.{key}" if prefix else str(key)
            if key not in old or key not in new:
                changed.append(path)
            else:
                changed.extend(config_diff(old[key], new[key], path))
        return changed
    return [] if old == new else [prefix or "<config>"]


def _fsync_dir(path: Path) -> None:
    """fsync a directory so that a rename inside it is durable (no-op where unsupported)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: tmp file, fsync, ``os.replace``, fsync the directory."""
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)


def _append_line(path: Path, line: str) -> None:
    """Append one line with flush + fsync."""
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(line + "\n")
        handle.flush()
        os.fsync(handle.fileno())


def _read_jsonl(path: Path) -> list[dict[str, Any]]:
    """Lines of a JSON-lines file; a torn or unreadable line (killed mid-append) is skipped."""
    if not path.exists():
        return []
    rows = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue
        if isinstance(row, dict):
            rows.append(row)
    return rows


def encode_chunk(spec: ChunkSpec, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> bytes:
    """The npz bytes of a chunk: arrays in sorted name order, then ``meta`` as a JSON string (§4.6).

    ``meta`` is extended with the chunk identity (id, campaign hash, level, corner range), never with
    the attempt or any time, so the bytes are a pure function of the content.
    """
    if META_KEY in arrays:
        raise ValueError(f"chunk arrays may not be named {META_KEY!r}: the name is reserved for the metadata")
    clean: dict[str, np.ndarray] = {}
    for name in sorted(arrays):
        array = np.asarray(arrays[name])
        if array.dtype.hasobject:
            raise TypeError(f"chunk array {name!r} has dtype object; chunk files hold no pickles")
        clean[name] = np.ascontiguousarray(array)
    full_meta = {**dict(meta), **spec.identity(), "format": CHUNK_FORMAT, "arrays": sorted(clean)}
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **clean, **{META_KEY: np.array(canonical_json(full_meta))})
    return buffer.getvalue()


def decode_chunk(data: bytes) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and meta of chunk-file bytes; raises ``ValueError`` or ``OSError`` when unreadable."""
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        meta = json.loads(str(npz[META_KEY][()]))
        arrays = {name: npz[name] for name in npz.files if name != META_KEY}
    if not isinstance(meta, dict):
        raise ValueError("chunk meta is not a JSON object")
    return arrays, meta


class CampaignStore:
    """Files of one campaign folder (§4.6). Only the driver process writes them.

    Parameters
    ----------
    out : path
        The campaign folder; created on the first write.
    """

    def __init__(self, out: str | os.PathLike[str]) -> None:
        self.out = Path(out)
        self.chunks_dir = self.out / "chunks"
        self.manifest_path = self.out / "manifest.json"
        self.done_path = self.out / "done.jsonl"
        self.failed_path = self.out / "failed.jsonl"

    # -- manifest ---------------------------------------------------------------------------------

    def has_manifest(self) -> bool:
        """Whether the folder already holds a manifest."""
        return self.manifest_path.exists()

    def write_manifest(self, config: Mapping[str, Any], campaign_hash: str, plan: Sequence[ChunkSpec]) -> None:
        """Write ``manifest.json`` once, atomically (§4.6).

        Raises
        ------
        CampaignExistsError
            When a manifest already exists: it is never overwritten.
        """
        if self.manifest_path.exists():
            raise CampaignExistsError(f"{self.manifest_path} already exists; a manifest is written once")
        self.out.mkdir(parents=True, exist_ok=True)
        self.chunks_dir.mkdir(exist_ok=True)
        manifest = {
            "format": MANIFEST_FORMAT,
            "campaign_hash": campaign_hash,
            "config": dict(config),
            "plan": [{k: v for k, v in spec.identity().items() if k != "campaign_hash"} for spec in plan],
        }
        _atomic_write(self.manifest_path, (canonical_json(manifest) + "\n").encode("utf-8"))

    def load_manifest(self) -> dict[str, Any]:
        """The manifest as a dict (keys ``format``, ``campaign_hash``, ``config``, ``plan``).

        Raises
        ------
        FileNotFoundError
            When there is no manifest.
        CampaignError
            When it is unreadable or of another format.
        """
        try:
            manifest = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except ValueError as exc:
            raise CampaignError(f"{self.manifest_path} is not valid JSON: {exc}") from exc
        if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
            raise CampaignError(f"{self.manifest_path} is not a {MANIFEST_FORMAT} manifest")
        return manifest

    def plan(self) -> list[ChunkSpec]:
        """The chunk plan stored in the manifest, in chunk order."""
        manifest = self.load_manifest()
        return [
            ChunkSpec(manifest["campaign_hash"], e["level_index"], float(e["level_pct"]), e["start"], e["stop"])
            for e in manifest["plan"]
        ]

    # -- chunks -----------------------------------------------------------------------------------

    def chunk_path(self, chunk_id: str) -> Path:
        """Final path of a chunk file."""
        return self.chunks_dir / f"{chunk_id}.npz"

    def _valid_existing(self, path: Path, chunk_id: str, campaign_hash: str) -> str | None:
        """sha256 of an existing chunk file that loads and carries this id and hash, else ``None``."""
        try:
            data = path.read_bytes()
            _, meta = decode_chunk(data)
        except Exception:
            return None
        if meta.get("chunk_id") != chunk_id or meta.get("campaign_hash") != campaign_hash:
            return None
        return hashlib.sha256(data).hexdigest()

    def commit_chunk(
        self,
        spec: ChunkSpec,
        arrays: Mapping[str, np.ndarray],
        meta: Mapping[str, Any] | None = None,
        *,
        wall_s: float | None = None,
    ) -> ChunkRecord:
        """Write a chunk file crash-safely, then append its ``done.jsonl`` line (§4.6).

        Parameters
        ----------
        spec : ChunkSpec
            The chunk; its id names the file, its identity goes into ``meta``.
        arrays : mapping of str to ndarray
            Per-corner and per-chunk arrays (no object dtype).
        meta : mapping, optional
            Extra JSON metadata stored in the file; ``meta["counts"]`` (str to int) is copied to the
            index line. It must not hold timings.
        wall_s : float, optional
            Wall time, recorded in ``done.jsonl`` only.

        Returns
        -------
        ChunkRecord
            The index line written.

        Raises
        ------
        DeterminismError
            When a valid file of this chunk already exists with other bytes.
        OSError
            On a write error (disk full...): the tmp file is removed and the chunk is not marked done.
        """
        meta = dict(meta or {})
        data = encode_chunk(spec, arrays, meta)
        digest = hashlib.sha256(data).hexdigest()
        path = self.chunk_path(spec.chunk_id)
        existing = self._valid_existing(path, spec.chunk_id, spec.campaign_hash) if path.exists() else None
        if existing is not None and existing != digest:
            raise DeterminismError(
                f"chunk {spec.chunk_id} re-executed (attempt {spec.attempt}) with sha256 {digest[:16]}…, but the "
                f"committed file has {existing[:16]}…: results are not a pure function of config and corner id"
            )
        counts = {"corners": spec.n_corners}
        for key, value in dict(meta.get("counts", {})).items():
            if isinstance(value, int | np.integer) and not isinstance(value, bool):
                counts[str(key)] = int(value)
        record = ChunkRecord(spec.chunk_id, digest, counts, None if wall_s is None else float(wall_s), spec.attempt)
        if existing is None:
            self.chunks_dir.mkdir(parents=True, exist_ok=True)
            _atomic_write(path, data)
        if spec.chunk_id not in self._indexed_ids():
            _append_line(self.done_path, record.to_json())
        return record

    def _indexed_ids(self) -> set[str]:
        return {str(row.get("chunk_id")) for row in _read_jsonl(self.done_path)}

    def completed_chunks(self, campaign_hash: str) -> dict[str, str]:
        """Chunk id → sha256 of every chunk file that loads and carries its id and this hash (§4.6).

        Files that fail these checks are ignored (and will be recomputed and replaced).
        """
        found: dict[str, str] = {}
        if not self.chunks_dir.is_dir():
            return found
        for path in sorted(self.chunks_dir.glob("*.npz")):
            chunk_id = path.name.removesuffix(".npz")
            digest = self._valid_existing(path, chunk_id, campaign_hash)
            if digest is not None:
                found[chunk_id] = digest
        return found

    def repair_index(self, completed: Mapping[str, str]) -> None:
        """Rewrite ``done.jsonl`` to list exactly the ``completed`` chunks, once each (§4.6).

        Lines whose id and sha256 match a completed chunk keep their counts and wall time; missing
        lines are rebuilt from the file with ``wall_s = None``; stale, torn and duplicate lines go.
        """
        old: dict[str, dict[str, Any]] = {}
        for row in _read_jsonl(self.done_path):
            chunk_id = str(row.get("chunk_id"))
            if chunk_id in completed and row.get("sha256") == completed[chunk_id] and chunk_id not in old:
                old[chunk_id] = row
        lines = []
        for chunk_id, digest in completed.items():
            kept = old.get(chunk_id)
            if kept is not None:
                lines.append(canonical_json(kept))
            else:
                _, meta = decode_chunk(self.chunk_path(chunk_id).read_bytes())
                counts = {"corners": int(meta.get("stop", 0)) - int(meta.get("start", 0))}
                counts.update({k: int(v) for k, v in dict(meta.get("counts", {})).items() if isinstance(v, int)})
                row = {"chunk_id": chunk_id, "sha256": digest, "counts": counts, "wall_s": None, "attempt": None}
                lines.append(canonical_json(row))
        if lines or self.done_path.exists():
            self.out.mkdir(parents=True, exist_ok=True)
            _atomic_write(self.done_path, "".join(line + "\n" for line in lines).encode("utf-8"))

    def done_records(self) -> list[dict[str, Any]]:
        """The parsed lines of ``done.jsonl`` (torn lines skipped)."""
        return _read_jsonl(self.done_path)

    def remove_stray_tmp(self) -> list[Path]:
        """Delete leftover ``*.tmp-*`` files of killed writers; return the paths removed (§4.6)."""
        removed = []
        for folder in (self.out, self.chunks_dir):
            if not folder.is_dir():
                continue
            for path in sorted(folder.glob("*.tmp-*")):
                if path.is_file():
                    path.unlink()
                    removed.append(path)
        return removed

    # -- failures ---------------------------------------------------------------------------------

    def reset_failed(self) -> None:
        """Forget the failures of an earlier run (they are retried)."""
        with contextlib.suppress(FileNotFoundError):
            self.failed_path.unlink()

    def record_failure(self, spec: ChunkSpec, error: str) -> None:
        """Append a chunk that exhausted its attempts (or raised) to ``failed.jsonl`` (§4.4)."""
        self.out.mkdir(parents=True, exist_ok=True)
        _append_line(
            self.failed_path, canonical_json({"chunk_id": spec.chunk_id, "attempts": spec.attempt, "error": error})
        )

    def failed_records(self) -> list[dict[str, Any]]:
        """The parsed lines of ``failed.jsonl``."""
        return _read_jsonl(self.failed_path)

    # -- reading results --------------------------------------------------------------------------

    def load_chunk(self, chunk_id: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Arrays and meta of one chunk file."""
        return decode_chunk(self.chunk_path(chunk_id).read_bytes())

    def load_chunks(self, chunk_ids: Iterable[str] | None = None) -> dict[str, dict[str, np.ndarray]]:
        """Per-chunk arrays in chunk order (the manifest's plan order unless ``chunk_ids`` is given).

        Raises
        ------
        CampaignError
            When a planned chunk has no file (the campaign is incomplete).
        """
        ids = [spec.chunk_id for spec in self.plan()] if chunk_ids is None else list(chunk_ids)
        missing = [chunk_id for chunk_id in ids if not self.chunk_path(chunk_id).exists()]
        if missing:
            raise CampaignError(
                f"{len(missing)} of {len(ids)} chunks have no file in {self.chunks_dir} (first: {missing[0]}); "
                "resume the campaign to complete it"
            )
        return {chunk_id: self.load_chunk(chunk_id)[0] for chunk_id in ids}

    def assemble(self, key: str, chunk_ids: Iterable[str] | None = None) -> np.ndarray:
        """Per-corner array ``key`` of every chunk concatenated along axis 0 in chunk order (§4.5)."""
        return np.concatenate([arrays[key] for arrays in self.load_chunks(chunk_ids).values()], axis=0)
