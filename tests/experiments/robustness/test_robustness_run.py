"""`uavtrack robustness run` / `report` with the real physics: summary keys, nominal PI, determinism across
executors (in-process, process pool, Dask), and a real SIGKILL followed by --resume.

See docs/theory/robustness-campaign.md (outputs, determinism, storage and resume).
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.cli import app

runner = CliRunner()
SMALL = ["--levels", "0,35,60", "--limit-corners", "96", "--chunk", "32", "--quiet"]
SUMMARY_KEYS = {"levels_pct", "n_all", "n_valid", "n_unstable", "PI", "PI_lower", "PI_upper", "P_sat", "Ts1_max_s",
                "Ts2_max_s"}


def _hashes(out: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((out / "chunks").glob("*.npz"))}


def _run(out: Path, *extra: str) -> None:
    result = runner.invoke(app, ["robustness", "run", *SMALL, "--out", str(out), *extra])
    assert result.exit_code == 0, result.output


@pytest.fixture(scope="module")
def inline_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("inline") / "lq"
    _run(out)
    return out


def test_summary_has_the_documented_keys_and_a_stable_nominal(inline_run: Path) -> None:
    summary = json.loads((inline_run / "summary.json").read_text())
    assert set(summary) >= SUMMARY_KEYS
    assert summary["levels_pct"] == [0.0, 35.0, 60.0]
    assert summary["n_all"] == [96, 96, 96]
    assert summary["PI"][0] == 0.0 and summary["P_sat"][0] == 0.0
    assert summary["PI_upper"][0] == pytest.approx(1 - 0.025 ** (1 / 96))
    assert summary["T_e_s"] == pytest.approx([0.0, 0.084, 0.144])
    text = (inline_run / "comparison.md").read_text()
    assert "largest level with PI = 0" in text and "first 96 corners" in text
    assert {p.name for p in (inline_run / "report").glob("*.png")} == {"probabilities.png", "settling.png",
                                                                       "gains.png", "mod_runs.png"}


def test_report_rebuilds_the_same_summary(inline_run: Path) -> None:
    before = (inline_run / "summary.json").read_text()
    result = runner.invoke(app, ["robustness", "report", str(inline_run), "--no-figures"])
    assert result.exit_code == 0, result.output
    assert (inline_run / "summary.json").read_text() == before


def test_process_pool_gives_byte_identical_chunks(inline_run: Path, tmp_path: Path) -> None:
    _run(tmp_path / "pool", "--workers", "2")
    assert _hashes(tmp_path / "pool") == _hashes(inline_run)


def test_dask_cluster_gives_byte_identical_chunks(inline_run: Path, tmp_path: Path, cluster: str) -> None:
    _run(tmp_path / "dask", "--scheduler", cluster)
    assert _hashes(tmp_path / "dask") == _hashes(inline_run)


def test_sigkill_then_resume_completes_to_byte_identical_files(inline_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "uavtrack.cli", "robustness", "run", *SMALL, "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "chunks").glob("*.npz"))) < 2:
        if process.poll() is not None:
            break
        time.sleep(0.05)
    if process.poll() is None:
        os.kill(process.pid, signal.SIGKILL)
    process.wait(timeout=30)
    committed = len(list((out / "chunks").glob("*.npz")))
    assert 2 <= committed < 9, f"kill landed after {committed} of 9 chunks"
    _run(out, "--resume")
    assert _hashes(out) == _hashes(inline_run)
    done = [json.loads(line)["chunk_id"] for line in (out / "done.jsonl").read_text().splitlines()]
    assert sorted(done) == sorted(set(done)) and len(done) == 9


def test_resume_with_other_settings_is_refused(inline_run: Path) -> None:
    result = runner.invoke(app, ["robustness", "run", *SMALL, "--seed", "5", "--resume", "--out", str(inline_run)])
    assert result.exit_code == 2
    assert "seed" in result.output


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--levels", "35,0"], "--levels"),
        (["--levels", "0,100"], "Lp"),
        (["--levels", ""], "--levels"),
    ],
)
def test_bad_levels_exit_2(tmp_path: Path, arguments: list[str], message: str) -> None:
    result = runner.invoke(app, ["robustness", "run", "--limit-corners", "4", *arguments, "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert message in result.output


def test_scheduler_without_dask_names_the_extra(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    result = runner.invoke(app, ["robustness", "run", *SMALL, "--scheduler", "tcp://127.0.0.1:1",
                                 "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert "uavtrack[cluster]" in result.output


def test_replay_reproduces_the_stored_corner(inline_run: Path) -> None:
    from uavtrack.experiments.robustness.job import replay_corner
    from uavtrack.experiments.robustness.store import CampaignStore

    arrays = CampaignStore(inline_run).load_chunks()
    chunk = next(a for name, a in arrays.items() if name.startswith("L01_"))  # the 35 % level
    k = int(np.flatnonzero(chunk["stable"])[3])
    replay = replay_corner(inline_run, 1, int(chunk["corner"][k]))
    np.testing.assert_array_equal(replay["settling_s"], chunk["settling"][k])
    assert replay["saturated"] == bool(chunk["saturated"][k])
    result = runner.invoke(app, ["robustness", "replay", str(inline_run), "--corner", f"1,{int(chunk['corner'][k])}"])
    assert result.exit_code == 0, result.output
    assert any((inline_run / "replay").glob("L01_C*.png"))


@pytest.mark.parametrize(("corner", "message"), [("7", "LEVEL_POSITION,CORNER"), ("9,0", "level position"),
                                                 ("0,96", "corner must be")])
def test_replay_bad_corner_exit_2(inline_run: Path, corner: str, message: str) -> None:
    result = runner.invoke(app, ["robustness", "replay", str(inline_run), "--corner", corner])
    assert result.exit_code == 2
    assert message in result.output


def test_export_writes_one_row_per_corner(inline_run: Path, tmp_path: Path) -> None:
    target = tmp_path / "corners.csv"
    result = runner.invoke(app, ["robustness", "export", str(inline_run), "--csv", str(target)])
    assert result.exit_code == 0, result.output
    lines = target.read_text().splitlines()
    assert lines[0].startswith("level_pct,corner,valid,stable")
    assert len(lines) == 1 + 3 * 96
    nominal = lines[1].split(",")
    assert nominal[0] == "0.0" and nominal[3] == "1" and float(nominal[8]) > 0  # stable, settles


def test_report_of_an_empty_folder_exit_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["robustness", "report", str(tmp_path)])
    assert result.exit_code == 2


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to find the pool workers")
def test_pool_workers_end_when_the_driver_is_killed(tmp_path: Path) -> None:
    out = tmp_path / "orphans"
    command = [sys.executable, "-m", "uavtrack.cli", "robustness", "run", *SMALL, "--workers", "2", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    workers: list[int] = []
    while time.monotonic() < deadline and process.poll() is None:
        workers = [pid for pid in _children(process.pid) if _alive(pid)]
        if len(workers) >= 2 and any((out / "chunks").glob("*.npz")):
            break
        time.sleep(0.05)
    assert process.poll() is None and workers, "the run ended before its pool was seen"
    os.kill(process.pid, signal.SIGKILL)
    process.wait(timeout=30)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers), "pool workers outlived their killed driver"


def test_envelopes_hold_every_replayed_corner(inline_run: Path) -> None:
    from uavtrack.experiments.robustness.campaign import assemble_levels
    from uavtrack.experiments.robustness.job import replay_corner
    from uavtrack.experiments.robustness.store import CampaignStore

    result = runner.invoke(app, ["robustness", "report", str(inline_run), "--envelope-level", "35"])
    assert result.exit_code == 0, result.output
    assert (inline_run / "report" / "envelopes.png").stat().st_size > 0
    store = CampaignStore(inline_run)
    loaded = store.load_chunks()
    level = assemble_levels([(spec, loaded[spec.chunk_id]) for spec in store.plan()])[1]
    for corner in np.flatnonzero(level["stable"] & ~level["diverged"])[:3]:
        phi = replay_corner(inline_run, 1, int(corner))["traces"]["phi"]
        assert np.all(phi >= level["envelope_min"][:, 0]) and np.all(phi <= level["envelope_max"][:, 0])


def test_monte_carlo_mode_is_reproducible_and_chunk_invariant(tmp_path: Path) -> None:
    from uavtrack.experiments.robustness.store import CampaignStore

    arguments = ["--mode", "mc", "--samples", "40", "--dist", "normal", "--levels", "0,35", "--quiet"]
    for name, chunk in (("a", "40"), ("b", "7")):
        result = runner.invoke(app, ["robustness", "run", *arguments, "--chunk", chunk, "--out", str(tmp_path / name)])
        assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["n_all"] == [40, 40] and summary["PI"][0] == 0.0
    for key in ("rho", "settling", "norms", "saturated"):
        a = CampaignStore(tmp_path / "a").assemble(key)
        b = CampaignStore(tmp_path / "b").assemble(key)
        np.testing.assert_array_equal(a, b, err_msg=key)
    # the samples of level 35 % differ from one another (random draws, not corners)
    rho = CampaignStore(tmp_path / "a").assemble("rho")[40:]
    assert np.unique(rho).size > 30


@pytest.mark.parametrize(("arguments", "message"), [(["--mode", "mc"], "--samples"),
                                                    (["--mode", "mc", "--samples", "5", "--dist", "cauchy"], "dist"),
                                                    (["--mode", "grid"], "mode")])
def test_monte_carlo_bad_options_exit_2(tmp_path: Path, arguments: list[str], message: str) -> None:
    result = runner.invoke(app, ["robustness", "run", "--levels", "0", *arguments, "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert message in result.output


def test_ctrl_c_exits_130_and_resume_completes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                               inline_run: Path) -> None:
    from uavtrack.experiments.robustness import job

    calls = {"n": 0}
    real = job.robustness_chunk

    def interrupted(spec, config):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(spec, config)

    monkeypatch.setattr(job, "robustness_chunk", interrupted)
    out = tmp_path / "ctrl-c"
    result = runner.invoke(app, ["robustness", "run", *SMALL, "--out", str(out)])
    assert result.exit_code == 130
    monkeypatch.setattr(job, "robustness_chunk", real)
    _run(out, "--resume")
    assert _hashes(out) == _hashes(inline_run)


def test_a_singular_steady_state_leaves_nan_gains_and_the_corner_in_pi(monkeypatch: pytest.MonkeyPatch) -> None:
    from uavtrack.analysis.robustness import evaluate
    from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS
    from uavtrack.experiments.config import CONFIGS
    from uavtrack.sim.linear.scenario import roll_doublet

    def singular(*_args, **_kwargs):
        raise np.linalg.LinAlgError("Singular matrix")

    setup = evaluate.CampaignSetup(parameters=LQ_PARAMETERS, controller=CONFIGS["lq-tracker"]().controller(),
                                   scenario=roll_doublet(duration=8.0), noise=None, saw=None)
    monkeypatch.setattr(evaluate.np.linalg, "solve", singular)
    arrays = evaluate.evaluate_corners(setup, 35.0, 0, 8)
    assert np.isnan(arrays["gain"]).all()
    assert arrays["stable"].all() and np.isfinite(arrays["norms"]).all()
    assert evaluate.summarize_level(arrays)["n_valid"] == 8
