"""Quadrotor scenarios through the CLI: smoke runs, ``list``, bad options and the full checks of D1, C and E1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.experiments.quadrotor import SCENARIOS, QuadrotorConfig, run_scenario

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
