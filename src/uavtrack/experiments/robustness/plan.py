"""Chunk plan and campaign hash of a robustness campaign (docs/theory/robustness-campaign.md, chunking and determinism).

A campaign is a list of :class:`ChunkSpec`: contiguous ranges of corner ids within one uncertainty
level. Results are a pure function of (campaign config, corner id), so the plan only decides how the
work is cut, never what is computed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import PurePath
from typing import Any

import numpy as np

from ...errors import InvalidValueError

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_MEM_BUDGET",
    "ChunkSpec",
    "campaign_hash",
    "canonical_json",
    "effective_chunk_size",
    "plan_chunks",
]

DEFAULT_CHUNK_SIZE = 2048
"""Default corners per chunk: 38 chunks for LQ, 304 for MM, about 1–1.5 s of work each."""
DEFAULT_MEM_BUDGET = 256 * 2**20
"""Memory budget per worker in bytes."""


@dataclass(frozen=True)
class ChunkSpec:
    """One unit of work: corners ``start:stop`` of level ``level_index``.

    Attributes
    ----------
    campaign_hash : str
        SHA-256 of the campaign config (:func:`campaign_hash`); empty until the driver stamps it.
    level_index : int
        Index ``i`` of the uncertainty level in the level grid.
    level_pct : float
        The level itself, in percent.
    start, stop : int
        Corner ids ``c`` of the chunk, ``start <= c < stop``.
    attempt : int
        Execution attempt, 1 for the first; bumped by the driver after a worker death.
        It never enters a result, so a retried chunk reproduces its file byte for byte.
    """

    campaign_hash: str
    level_index: int
    level_pct: float
    start: int
    stop: int
    attempt: int = 1

    @property
    def chunk_id(self) -> str:
        """File-name id, e.g. ``"L07_C002048-004096"``; unique within a campaign."""
        return f"L{self.level_index:02d}_C{self.start:06d}-{self.stop:06d}"

    @property
    def n_corners(self) -> int:
        """Number of corners in the chunk."""
        return self.stop - self.start

    def corners(self) -> np.ndarray:
        """Corner ids of the chunk as an int64 array."""
        return np.arange(self.start, self.stop, dtype=np.int64)

    def with_attempt(self, attempt: int) -> ChunkSpec:
        """The same chunk with another attempt number."""
        return dataclasses.replace(self, attempt=attempt)

    def with_hash(self, campaign_hash: str) -> ChunkSpec:
        """The same chunk stamped with a campaign hash."""
        return dataclasses.replace(self, campaign_hash=campaign_hash)

    def identity(self) -> dict[str, Any]:
        """The fields that identify the chunk (everything except ``attempt``), JSON-ready."""
        return {
            "chunk_id": self.chunk_id,
            "campaign_hash": self.campaign_hash,
            "level_index": self.level_index,
            "level_pct": self.level_pct,
            "start": self.start,
            "stop": self.stop,
        }


def effective_chunk_size(
    requested: int, bytes_per_corner: float | None = None, mem_budget: int = DEFAULT_MEM_BUDGET
) -> int:
    """``min(requested, mem_budget // bytes_per_corner)``, at least 1.

    Parameters
    ----------
    requested : int
        Requested corners per chunk (``--chunk``).
    bytes_per_corner : float, optional
        Peak bytes per corner, ``B_corner`` (docs/theory/robustness-campaign.md, chunking and memory);
        ``None`` applies no memory cap.
    mem_budget : int
        Memory budget per worker in bytes.
    """
    if isinstance(requested, bool) or not isinstance(requested, int | np.integer) or requested < 1:
        raise InvalidValueError(f"chunk_size must be a positive integer; got {requested!r}")
    if bytes_per_corner is None:
        return int(requested)
    if not (bytes_per_corner > 0 and math.isfinite(bytes_per_corner)):
        raise InvalidValueError(f"bytes_per_corner must be positive and finite; got {bytes_per_corner!r}")
    return max(1, min(int(requested), int(mem_budget // bytes_per_corner)))


def plan_chunks(
    levels: Sequence[float],
    corners_per_level: int,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    *,
    campaign_hash: str = "",
) -> list[ChunkSpec]:
    """Cut every level into chunks of at most ``chunk_size`` corners, in (level, corner) order.

    Parameters
    ----------
    levels : sequence of float
        Uncertainty levels in percent: sorted, distinct, non-negative.
    corners_per_level : int
        Corners per level (2^n in corners mode, the sample count in Monte Carlo mode).
    chunk_size : int
        Corners per chunk; the last chunk of a level may be shorter.
    campaign_hash : str, optional
        Hash to stamp on every chunk; the driver stamps chunks that carry none.

    Returns
    -------
    list of ChunkSpec
        The plan, ``attempt = 1`` throughout.

    Raises
    ------
    InvalidValueError
        For an empty, unsorted, duplicated or negative level grid (naming the entry), or a
        non-positive corner count or chunk size.
    """
    levels = list(levels)
    if not levels:
        raise InvalidValueError("levels must list at least one uncertainty level; got an empty grid")
    for k, level in enumerate(levels):
        if not isinstance(level, int | float | np.integer | np.floating) or not math.isfinite(level) or level < 0:
            raise InvalidValueError(f"levels[{k}] must be a finite level >= 0 %; got {level!r}")
        if k and level <= levels[k - 1]:
            raise InvalidValueError(
                f"levels must be sorted and distinct; levels[{k}] = {level!r} follows {levels[k - 1]!r}"
            )
    if isinstance(corners_per_level, bool) or not isinstance(corners_per_level, int | np.integer):
        raise InvalidValueError(f"corners_per_level must be a positive integer; got {corners_per_level!r}")
    if corners_per_level < 1:
        raise InvalidValueError(f"corners_per_level must be a positive integer; got {corners_per_level!r}")
    size = effective_chunk_size(chunk_size)
    return [
        ChunkSpec(campaign_hash, i, float(level), start, min(start + size, int(corners_per_level)))
        for i, level in enumerate(levels)
        for start in range(0, int(corners_per_level), size)
    ]


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, set | frozenset):
        return sorted(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    raise TypeError(f"campaign config entries must be JSON data; got {type(value).__name__}: {value!r}")


def canonical_json(obj: Any) -> str:
    """Canonical JSON text: sorted keys, no whitespace, UTF-8, no NaN or infinity.

    NumPy arrays and scalars, paths, sets and dataclasses are converted to JSON data first; tuples
    become lists. Floats use Python's shortest round-trip form, so the text is reproducible.
    """
    try:
        return json.dumps(
            obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False, default=_json_default
        )
    except ValueError as exc:
        raise InvalidValueError(f"campaign config must be finite JSON data: {exc}") from exc


def campaign_hash(config: dict[str, Any]) -> str:
    """SHA-256 (hex) of the canonical JSON of the campaign config.

    The config should hold everything a result depends on: engine version, model, gains, grid,
    seeds and chunk size.
    """
    if not isinstance(config, dict):
        raise InvalidValueError(f"config must be a dict; got {type(config).__name__}")
    return hashlib.sha256(canonical_json(config).encode("utf-8")).hexdigest()
