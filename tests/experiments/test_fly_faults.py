"""Issue 13: `uavtrack fly` when the flight fails, with bad options, bad output folders, a full disk, two runs.

Each flight here flies a short plan (one waypoint, 16 s standing): in a 20 m/s wind with severe turbulence
the aircraft is blown over while still standing, a few seconds in.
"""

from __future__ import annotations

import json
import os
import textwrap
from pathlib import Path

import pytest
from typer.testing import CliRunner

from faults.harness import invoke_with_file_size_limit
from uavtrack._files import FolderLock
from uavtrack.cli import app

pytest.importorskip("jsbsim", reason="the nonlinear flight needs jsbsim (the [sim] extra, installed by make test)")

runner = CliRunner()
SHORT_PLAN = textwrap.dedent("""
    stand_s = 16.0
    final_stand_s = 10.0
    max_duration_s = 200.0

    [[waypoints]]
    north_m = 0.0
    east_m = -450.0
    altitude_m = 40.0
    radius_m = 40.0
""")
STORM = ["--wind-speed", "20", "--turbulence", "severe", "--case", "N/NB/W", "--seed", "0"]


def _error_line(output: str) -> str:
    lines = [line for line in output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, output
    assert "Traceback" not in output
    return lines[0]


@pytest.fixture
def plan(tmp_path: Path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT_PLAN)
    return path


def test_a_flight_blown_over_while_standing_is_recorded_as_not_completed(plan: Path, tmp_path: Path) -> None:
    out = tmp_path / "storm"
    result = runner.invoke(app, ["fly", "--plan", str(plan), *STORM, "--no-figures", "--quiet", "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert "init['t_end_s']" not in result.output
    summary = json.loads((out / "flight.json").read_text())
    assert summary["completed"] is False
    flight = summary["flights"]["W"]
    assert flight["status"] == "crashed" and "touched the ground" in flight["reason"]
    assert "crashed" in summary["not_completed"]["W"]
    case = summary["cases"]["N/NB/W"]
    assert case["estimated"] is False and case["airborne_rms_deg"] is None
    assert "imu.t" in case["reason"] and "init_s = 10 s" in case["reason"]
    assert json.loads((out / "meta.json").read_text())["command"] == "fly"
    assert (out / "log_N-NB-W.npz").is_file() and (out / "truth_W.npz").is_file()
    assert "did not complete" in result.output and "not estimated" in result.output


def test_a_campaign_whose_windy_flight_fails_is_recorded_and_exits_1(plan: Path, tmp_path: Path) -> None:
    out = tmp_path / "campaign"
    result = runner.invoke(app, ["fly", "--campaign", "--seeds", "1", "--plan", str(plan), *STORM[:4],
                                 "--no-figures", "--quiet", "--out", str(out)])
    assert result.exit_code == 1, result.output
    summary = json.loads((out / "flight.json").read_text())
    assert summary["completed"] is False and summary["flights"]["NW"]["status"] == "completed"
    assert summary["claims"] == {"flights completed": False}
    claims = json.loads((out / "campaign.json").read_text())["claims"]
    assert claims[0]["name"] == "flights completed" and "W: crashed" in claims[0]["detail"]
    assert (out / "meta.json").is_file() and (out / "campaign.md").is_file()


@pytest.mark.parametrize(("option", "value", "allowed"), [
    ("--wind-speed", "50", "0 <= value <= 20"),
    ("--wind-speed", "-1", "0 <= value <= 20"),
    ("--turbulence", "violent", "one of none, light, moderate, severe"),
    ("--pitot-scale", "3", "0.5 < value < 2"),
])
def test_bad_values_give_one_line_with_option_range_and_value(tmp_path: Path, option: str, value: str,
                                                              allowed: str) -> None:
    result = runner.invoke(app, ["fly", option, value, "--quiet", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2, result.output
    line = _error_line(result.output)
    assert option in line and allowed in line and value in line
    assert "pydantic" not in result.output and "validation error" not in result.output
    assert not (tmp_path / "x").exists()


def test_write_plan_refuses_to_overwrite_without_force(tmp_path: Path) -> None:
    target = tmp_path / "plan.toml"
    target.write_text("# my edited plan\n")
    refused = runner.invoke(app, ["fly", "--write-plan", str(target)])
    assert refused.exit_code == 2
    assert "--force" in _error_line(refused.output) and str(target) in refused.output
    assert target.read_text() == "# my edited plan\n"
    forced = runner.invoke(app, ["fly", "--write-plan", str(target), "--force"])
    assert forced.exit_code == 0, forced.output
    assert "waypoints" in target.read_text()


def test_write_plan_under_a_file_is_one_line(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = runner.invoke(app, ["fly", "--write-plan", str(blocker / "plan.toml")])
    assert result.exit_code == 2
    assert "--write-plan" in _error_line(result.output)


def test_out_that_is_a_file_is_refused_before_flying(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = runner.invoke(app, ["fly", "--quiet", "--out", str(blocker / "run")])
    assert result.exit_code == 2
    assert "--out" in _error_line(result.output)


def test_a_second_run_on_the_same_out_is_refused_naming_the_pid(plan: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    out.mkdir()
    with FolderLock(out, "fly"):
        result = runner.invoke(app, ["fly", "--plan", str(plan), *STORM, "--quiet", "--out", str(out)])
    assert result.exit_code == 2
    assert f"pid {os.getpid()}" in _error_line(result.output)
    assert not (out / "flight.json").exists()


def test_a_full_disk_leaves_no_truncated_truth_file(plan: Path, tmp_path: Path) -> None:
    """A file-size limit below the truth archive's size (EFBIG): one line naming the file, exit 2, no partial file."""
    out = tmp_path / "o"
    done = invoke_with_file_size_limit(["fly", "--plan", str(plan), *STORM, "--no-figures", "--quiet", "--out",
                                        str(out)], 60_000, tmp_path)
    assert done.exit_code == 2, done.stdout + done.stderr
    line = _error_line(done.stderr)
    assert "truth_W.npz" in line and "File too large" in line
    assert sorted(p.name for p in out.iterdir() if p.name != ".uavtrack.lock") == []
