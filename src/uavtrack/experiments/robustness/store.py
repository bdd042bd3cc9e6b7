"""Crash-safe result storage of a robustness campaign (docs/theory/robustness-campaign.md, storage and resume).

Layout of a campaign folder::

    <out>/manifest.json                 config, campaign hash, chunk plan; written once, atomically
    <out>/chunks/L07_C002048-004096.npz per-chunk arrays and ``meta`` (JSON string); no pickles
    <out>/done.jsonl                    one line per committed chunk: id, sha256, counts, wall time
    <out>/failed.jsonl                  chunks that failed in the latest run

A chunk file is written to ``*.npz.tmp-<pid>``, fsynced, renamed onto its final name with
``os.replace`` and the directory fsynced; only then is its ``done.jsonl`` line appended (flush +
fsync). Chunk files have no timestamps, so equal content gives equal bytes.

Every read checks every chunk (:meth:`CampaignStore.check_chunks`): the file must load, carry its
own chunk id and the manifest's campaign hash (so swapped or renamed files are caught), and have the
sha256 that its ``done.jsonl`` line recorded (so a rewritten or bit-flipped file is caught). A file
that fails is *damaged*: ``report`` and ``export`` refuse it (:class:`~uavtrack.errors.DamagedFileError`,
naming the file and suggesting ``--resume``), and a resumed run moves it aside to
``chunks/<id>.npz.damaged-<k>`` and recomputes it.

Crash window: a run killed after a chunk's rename but before its ``done.jsonl`` line leaves a chunk
file with no line (*unindexed*). A resumed run **adopts** it after verifying it (it loads, carries
its id and the campaign hash, and its ``corner`` array is the chunk's corner range) and writes the
missing line; ``report`` and ``export`` refuse the campaign as incomplete until then, since there is
no recorded checksum to verify the file against.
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

from ...errors import DamagedFileError, UavtrackError
from .plan import ChunkSpec, canonical_json
from .plan import campaign_hash as hash_of_config

__all__ = [
    "MANIFEST_FORMAT",
    "CampaignError",
    "CampaignExistsError",
    "CampaignStore",
    "ChunkCheck",
    "ChunkRecord",
    "ConfigMismatchError",
    "DeterminismError",
    "NoCampaignError",
    "config_diff",
]

MANIFEST_FORMAT = "uavtrack.robustness.campaign/1"
CHUNK_FORMAT = "uavtrack.robustness.chunk/1"
META_KEY = "meta"
DAMAGED_SUFFIX = ".damaged-"
"""A damaged chunk file is moved aside to ``<id>.npz.damaged-<k>`` by a resumed run."""
RESUME_HINT = "resume the campaign (its `uavtrack robustness run` command again with --resume)"
"""Default advice in the messages about damaged or missing chunks."""


class CampaignError(UavtrackError, RuntimeError):
    """A campaign folder cannot be used as asked."""


class NoCampaignError(CampaignError, FileNotFoundError):
    """The folder holds no campaign manifest (``manifest.json``)."""


class CampaignExistsError(CampaignError, FileExistsError):
    """The output folder already holds a campaign and neither resume nor force-new was asked."""


class ConfigMismatchError(CampaignError, ValueError):
    """Resume was asked but the stored campaign differs.

    Attributes
    ----------
    changed_keys : list of str
        Dotted paths of the config entries that differ (``"plan"`` when only the chunk plan does).
    """

    def __init__(self, message: str, changed_keys: Sequence[str]) -> None:
        super().__init__(message)
        self.changed_keys = list(changed_keys)


class DeterminismError(CampaignError):
    """A re-executed chunk gave bytes other than the committed file: a determinism bug."""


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


def _identity_problem(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], chunk_id: str,
                      campaign_hash: str) -> str | None:
    """Why a decoded chunk is not chunk ``chunk_id`` of campaign ``campaign_hash``, or ``None``."""
    found_id, found_hash = meta.get("chunk_id"), meta.get("campaign_hash")
    if found_hash != campaign_hash:
        shown = found_hash[:12] if isinstance(found_hash, str) else repr(found_hash)
        return f"it belongs to another campaign (hash {shown}…, not {campaign_hash[:12]}…)"
    if found_id != chunk_id:
        return f"it holds chunk {found_id} of this campaign, not {chunk_id} (a swapped or renamed file)"
    start, stop = meta.get("start"), meta.get("stop")
    if "corner" in arrays and isinstance(start, int) and isinstance(stop, int):
        corner = np.asarray(arrays["corner"])
        if corner.shape != (stop - start,) or not np.array_equal(corner, np.arange(start, stop)):
            return f"its corner ids are not {start}..{stop - 1}"
    return None


def encode_chunk(spec: ChunkSpec, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> bytes:
    """The npz bytes of a chunk: arrays in sorted name order, then ``meta`` as a JSON string.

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
    """Arrays and meta of chunk-file bytes.

    Raises
    ------
    ValueError
        When the bytes are not a readable chunk (empty, truncated, not a zip, a bad CRC, no ``meta``);
        the message says what failed, the original exception is chained.
    """
    if not data:
        raise ValueError("empty file (0 bytes)")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            meta = json.loads(str(npz[META_KEY][()]))
            arrays = {name: npz[name] for name in npz.files if name != META_KEY}
    except Exception as exc:  # zipfile, zlib, numpy and json all raise their own types on damage
        raise ValueError(f"unreadable ({type(exc).__name__}: {' '.join(str(exc).split())})") from exc
    if not isinstance(meta, dict):
        raise ValueError("unreadable (its meta is not a JSON object)")
    return arrays, meta


@dataclass(frozen=True)
class ChunkCheck:
    """What :meth:`CampaignStore.check_chunks` found for the planned chunks, each dict in plan order.

    Attributes
    ----------
    verified : dict of str to str
        Chunk id to sha256 of the files that load, carry their id and the campaign hash, and match
        the sha256 of their ``done.jsonl`` line.
    unindexed : dict of str to str
        The same for files that pass every check but have no ``done.jsonl`` line (a run killed
        between the chunk's rename and its line); a resumed run adopts them.
    damaged : dict of str to str
        Chunk id to the reason its file is refused.
    missing : tuple of str
        Chunks without a file.
    """

    verified: dict[str, str]
    unindexed: dict[str, str]
    damaged: dict[str, str]
    missing: tuple[str, ...]

    @property
    def usable(self) -> dict[str, str]:
        """Verified and unindexed chunks (what a resumed run keeps), in plan order."""
        return {**self.verified, **self.unindexed}


class CampaignStore:
    """Files of one campaign folder. Only the driver process writes them.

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
        self.resume_hint = RESUME_HINT
        """What the messages about damaged or missing chunks advise (the job layer puts the exact command)."""

    # -- manifest ---------------------------------------------------------------------------------

    def has_manifest(self) -> bool:
        """Whether the folder already holds a manifest."""
        return self.manifest_path.exists()

    def write_manifest(self, config: Mapping[str, Any], campaign_hash: str, plan: Sequence[ChunkSpec]) -> None:
        """Write ``manifest.json`` once, atomically.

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

        The stored hash must be the hash of the stored config, so a damaged manifest is caught too.

        Raises
        ------
        NoCampaignError
            When there is no manifest (a ``FileNotFoundError`` too).
        CampaignError
            When the file is a manifest of another format.
        DamagedFileError
            When it is unreadable, not JSON, incomplete, or its config does not match its hash.
        """
        path = self.manifest_path
        try:
            text = path.read_bytes().decode("utf-8")
        except FileNotFoundError as exc:
            raise NoCampaignError(f"{self.out} holds no robustness campaign (no {path.name})") from exc
        except OSError as exc:
            raise CampaignError(f"{path}: cannot read the campaign manifest ({exc.strerror or exc})") from exc
        except UnicodeDecodeError as exc:
            raise DamagedFileError(f"{path} is damaged (not UTF-8 text); start afresh with --force-new") from exc
        try:
            manifest = json.loads(text)
        except ValueError as exc:
            raise DamagedFileError(f"{path} is damaged (not valid JSON: {exc}); start afresh with --force-new") from exc
        if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
            raise CampaignError(f"{path} is not a {MANIFEST_FORMAT} manifest")
        config, digest, plan = manifest.get("config"), manifest.get("campaign_hash"), manifest.get("plan")
        if not isinstance(config, dict) or not isinstance(digest, str) or not isinstance(plan, list):
            raise DamagedFileError(f"{path} is damaged (config, campaign_hash or plan missing); start afresh "
                                   "with --force-new")
        try:
            recomputed = hash_of_config(config)
        except UavtrackError as exc:
            raise DamagedFileError(f"{path} is damaged ({exc}); start afresh with --force-new") from exc
        if recomputed != digest:
            raise DamagedFileError(f"{path} is damaged (its config hashes to {recomputed[:12]}…, not to the stored "
                                   f"campaign hash {digest[:12]}…); start afresh with --force-new")
        return manifest

    def plan(self) -> list[ChunkSpec]:
        """The chunk plan stored in the manifest, in chunk order."""
        manifest = self.load_manifest()
        try:
            return [
                ChunkSpec(manifest["campaign_hash"], int(e["level_index"]), float(e["level_pct"]), int(e["start"]),
                          int(e["stop"]))
                for e in manifest["plan"]
            ]
        except (KeyError, TypeError, ValueError) as exc:
            raise DamagedFileError(f"{self.manifest_path} is damaged (a chunk plan entry is incomplete: "
                                   f"{type(exc).__name__}: {exc}); start afresh with --force-new") from exc

    # -- chunks -----------------------------------------------------------------------------------

    def chunk_path(self, chunk_id: str) -> Path:
        """Final path of a chunk file."""
        return self.chunks_dir / f"{chunk_id}.npz"

    def _valid_existing(self, path: Path, chunk_id: str, campaign_hash: str) -> str | None:
        """sha256 of an existing chunk file that loads and carries this id and hash, else ``None``."""
        try:
            data = path.read_bytes()
            arrays, meta = decode_chunk(data)
        except (OSError, ValueError):
            return None
        return None if _identity_problem(arrays, meta, chunk_id, campaign_hash) else hashlib.sha256(data).hexdigest()

    def _read_checked(
        self, chunk_id: str, campaign_hash: str, recorded: set[str] | None
    ) -> tuple[dict[str, np.ndarray], str]:
        """Arrays and sha256 of a chunk file that passes every check (``recorded``: its done.jsonl sha256s).

        Raises
        ------
        ValueError
            With the reason when the file is damaged (``OSError`` when it cannot be read at all).
        """
        data = self.chunk_path(chunk_id).read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        arrays, meta = decode_chunk(data)
        problem = _identity_problem(arrays, meta, chunk_id, campaign_hash)
        if problem:
            raise ValueError(problem)
        if recorded is not None and digest not in recorded:
            raise ValueError(f"its sha256 {digest[:12]}… is not the {sorted(recorded)[0][:12]}… that done.jsonl "
                             "recorded: the file changed after it was written")
        return arrays, digest

    def _recorded(self) -> dict[str, set[str]]:
        """Chunk id → the sha256 values its ``done.jsonl`` lines record."""
        recorded: dict[str, set[str]] = {}
        for row in _read_jsonl(self.done_path):
            if isinstance(row.get("sha256"), str):
                recorded.setdefault(str(row.get("chunk_id")), set()).add(row["sha256"])
        return recorded

    def check_chunks(self, campaign_hash: str, chunk_ids: Iterable[str]) -> ChunkCheck:
        """Check the files of ``chunk_ids`` against their id, the campaign hash and ``done.jsonl``.

        Parameters
        ----------
        campaign_hash : str
            Hash every chunk must carry (the manifest's).
        chunk_ids : iterable of str
            The planned chunks, in plan order.

        Returns
        -------
        ChunkCheck
            Verified, unindexed, damaged and missing chunks.
        """
        recorded = self._recorded()
        verified: dict[str, str] = {}
        unindexed: dict[str, str] = {}
        damaged: dict[str, str] = {}
        missing = []
        for chunk_id in chunk_ids:
            if not self.chunk_path(chunk_id).exists():
                missing.append(chunk_id)
                continue
            try:
                _, digest = self._read_checked(chunk_id, campaign_hash, recorded.get(chunk_id))
            except (OSError, ValueError) as exc:
                damaged[chunk_id] = str(exc)
                continue
            (verified if chunk_id in recorded else unindexed)[chunk_id] = digest
        return ChunkCheck(verified, unindexed, damaged, tuple(missing))

    def damaged_error(self, chunk_id: str, reason: str) -> DamagedFileError:
        """The one-line error naming a damaged chunk file and what to do about it."""
        return DamagedFileError(f"chunk file {self.chunk_path(chunk_id)} is damaged: {reason}; {self.resume_hint} "
                                "to move it aside and recompute it")

    def set_aside(self, chunk_id: str) -> Path:
        """Move a damaged chunk file to ``<id>.npz.damaged-<k>`` (first free ``k``) and return the new path."""
        path = self.chunk_path(chunk_id)
        k = 1
        while (target := path.with_name(f"{path.name}{DAMAGED_SUFFIX}{k}")).exists():
            k += 1
        os.replace(path, target)
        _fsync_dir(self.chunks_dir)
        return target

    def commit_chunk(
        self,
        spec: ChunkSpec,
        arrays: Mapping[str, np.ndarray],
        meta: Mapping[str, Any] | None = None,
        *,
        wall_s: float | None = None,
    ) -> ChunkRecord:
        """Write a chunk file crash-safely, then append its ``done.jsonl`` line.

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
        """Chunk id → sha256 of every chunk file in the folder that a resumed run keeps.

        A file is kept when it loads, carries its id and this hash, and either matches the sha256 of
        its ``done.jsonl`` line or has no line (the crash window; see the module docstring). Damaged
        files are left out: see :meth:`check_chunks` for the reasons.
        """
        if not self.chunks_dir.is_dir():
            return {}
        ids = [path.name.removesuffix(".npz") for path in sorted(self.chunks_dir.glob("*.npz"))]
        return self.check_chunks(campaign_hash, ids).usable

    def repair_index(self, completed: Mapping[str, str]) -> None:
        """Rewrite ``done.jsonl`` to list exactly the ``completed`` chunks, once each.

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
        """Delete leftover ``*.tmp-*`` files of killed writers; return the paths removed."""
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
        """Append a chunk that exhausted its attempts (or raised) to ``failed.jsonl``."""
        self.out.mkdir(parents=True, exist_ok=True)
        _append_line(
            self.failed_path, canonical_json({"chunk_id": spec.chunk_id, "attempts": spec.attempt, "error": error})
        )

    def failed_records(self) -> list[dict[str, Any]]:
        """The parsed lines of ``failed.jsonl``."""
        return _read_jsonl(self.failed_path)

    # -- reading results --------------------------------------------------------------------------

    def load_chunk(self, chunk_id: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Arrays and meta of one chunk file, unchecked (use :meth:`load_chunks` for results)."""
        return decode_chunk(self.chunk_path(chunk_id).read_bytes())

    def load_chunks(self, chunk_ids: Iterable[str] | None = None) -> dict[str, dict[str, np.ndarray]]:
        """Per-chunk arrays in chunk order (the manifest's plan order unless ``chunk_ids`` is given).

        Every chunk is checked first: its file must load, carry its own id and the manifest's campaign
        hash, and have the sha256 its ``done.jsonl`` line recorded.

        Raises
        ------
        CampaignError
            When a chunk has no file or no ``done.jsonl`` line (the campaign is incomplete).
        DamagedFileError
            When a chunk file fails a check; the message names the file and suggests ``--resume``.
        """
        digest = self.load_manifest()["campaign_hash"]
        ids = [spec.chunk_id for spec in self.plan()] if chunk_ids is None else list(chunk_ids)
        missing = [chunk_id for chunk_id in ids if not self.chunk_path(chunk_id).exists()]
        if missing:
            raise CampaignError(
                f"{len(missing)} of {len(ids)} chunks have no file in {self.chunks_dir} (first: {missing[0]}); "
                f"{self.resume_hint} to complete it"
            )
        recorded = self._recorded()
        loaded = {}
        for chunk_id in ids:
            try:
                loaded[chunk_id], _ = self._read_checked(chunk_id, digest, recorded.get(chunk_id))
            except (OSError, ValueError) as exc:
                raise self.damaged_error(chunk_id, str(exc)) from exc
        unindexed = [chunk_id for chunk_id in ids if chunk_id not in recorded]
        if unindexed:
            raise CampaignError(
                f"{len(unindexed)} of {len(ids)} chunk files have no line in {self.done_path} (first: "
                f"{unindexed[0]}; the run stopped before indexing them); {self.resume_hint} to verify and index them"
            )
        return loaded

    def assemble(self, key: str, chunk_ids: Iterable[str] | None = None) -> np.ndarray:
        """Per-corner array ``key`` of every chunk concatenated along axis 0 in chunk order."""
        return np.concatenate([arrays[key] for arrays in self.load_chunks(chunk_ids).values()], axis=0)
