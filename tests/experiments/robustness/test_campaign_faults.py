"""Faults of `uavtrack robustness run | report | replay | export` (issue 13, faults 1 and 5-9, weak messages).

Each case asserts the documented exit code, a one-line message without a traceback, and that no file is
left that looks complete. The campaigns are small (two levels, 16 corners, 4 chunks of 8).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack._files import LOCK_NAME, FolderLock
from uavtrack.cli import app
from uavtrack.errors import DamagedFileError
from uavtrack.experiments.robustness import ChunkSpec, make_executor
from uavtrack.experiments.robustness.store import CampaignStore, encode_chunk

runner = CliRunner()
SMALL = ["--levels", "0,35", "--limit-corners", "16", "--chunk", "8", "--quiet"]
FIRST = "L00_C000000-000008"
OTHER = "L01_C000000-000008"
LIMITED = ("import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
           "resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit})); "
           "from uavtrack.cli import main; sys.argv = ['uavtrack', *sys.argv[1:]]; main()")
"""A CLI process whose files cannot grow past ``limit`` bytes (EFBIG, like a full disk; SIGXFSZ ignored)."""


def _cli(*arguments: str):
    return runner.invoke(app, list(arguments))


def _one_line_error(result, *needles: str) -> str:
    """The error line of a result that exited 2 with one line, no traceback, no bare 'Aborted.'."""
    text = result.output
    assert result.exit_code == 2, text
    assert "Traceback" not in text and "Aborted" not in text, text
    lines = text.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), text
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _limited(limit: int, *arguments: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", LIMITED.format(limit=limit), *arguments], capture_output=True,
                          text=True, timeout=300)


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((folder / "chunks").glob("*.npz"))}


def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if ".tmp" in p.name]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("faults") / "lq"
    result = _cli("robustness", "run", *SMALL, "--out", str(out))
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture
def copy(campaign: Path, tmp_path: Path) -> Path:
    """A private copy of the campaign to damage."""
    target = tmp_path / "lq"
    shutil.copytree(campaign, target)
    (target / LOCK_NAME).unlink(missing_ok=True)
    return target


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _flip_bit(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))


def _zero_bytes(path: Path) -> None:
    path.write_bytes(b"")


DAMAGE = {"truncated": _truncate, "bit flip": _flip_bit, "zero bytes": _zero_bytes}


# -- fault 5: unreachable Dask scheduler -------------------------------------------------------------------


def _closed_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])  # nothing listens once the socket is closed


def test_unreachable_scheduler_is_one_line_naming_the_address_and_the_timeout(tmp_path: Path) -> None:
    address = f"tcp://127.0.0.1:{_closed_port()}"
    out = tmp_path / "campaign"
    result = _cli("robustness", "run", *SMALL, "--scheduler", address, "--scheduler-timeout", "0.5", "--out", str(out))
    _one_line_error(result, address, "0.5 s", "--scheduler-timeout")
    assert not (out / "manifest.json").exists()  # connected to before the campaign was started


def test_unreachable_scheduler_from_the_environment_names_the_variable(monkeypatch: pytest.MonkeyPatch) -> None:
    from uavtrack.experiments.robustness import SchedulerUnreachableError

    address = f"tcp://127.0.0.1:{_closed_port()}"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)
    with pytest.raises(SchedulerUnreachableError, match="DASK_SCHEDULER_ADDRESS") as info:
        make_executor(2, timeout=0.5)
    assert address in str(info.value) and isinstance(info.value, ConnectionError)


@pytest.mark.parametrize("seconds", ["0", "-1", "nan"])
def test_scheduler_timeout_must_be_positive(tmp_path: Path, seconds: str) -> None:
    result = _cli("robustness", "run", *SMALL, "--scheduler-timeout", seconds, "--out", str(tmp_path / "x"))
    _one_line_error(result, "--scheduler-timeout", "> 0")
    assert not (tmp_path / "x").exists()


def test_malformed_scheduler_address_is_one_line(tmp_path: Path) -> None:
    result = _cli("robustness", "run", *SMALL, "--scheduler", "127.0.0.1", "--out", str(tmp_path / "x"))
    _one_line_error(result, "--scheduler '127.0.0.1'", "tcp://HOST:PORT")


# -- faults 6-8: damaged, swapped and rewritten chunks -------------------------------------------------------


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_report_export_and_replay_name_a_damaged_chunk_and_suggest_resume(copy: Path, damage: str) -> None:
    before = {name: (copy / name).read_bytes() for name in ("summary.json", "comparison.md")}
    DAMAGE[damage](copy / "chunks" / f"{FIRST}.npz")
    for arguments in (["report", str(copy)], ["export", str(copy)], ["replay", str(copy), "--corner", "0,3"]):
        result = _cli("robustness", *arguments)
        _one_line_error(result, f"{FIRST}.npz is damaged", "--resume", "--limit-corners 16")
    assert {name: (copy / name).read_bytes() for name in before} == before  # nothing rewritten
    assert not (copy / "corners.csv").exists() and not (copy / "replay").exists()


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_resume_moves_a_damaged_chunk_aside_and_recomputes_it(campaign: Path, copy: Path, damage: str) -> None:
    victim = copy / "chunks" / f"{FIRST}.npz"
    DAMAGE[damage](victim)
    damaged = victim.read_bytes()
    result = _cli("robustness", "run", *SMALL, "--resume", "--out", str(copy))
    assert result.exit_code == 0, result.output
    assert "1 damaged chunk file(s) moved aside" in result.output
    assert (copy / "chunks" / f"{FIRST}.npz.damaged-1").read_bytes() == damaged
    assert _digests(copy) == _digests(campaign)
    assert (copy / "summary.json").read_text() == (campaign / "summary.json").read_text()
    assert _cli("robustness", "report", str(copy), "--no-figures").exit_code == 0


def test_swapped_chunk_files_are_refused_not_summarised(campaign: Path, copy: Path) -> None:
    first, other = copy / "chunks" / f"{FIRST}.npz", copy / "chunks" / f"{OTHER}.npz"
    first_bytes, other_bytes = first.read_bytes(), other.read_bytes()
    first.write_bytes(other_bytes)
    other.write_bytes(first_bytes)
    _one_line_error(_cli("robustness", "report", str(copy), "--no-figures"), "is damaged", "swapped", "--resume")
    # the same with the done.jsonl lines swapped too, so that every recorded sha256 matches: the ids still differ
    done = copy / "done.jsonl"
    digest = {FIRST: hashlib.sha256(first_bytes).hexdigest(), OTHER: hashlib.sha256(other_bytes).hexdigest()}
    done.write_text(done.read_text().replace(digest[FIRST], "@").replace(digest[OTHER], digest[FIRST])
                    .replace("@", digest[OTHER]))
    line = _one_line_error(_cli("robustness", "export", str(copy)), "is damaged", f"holds chunk {OTHER}")
    assert f"{FIRST}.npz" in line
    resumed = _cli("robustness", "run", *SMALL, "--resume", "--out", str(copy))
    assert resumed.exit_code == 0, resumed.output
    assert _digests(copy) == _digests(campaign)
    assert (copy / "summary.json").read_text() == (campaign / "summary.json").read_text()


def test_chunk_of_another_campaign_is_refused(copy: Path) -> None:
    store = CampaignStore(copy)
    spec = next(s for s in store.plan() if s.chunk_id == FIRST)
    arrays, meta = store.load_chunk(FIRST)
    foreign = ChunkSpec("0" * 64, spec.level_index, spec.level_pct, spec.start, spec.stop)
    data = encode_chunk(foreign, arrays, {k: v for k, v in meta.items() if k not in foreign.identity()})
    (copy / "chunks" / f"{FIRST}.npz").write_bytes(data)
    _one_line_error(_cli("robustness", "report", str(copy), "--no-figures"), "is damaged", "another campaign")


def test_rewritten_chunk_fails_its_recorded_sha256(campaign: Path, copy: Path) -> None:
    """A chunk rewritten with other values (NaN rho), with its own id and hash, loads fine: only the sha256 of
    done.jsonl tells."""
    store = CampaignStore(copy)
    spec = next(s for s in store.plan() if s.chunk_id == FIRST)
    arrays, meta = store.load_chunk(FIRST)
    arrays = {**arrays, "rho": np.full_like(arrays["rho"], np.nan)}
    (copy / "chunks" / f"{FIRST}.npz").write_bytes(
        encode_chunk(spec, arrays, {k: v for k, v in meta.items() if k not in spec.identity()}))
    with pytest.raises(DamagedFileError, match="sha256"):
        store.load_chunks()
    _one_line_error(_cli("robustness", "report", str(copy)), f"{FIRST}.npz is damaged", "sha256", "--resume")
    _one_line_error(_cli("robustness", "export", str(copy)), f"{FIRST}.npz is damaged", "sha256")
    resumed = _cli("robustness", "run", *SMALL, "--resume", "--out", str(copy))
    assert resumed.exit_code == 0, resumed.output
    assert _digests(copy) == _digests(campaign)


def test_chunk_without_its_done_line_is_adopted_by_resume_after_checking(campaign: Path, copy: Path) -> None:
    """The crash window: the chunk was renamed into place, the run died before its done.jsonl line."""
    done = copy / "done.jsonl"
    lines = done.read_text().splitlines(keepends=True)
    done.write_text("".join(line for line in lines if OTHER not in line))
    line = _one_line_error(_cli("robustness", "report", str(copy), "--no-figures"), "done.jsonl", "--resume")
    assert OTHER in line
    resumed = _cli("robustness", "run", *SMALL, "--resume", "--out", str(copy))
    assert resumed.exit_code == 0, resumed.output
    assert "(4 resumed," in resumed.output  # adopted, not recomputed
    recorded = {row["chunk_id"]: row["sha256"] for row in map(json.loads, done.read_text().splitlines())}
    assert recorded == {name.removesuffix(".npz"): digest for name, digest in _digests(campaign).items()}
    assert _digests(copy) == _digests(campaign)


def test_damaged_manifest_is_named(copy: Path) -> None:
    manifest = copy / "manifest.json"
    manifest.write_text(manifest.read_text().replace('"seed":0', '"seed":1'))
    _one_line_error(_cli("robustness", "report", str(copy)), "manifest.json is damaged", "campaign hash")
    _zero_bytes(manifest)
    _one_line_error(_cli("robustness", "export", str(copy)), "manifest.json is damaged")


def test_missing_chunk_is_an_incomplete_campaign(copy: Path) -> None:
    (copy / "chunks" / f"{OTHER}.npz").unlink()
    _one_line_error(_cli("robustness", "export", str(copy)), "1 of 4 chunks have no file", OTHER, "--resume")
    assert not (copy / "corners.csv").exists()


# -- fault 9: the campaign folder lock ------------------------------------------------------------------------


def test_run_is_refused_while_another_holds_the_folder(tmp_path: Path) -> None:
    out = tmp_path / "campaign"
    out.mkdir()
    with FolderLock(out, "test holder"):
        result = _cli("robustness", "run", *SMALL, "--out", str(out))
        _one_line_error(result, f"pid {os.getpid()}", "in use")
    assert not (out / "manifest.json").exists()  # refused before the manifest check and write


def test_lock_of_a_killed_holder_is_released_by_the_kernel(tmp_path: Path) -> None:
    out = tmp_path / "campaign"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys; from uavtrack._files import FolderLock\n"
         f"with FolderLock({str(out)!r}, 'holder'):\n    print('ready', flush=True); sys.stdin.read()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "ready"
        _one_line_error(_cli("robustness", "run", *SMALL, "--out", str(out)), f"pid {holder.pid}")
    finally:
        holder.kill()
        holder.wait(timeout=30)
    result = _cli("robustness", "run", *SMALL, "--out", str(out))
    assert result.exit_code == 0, result.output


PAUSED_AT_MANIFEST = """
import sys
from uavtrack.experiments.robustness import store
real = store._atomic_write
def paused(path, data):
    if path.name == "manifest.json":
        print("writing the manifest", flush=True)
        sys.stdin.readline()
    real(path, data)
store._atomic_write = paused
from uavtrack.cli import main
sys.argv = ["uavtrack", *sys.argv[1:]]
main()
"""
"""A CLI run that stops inside its manifest write until a line arrives on stdin."""


def test_second_run_while_the_first_writes_its_manifest_is_refused(tmp_path: Path) -> None:
    """The race of the issue made deterministic: A has checked that the folder holds no manifest and is writing
    its own when B starts. Old code: B finds no manifest, both exit 0 and A's manifest replaces B's."""
    out = tmp_path / "campaign"
    first = subprocess.Popen([sys.executable, "-c", PAUSED_AT_MANIFEST, "robustness", "run", *SMALL, "--seed", "1",
                              "--out", str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        assert first.stdout is not None and first.stdout.readline().strip() == "writing the manifest"
        second = _cli("robustness", "run", *SMALL, "--seed", "2", "--out", str(out))
    finally:
        _, first_error = first.communicate("go\n", timeout=300)
    _one_line_error(second, f"pid {first.pid}", "in use")
    assert first.returncode == 0, first_error
    assert CampaignStore(out).load_manifest()["config"]["seed"] == 1


def test_report_is_refused_while_a_run_holds_the_folder(copy: Path) -> None:
    before = (copy / "summary.json").read_bytes()
    with FolderLock(copy, "robustness run"):
        _one_line_error(_cli("robustness", "report", str(copy)), f"pid {os.getpid()}")
    assert (copy / "summary.json").read_bytes() == before


def test_export_reads_a_consistent_snapshot_while_a_run_holds_the_folder(copy: Path, tmp_path: Path) -> None:
    free = _cli("robustness", "export", str(copy), "--csv", str(tmp_path / "free.csv"))
    assert free.exit_code == 0, free.output
    with FolderLock(copy, "robustness run"):
        held = _cli("robustness", "export", str(copy), "--csv", str(tmp_path / "held.csv"))
        assert held.exit_code == 0, held.output
        replayed = _cli("robustness", "replay", str(copy), "--corner", "1,2")
        assert replayed.exit_code == 0, replayed.output
    assert (tmp_path / "held.csv").read_text() == (tmp_path / "free.csv").read_text()


# -- fault 1: output paths and full disks ------------------------------------------------------------------------


def test_out_that_is_a_file_or_lies_under_one_is_refused_before_any_work(tmp_path: Path,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    from uavtrack.experiments.robustness import job

    def no_work(*args, **kwargs):
        raise AssertionError("the campaign started")

    monkeypatch.setattr(job, "run_campaign", no_work)
    blocker = tmp_path / "file"
    blocker.write_text("x\n")
    _one_line_error(_cli("robustness", "run", *SMALL, "--out", str(blocker)), str(blocker), "not a folder")
    _one_line_error(_cli("robustness", "run", *SMALL, "--out", str(blocker / "sub")), "is a file, not a folder")
    assert blocker.read_text() == "x\n"


@pytest.mark.parametrize("command", ["report", "export", "replay"])
def test_campaign_argument_that_is_a_file_or_missing(tmp_path: Path, command: str) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x\n")
    extra = ["--corner", "0,1"] if command == "replay" else []
    _one_line_error(_cli("robustness", command, str(blocker), *extra), "is a file, not a campaign folder")
    _one_line_error(_cli("robustness", command, str(tmp_path / "none"), *extra), "no such folder")
    assert not (tmp_path / "none").exists()


def test_export_csv_targets_are_checked_before_reading(copy: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x\n")
    _one_line_error(_cli("robustness", "export", str(copy), "--csv", str(blocker / "c.csv")), "is a file")
    _one_line_error(_cli("robustness", "export", str(copy), "--csv", str(tmp_path)), "is a folder")


def test_export_to_dev_full_is_refused_and_leaves_the_device(copy: Path) -> None:
    """An atomic write would replace the device node (as root, in CI): it is refused up front instead."""
    _one_line_error(_cli("robustness", "export", str(copy), "--csv", "/dev/full"), "/dev/full", "not a regular file")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_report_on_a_full_disk_leaves_no_half_files(copy: Path) -> None:
    for name in ("summary.json", "comparison.md"):
        (copy / name).unlink()
    shutil.rmtree(copy / "report")
    result = _limited(1000, "robustness", "report", str(copy))  # summary.json is about 3 kB
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr and result.stderr.strip().count("\n") == 0, result.stderr
    assert "summary.json" in result.stderr and "File too large" in result.stderr
    assert not (copy / "summary.json").exists() and not (copy / "comparison.md").exists()
    assert not _temporaries(copy)
    result = _limited(12_000, "robustness", "report", str(copy))  # the text files fit, the figures do not
    assert result.returncode == 2 and "report" in result.stderr and "File too large" in result.stderr, result.stderr
    assert json.loads((copy / "summary.json").read_text())["levels_pct"] == [0.0, 35.0]
    assert not list((copy / "report").glob("*.png")) and not _temporaries(copy)


def test_export_on_a_full_disk_leaves_no_half_csv(copy: Path) -> None:
    result = _limited(1000, "robustness", "export", str(copy))  # 32 rows are about 6 kB
    assert result.returncode == 2 and "File too large" in result.stderr, result.stderr
    assert "Traceback" not in result.stderr and result.stderr.strip().count("\n") == 0
    assert not (copy / "corners.csv").exists() and not _temporaries(copy)


def test_run_on_a_full_disk_stops_with_74_and_resumes(campaign: Path, tmp_path: Path) -> None:
    out = tmp_path / "full"
    result = _limited(20_000, "robustness", "run", *SMALL, "--out", str(out))  # a chunk is about 110 kB
    assert result.returncode == 74, result.stderr
    assert "Traceback" not in result.stderr and "File too large" in result.stderr and "--resume" in result.stderr
    assert not list((out / "chunks").iterdir()) and not _temporaries(out)
    assert not (out / "summary.json").exists()
    resumed = _cli("robustness", "run", *SMALL, "--resume", "--out", str(out))
    assert resumed.exit_code == 0, resumed.output
    assert _digests(out) == _digests(campaign)


# -- weak messages --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("option", "value", "allowed"), [
    ("--mode", "grid", "corners, mc"),
    ("--dist", "cauchy", "uniform, normal, corner"),
    ("--noise-mode", "sometimes", "common, per_corner, off"),
    ("--delay", "pade3", "pade2, exact, integer"),
])
def test_bad_choice_options_are_one_line_without_pydantic_text(tmp_path: Path, option: str, value: str,
                                                               allowed: str) -> None:
    extra = ["--mode", "mc", "--samples", "4"] if option == "--dist" else []
    result = _cli("robustness", "run", "--levels", "0", *extra, option, value, "--out", str(tmp_path / "x"))
    line = _one_line_error(result, option, allowed, repr(value))
    assert "pydantic" not in line and "validation error" not in line.lower()
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(("arguments", "needles"), [
    (["--samples", "40"], ("--samples 40", "--mode mc")),
    (["--dist", "normal"], ("--dist normal", "--mode mc")),
    (["--resume", "--force-new"], ("--resume", "--force-new", "exclude")),
])
def test_options_that_would_be_ignored_or_contradict_are_refused(tmp_path: Path, arguments: list[str],
                                                                 needles: tuple[str, ...]) -> None:
    result = _cli("robustness", "run", *SMALL, *arguments, "--out", str(tmp_path / "x"))
    _one_line_error(result, *needles)
    assert not (tmp_path / "x").exists()


def test_resume_into_a_folder_of_another_command_is_refused(tmp_path: Path) -> None:
    other = tmp_path / "compare"
    other.mkdir()
    (other / "meta.json").write_text(json.dumps({"command": "compare", "config": {}}))
    (other / "comparison.md").write_text("# the compare table\n")
    _one_line_error(_cli("robustness", "run", *SMALL, "--resume", "--out", str(other)),
                    "holds no robustness campaign")
    _one_line_error(_cli("robustness", "run", *SMALL, "--out", str(other)), "`uavtrack compare`")
    _one_line_error(_cli("robustness", "report", str(other)), "holds no robustness campaign", "`uavtrack compare`")
    assert (other / "comparison.md").read_text() == "# the compare table\n"
    assert sorted(p.name for p in other.iterdir() if p.name != LOCK_NAME) == ["comparison.md", "meta.json"]


def test_resume_into_an_empty_folder_starts_the_campaign_and_paths_show_no_emoji(tmp_path: Path) -> None:
    out = tmp_path / ":smile:"
    result = _cli("robustness", "run", "--levels", "0", "--limit-corners", "4", "--resume", "--quiet",
                  "--out", str(out))
    assert result.exit_code == 0, result.output
    assert ":smile:" in result.output and "\N{SMILING FACE WITH OPEN MOUTH AND SMILING EYES}" not in result.output
    assert (out / "summary.json").exists()


def test_levels_text_is_not_turned_into_an_emoji(tmp_path: Path) -> None:
    line = _one_line_error(_cli("robustness", "run", "--levels", "0:100:50", "--out", str(tmp_path / "x")),
                           "--levels '0:100:50'")
    assert "\N{HUNDRED POINTS SYMBOL}" not in line


def test_envelope_level_off_the_grid_names_the_levels(copy: Path) -> None:
    old = copy / "report" / "envelopes.png"
    old.write_bytes(b"an earlier figure")
    before = {p.name: p.read_bytes() for p in (copy / "report").iterdir()}
    _one_line_error(_cli("robustness", "report", str(copy), "--envelope-level", "17"), "--envelope-level 17",
                    "0, 35")
    assert {p.name: p.read_bytes() for p in (copy / "report").iterdir()} == before  # refused before any write
    result = _cli("robustness", "report", str(copy), "--envelope-level", "35")
    assert result.exit_code == 0, result.output
    assert old.read_bytes().startswith(b"\x89PNG")


def test_resume_into_a_folder_without_a_manifest_is_refused(tmp_path: Path) -> None:
    from uavtrack.experiments.robustness import CampaignError, run_campaign
    from uavtrack.experiments.robustness.selftest import fake_chunk, selftest_config, selftest_plan

    folder = tmp_path / "notes"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine\n")
    config = selftest_config(corners_per_level=8, chunk_size=4)
    with pytest.raises(CampaignError, match=r"holds no robustness campaign .*notes\.txt"):
        run_campaign(config, selftest_plan(config), fake_chunk, folder, resume=True)
    _one_line_error(_cli("robustness", "run", *SMALL, "--resume", "--out", str(folder)),
                    "holds no robustness campaign", "notes.txt")
    assert sorted(p.name for p in folder.iterdir() if p.name != LOCK_NAME) == ["notes.txt"]


def test_damaged_files_set_aside_twice_keep_both(tmp_path: Path) -> None:
    store = CampaignStore(tmp_path)
    store.chunks_dir.mkdir(parents=True)
    for content in (b"first", b"second"):
        store.chunk_path(FIRST).write_bytes(content)
        store.set_aside(FIRST)
    assert [p.read_bytes() for p in sorted(store.chunks_dir.iterdir())] == [b"first", b"second"]
    assert sorted(p.name for p in store.chunks_dir.iterdir()) == [f"{FIRST}.npz.damaged-1", f"{FIRST}.npz.damaged-2"]
