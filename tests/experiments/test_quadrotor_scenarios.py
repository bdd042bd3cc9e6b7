"""Quadrotor scenarios through the CLI: smoke runs, ``list``, bad options and the full checks of D1, C and E1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.errors import InvalidValueError
from uavtrack.experiments.quadrotor import SCENARIOS, QuadrotorConfig, run_scenario
from uavtrack.experiments.quadrotor.config import MAX_HORIZON_S, MAX_STEPS

runner = CliRunner()


def _metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_short_scenario_writes_all_outputs(scenario, tmp_path):
    result = runner.invoke(app, ["quadrotor", scenario, "--horizon", "2", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code in (0, 1), result.output
    folder = tmp_path / scenario
    for name in ("meta.json", "metrics.json", "states.png", "tracking_error.png", "inputs.png", "states.pdf"):
        assert (folder / name).is_file(), name
    plants = ["nonlinear"] if scenario == "saturation" else ["linear", "nonlinear"]
    for plant in plants:
        lines = (folder / f"trajectory_{plant}.csv").read_text().splitlines()
        assert lines[0].startswith("run,t,x,y,z,phi")
        assert len(lines) > 2
    metrics = _metrics(folder)
    assert metrics["checks"]
    assert all(set(c) >= {"name", "value", "threshold", "passed"} for c in metrics["checks"])
    assert result.exit_code == (0 if all(c["passed"] for c in metrics["checks"]) else 1)
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["config"]["horizon_s"] == 2.0 and meta["config"]["parameter_set"] == "luukkonen2011"
    if scenario == "causal-vs-preview":
        for name in ("sweep.csv", "sweep.md", "comparison.csv", "comparison.md"):
            assert (folder / name).is_file()


def test_list_prints_every_scenario():
    result = runner.invoke(app, ["quadrotor", "list"])
    assert result.exit_code == 0
    assert result.output.split() == list(SCENARIOS)


@pytest.mark.parametrize(("args", "option"), [
    (["no-such-scenario"], "scenario"),
    (["open-loop", "--plant", "both-ways"], "--plant"),
    (["open-loop", "--horizon", "-1"], "--horizon"),
    (["open-loop", "--horizon", "abc"], "--horizon"),
    (["open-loop", "--omega-max", "0"], "--omega-max"),
    (["open-loop", "--seed", "-3"], "--seed"),
    (["open-loop", "--x0", "moon"], "--x0"),
    (["lqg", "--kf-inflate", "0"], "--kf-inflate"),
    (["track-sine", "--amp", "-2"], "--amp"),
])
def test_bad_options_exit_2_naming_the_option(args, option, tmp_path):
    result = runner.invoke(app, ["quadrotor", *args, "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert f"'{option}'" in result.output


@pytest.mark.parametrize("scenario", ["track-waypoint", "lqr-steady", "causal-vs-preview"])
def test_full_scenario_checks_pass(scenario, tmp_path):
    result = runner.invoke(app, ["quadrotor", scenario, "--out", str(tmp_path), "--quiet"])
    metrics = _metrics(tmp_path / scenario)
    failed = [c for c in metrics["checks"] if not c["passed"]]
    assert failed == []
    assert result.exit_code == 0
    if scenario == "lqr-steady":
        assert metrics["riccati_iterations"] > 0
        assert metrics["spectral_radius"] < 1.0
    if scenario == "causal-vs-preview":
        sweep = (tmp_path / scenario / "sweep.csv").read_text().splitlines()
        assert len(sweep) == 4 and sweep[0].startswith("law,")


def test_results_are_frozen_and_pure(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run_scenario(QuadrotorConfig("track-waypoint", plants=("linear",), horizon=3.0))
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(AttributeError):
        result.runs = ()  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        result.runs[0].x[0, 0] = 1.0
    with pytest.raises(TypeError):
        result.metrics["runs"] = []  # type: ignore[index]


def test_monte_carlo_is_seed_reproducible():
    cfg = QuadrotorConfig("track-sine-noise", plants=("linear",), horizon=3.0, seed=4)
    first, second = run_scenario(cfg), run_scenario(cfg)
    assert first.metrics["yaw_std_measured"] == second.metrics["yaw_std_measured"]
    assert (first.runs[0].x == second.runs[0].x).all()


# --- issue 13, fault 11: the horizon is bounded before any work ------------------------------------


def test_huge_horizon_is_refused_up_front_in_one_line(tmp_path):
    result = runner.invoke(app, ["quadrotor", "open-loop", "--horizon", "1e9", "--out", str(tmp_path / "out"),
                                 "--quiet"])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output and "MemoryError" not in result.output
    assert lines[0].startswith("error: horizon (--horizon) must be at most 3600 s (36000 steps of 0.1 s")
    assert "got 1e+09 s (10000000000 steps" in lines[0]
    assert not (tmp_path / "out" / "open-loop").exists()


def test_horizon_bound_of_the_config():
    assert QuadrotorConfig("track-sine-noise", horizon=MAX_HORIZON_S).steps == MAX_STEPS
    with pytest.raises(InvalidValueError, match=r"must be at most 3600 s .*got 3600\.1 s \(36001 steps"):
        QuadrotorConfig("track-sine-noise", horizon=MAX_HORIZON_S + 0.1)
    # the bound is on the step count: a tiny sample time cannot get around it
    with pytest.raises(InvalidValueError, match=r"must be at most 3\.6 s \(36000 steps of 0\.0001 s.*got 30 s"):
        QuadrotorConfig("track-sine-noise", dt=1e-4)
    with pytest.raises(InvalidValueError, match=r"horizon \(--horizon\) must be a finite number of seconds"):
        QuadrotorConfig("open-loop", horizon=float("inf"))
