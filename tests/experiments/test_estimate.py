"""`uavtrack estimate` end to end on the real logs: the real-flight targets of docs/theory/attitude-filters.md, the
output files, the CLI."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.errors import InvalidValueError
from uavtrack.experiments.estimate import ATTITUDE_COLUMNS, WIND_COLUMNS, parse_drop_gps, run_estimate, write_estimate

THOR = "flightlogs/umn_thor_flt75/thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
SWISS = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"
runner = CliRunner()


@pytest.fixture(scope="module")
def thor_run(data_dir: Path):
    return run_estimate(data_dir / THOR, backend="numpy", compare=["ref42"])


def _by_id(run) -> dict:
    return {t.id: t for t in run.targets}


def test_thor_meets_every_target_t1_to_t9(thor_run) -> None:
    targets = _by_id(thor_run)
    expected = {f"T1.{a}" for a in ("roll", "pitch", "yaw")} | {"T2.p", "T2.q", "T3.roll", "T3.pitch", "T4.mean",
                                                                 "T4.std", "T5.init", "T5.takeoff", "T5.landing",
                                                                 "T5.no_other_switch", "T7.speed", "T7.direction",
                                                                 "T7.scale", "T9.mag_nis", "T9.course_nis",
                                                                 "T1.held_out.yaw", "T1.swapped_fit.yaw"}
    assert expected <= set(targets)
    failed = {k: (t.value, t.threshold) for k, t in targets.items() if k[:3] != "T10" and not t.passed}
    assert not failed


def test_thor_t10_is_reported_for_each_compared_estimator(thor_run) -> None:
    targets = _by_id(thor_run)
    for axis in ("roll", "pitch", "yaw"):
        target = targets[f"T10.ref42.{axis}"]
        assert target.info["ours_rms_deg"] > 0 and target.info["theirs_rms_deg"] > 0
        assert target.value == pytest.approx(target.info["ours_rms_deg"] - target.info["theirs_rms_deg"])


def test_thor_mode_timeline_is_the_documented_one(thor_run) -> None:
    events = [(e.from_mode, e.to_mode) for e in thor_run.result.events]
    assert events == [(1, 2), (2, 3), (3, 5)]
    assert 207.0 <= thor_run.result.events[1].t <= 213.0


def test_thor_files_have_the_documented_columns(thor_run, tmp_path: Path) -> None:
    written = write_estimate(thor_run, tmp_path, figures=False)
    names = {p.name for p in written}
    assert {"attitude.csv", "wind.csv", "innovations.csv", "targets.json", "meta.json", "attitude_ref42.csv"} <= names
    with (tmp_path / "attitude.csv").open() as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == ATTITUDE_COLUMNS
    assert len(rows) - 1 == thor_run.result.t.size
    first, air = rows[1], next(r for r in rows[1:] if float(r[0]) >= 300.0)
    assert first[2] == "" and first[5] == ""  # mode 1: no estimate yet; on the ground: no reference
    assert air[1] == "3" and all(cell != "" for cell in air[2:8])
    with (tmp_path / "wind.csv").open() as handle:
        wind = list(csv.reader(handle))
    assert tuple(wind[0]) == WIND_COLUMNS
    assert all(0.0 <= float(r[2]) < 360.0 for r in wind[1:])
    targets = json.loads((tmp_path / "targets.json").read_text())
    assert all({"id", "value", "threshold", "passed"} <= set(t) for t in targets)
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert len(meta["config"]["sha256"]) == 64
    assert meta["config"]["attitude_ekf"]["sigma_gyro"] == 0.005


def test_thor_gps_drop_meets_t8(data_dir: Path) -> None:
    run = run_estimate(data_dir / THOR, backend="numpy", drop_gps=[(300.0, 360.0)])
    targets = _by_id(run)
    assert {"T8.gps_lost_delay", "T8.gps_regained_delay", "T8.roll", "T8.pitch", "T8.yaw"} <= set(targets)
    assert all(t.passed for t in run.targets), {t.id: t.value for t in run.targets if not t.passed}
    lost = [e for e in run.result.events if e.reason == "gps_lost"]
    last_epoch = run.log.gps.t[run.log.gps.t < 300.0][-1]
    assert len(lost) == 1 and 3.0 < lost[0].t - last_epoch <= 3.05


def test_swisslog1_behaviour_and_targets(data_dir: Path) -> None:
    with pytest.warns(UserWarning, match="radians"):
        run = run_estimate(data_dir / SWISS, backend="numpy")
    targets = _by_id(run)
    assert all(targets[s].passed for s in ("S1.finite", "S2.init_degraded", "S3.takeoff", "S4.final_mode"))
    steps = np.diff(run.result.t)
    assert steps.min() < 0.006 and steps.max() > 0.018  # each step used its own, irregular dt
    assert np.isfinite(run.result.q_wxyz[run.result.mode > 1]).all()


def test_parse_drop_gps_errors() -> None:
    assert parse_drop_gps(["300:360", "400.5:401"]) == [(300.0, 360.0), (400.5, 401.0)]
    for bad in ("300", "a:b", "360:300"):
        with pytest.raises(InvalidValueError, match="--drop-gps"):
            parse_drop_gps([bad])


def test_unknown_compare_name_is_refused(data_dir: Path) -> None:
    with pytest.raises(InvalidValueError, match="--compare"):
        run_estimate(data_dir / THOR, compare=["kalman9"])


def test_cli_estimate_writes_files_and_figures(data_dir: Path, tmp_path: Path) -> None:
    result = runner.invoke(app, ["estimate", str(data_dir / THOR), "--backend", "numpy", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "T1.yaw" in result.output and "mode 2 -> 3" in result.output
    for name in ("attitude.csv", "wind.csv", "innovations.csv", "targets.json", "meta.json", "attitude.png"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--drop-gps", "12"], "--drop-gps"),
        (["--compare", "nope"], "--compare"),
        (["--variant", "bogus"], "variant"),
    ],
)
def test_cli_estimate_bad_options_exit_2(data_dir: Path, tmp_path: Path, arguments: list[str], message: str) -> None:
    result = runner.invoke(app, ["estimate", str(data_dir / THOR), "--out", str(tmp_path), *arguments])
    assert result.exit_code == 2
    assert message in result.output


def test_cli_estimate_missing_file(tmp_path: Path) -> None:
    result = runner.invoke(app, ["estimate", str(tmp_path / "none.mat"), "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "none.mat" in result.output
