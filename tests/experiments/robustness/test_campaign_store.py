"""Chunk plan, campaign hash and crash-safe chunk storage (docs/theory/robustness-campaign.md)."""

from __future__ import annotations

import errno
import hashlib
import json
import os

import numpy as np
import pytest

from uavtrack.errors import InvalidValueError, UavtrackError
from uavtrack.experiments.robustness import (
    CampaignStore,
    ChunkSpec,
    DeterminismError,
    campaign_hash,
    config_diff,
    effective_chunk_size,
    plan_chunks,
)
from uavtrack.experiments.robustness.selftest import fake_chunk, selftest_config

HASH = "ab" * 32


def _arrays(spec: ChunkSpec, config: dict | None = None) -> tuple[dict, dict]:
    produced = fake_chunk(spec, config or selftest_config())
    meta = produced.pop("meta")
    return produced, meta


def test_chunk_id_and_plan():
    assert ChunkSpec(HASH, 7, 35.0, 2048, 4096).chunk_id == "L07_C002048-004096"
    plan = plan_chunks([0, 5, 35], 10, 4)
    assert [(s.level_index, s.start, s.stop) for s in plan] == [
        (i, a, b) for i in range(3) for a, b in [(0, 4), (4, 8), (8, 10)]
    ]
    assert all(s.attempt == 1 and s.campaign_hash == "" for s in plan)
    assert plan[-1].level_pct == 35.0 and plan[-1].n_corners == 2
    assert len(plan_chunks([0.0] * 1 + [float(5 * k) for k in range(1, 19)], 4096, 2048)) == 38  # LQ
    with pytest.raises(InvalidValueError, match="empty"):
        plan_chunks([], 10, 4)
    with pytest.raises(InvalidValueError, match=r"levels\[2\]"):
        plan_chunks([0, 10, 5], 10, 4)
    with pytest.raises(InvalidValueError, match=r"levels\[1\]"):
        plan_chunks([0, 0], 10, 4)
    with pytest.raises(InvalidValueError, match=r"levels\[0\]"):
        plan_chunks([-5, 0], 10, 4)
    with pytest.raises(InvalidValueError, match="chunk_size"):
        plan_chunks([0], 10, 0)


def test_effective_chunk_size():
    assert effective_chunk_size(2048) == 2048
    assert effective_chunk_size(2048, bytes_per_corner=35e3) == 2048
    assert effective_chunk_size(2048, bytes_per_corner=1e6) == 268  # 256 MiB // 1 MB
    assert effective_chunk_size(4, bytes_per_corner=1e12) == 1


def test_campaign_hash_is_canonical():
    a = {"seed": 1, "grid": {"levels": [0.0, 5.0], "n": 6}, "chunk": 2048}
    b = {"chunk": 2048, "grid": {"n": 6, "levels": (0.0, 5.0)}, "seed": 1}
    assert (
        campaign_hash(a)
        == campaign_hash(b)
        == hashlib.sha256(b'{"chunk":2048,"grid":{"levels":[0.0,5.0],"n":6},"seed":1}').hexdigest()
    )
    assert campaign_hash({**a, "grid": {"levels": np.array([0.0, 5.0]), "n": np.int64(6)}}) == campaign_hash(a)
    assert campaign_hash({**a, "seed": 2}) != campaign_hash(a)
    with pytest.raises(InvalidValueError):
        campaign_hash({"x": float("nan")})
    assert config_diff(a, {**b, "seed": 3, "grid": {"n": 7, "levels": [0.0, 5.0]}, "new": 1}) == [
        "grid.n",
        "new",
        "seed",
    ]


def test_chunk_files_are_byte_reproducible_without_pickles(tmp_path):
    spec = ChunkSpec(HASH, 1, 35.0, 8, 16)
    arrays, meta = _arrays(spec)
    one, two = CampaignStore(tmp_path / "one"), CampaignStore(tmp_path / "two")
    first = one.commit_chunk(spec, arrays, meta, wall_s=0.5)
    second = two.commit_chunk(spec.with_attempt(2), *_arrays(spec), wall_s=9.0)
    data = one.chunk_path(spec.chunk_id).read_bytes()
    assert data == two.chunk_path(spec.chunk_id).read_bytes()
    assert first.sha256 == second.sha256 == hashlib.sha256(data).hexdigest()
    assert first.counts == {"corners": 8, "positive": int(arrays["positive"].sum())}
    with np.load(one.chunk_path(spec.chunk_id), allow_pickle=False) as npz:
        loaded_meta = json.loads(str(npz["meta"]))
        np.testing.assert_array_equal(npz["value"], arrays["value"])
    assert loaded_meta["chunk_id"] == spec.chunk_id and loaded_meta["campaign_hash"] == HASH
    assert "attempt" not in loaded_meta and "wall_s" not in json.dumps(loaded_meta)
    assert [row["chunk_id"] for row in one.done_records()] == [spec.chunk_id]
    assert one.done_records()[0]["wall_s"] == 0.5
    with pytest.raises(TypeError, match="pickles"):
        one.commit_chunk(ChunkSpec(HASH, 0, 0.0, 0, 1), {"x": np.array([object()])}, {})


def test_reexecution_must_reproduce_the_committed_bytes(tmp_path):
    store = CampaignStore(tmp_path)
    spec = ChunkSpec(HASH, 0, 0.0, 0, 8)
    arrays, meta = _arrays(spec)
    store.commit_chunk(spec, arrays, meta)
    store.commit_chunk(spec.with_attempt(2), arrays, meta)  # same bytes: accepted, indexed once
    assert len(store.done_records()) == 1
    changed = {**arrays, "value": arrays["value"] + 1e-16 * np.abs(arrays["value"]).max()}
    with pytest.raises(DeterminismError, match=spec.chunk_id) as info:
        store.commit_chunk(spec.with_attempt(3), changed, meta)
    assert isinstance(info.value, UavtrackError)


def test_completed_chunks_trust_the_npz_and_repair_the_index(tmp_path):
    store = CampaignStore(tmp_path)
    specs = [ChunkSpec(HASH, 0, 0.0, a, a + 4) for a in (0, 4, 8, 12)]
    records = [store.commit_chunk(s, *_arrays(s)) for s in specs]
    store.chunk_path(specs[1].chunk_id).write_bytes(b"PK\x03\x04 truncated")  # unreadable file
    other = ChunkSpec("cd" * 32, 0, 0.0, 8, 12)
    CampaignStore(tmp_path / "other").commit_chunk(other, *_arrays(other))  # same id, other campaign
    os.replace(tmp_path / "other" / "chunks" / f"{other.chunk_id}.npz", store.chunk_path(specs[2].chunk_id))
    with open(store.done_path, "a") as handle:  # duplicate and torn lines
        handle.write(records[0].to_json() + "\n" + '{"chunk_id": "L00_C0000')
    found = store.completed_chunks(HASH)
    assert found == {specs[0].chunk_id: records[0].sha256, specs[3].chunk_id: records[3].sha256}
    store.done_path.unlink()
    store.repair_index(found)
    assert [row["chunk_id"] for row in store.done_records()] == [specs[0].chunk_id, specs[3].chunk_id]
    assert store.done_records()[0]["counts"]["corners"] == 4


def test_remove_stray_tmp(tmp_path):
    store = CampaignStore(tmp_path)
    store.chunks_dir.mkdir(parents=True)
    strays = [store.chunks_dir / "L00_C000000-000004.npz.tmp-4242", tmp_path / "done.jsonl.tmp-17"]
    for path in strays:
        path.write_bytes(b"partial")
    keep = store.chunks_dir / "L00_C000000-000004.npz"
    keep.write_bytes(b"x")
    assert store.remove_stray_tmp() == sorted(strays[1:]) + strays[:1]
    assert not any(p.exists() for p in strays) and keep.exists()


def test_write_error_leaves_no_trace(tmp_path, monkeypatch):
    store = CampaignStore(tmp_path)
    spec = ChunkSpec(HASH, 0, 0.0, 0, 4)
    arrays, meta = _arrays(spec)

    def disk_full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(OSError, match="No space"):
        store.commit_chunk(spec, arrays, meta)
    monkeypatch.undo()
    assert list(store.chunks_dir.iterdir()) == [] and not store.done_path.exists()


def test_manifest_written_once(tmp_path):
    store = CampaignStore(tmp_path)
    config = selftest_config()
    plan = [s.with_hash(campaign_hash(config)) for s in plan_chunks([0, 35], 16, 8)]
    store.write_manifest(config, campaign_hash(config), plan)
    manifest = store.load_manifest()
    assert manifest["campaign_hash"] == campaign_hash(config) and manifest["config"] == config
    assert [s.chunk_id for s in store.plan()] == [s.chunk_id for s in plan]
    with pytest.raises(FileExistsError):
        store.write_manifest(config, campaign_hash(config), plan)
    assert not list(tmp_path.glob("*.tmp-*"))
