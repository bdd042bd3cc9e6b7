"""`uavtrack fly` end to end on the JSBSim aircraft: flight.json, logs that `uavtrack estimate` reads like a real
one, the EKF's mode sequence on the default plan, the campaign tables, and the bad-input paths
(docs/theory/nonlinear-flight.md, outputs and checks; thesis Section 4.5 for the campaign)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.analysis.attitude_campaign import CAMPAIGN_COLUMNS
from uavtrack.cli import app
from uavtrack.estimation.attitude import AttitudeEKFConfig, run_attitude_ekf
from uavtrack.estimation.logs import detect_format, read_log
from uavtrack.experiments.fly.runner import fly_config

pytest.importorskip("jsbsim", reason="the nonlinear flight needs jsbsim (the [sim] extra, installed by make test)")

runner = CliRunner()
FLIGHT_KEYS = {"lifted_off", "landed", "stopped", "max_sink_rate_mps", "waypoints_passed", "waypoints_total",
               "realtime_factor"}


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fly")
    result = runner.invoke(app, ["fly", "--case", "N/B/NW", "--case", "NN/NB/W", "--seed", "2", "--quiet",
                                 "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def test_flight_json_has_the_summary_keys_and_the_plan_completes(flown: Path) -> None:
    summary = json.loads((flown / "flight.json").read_text())
    assert set(summary) >= FLIGHT_KEYS
    assert summary["lifted_off"] and summary["landed"] and summary["stopped"]
    assert summary["waypoints_passed"] == summary["waypoints_total"] > 0
    assert 0.0 < summary["max_sink_rate_mps"] < 1.5
    assert set(summary["flights"]) == {"NW", "W"}
    for name, flight in summary["flights"].items():
        assert flight["status"] == "completed", (name, flight["reason"])
        assert flight["liftoff_s"] < flight["touchdown_s"] < flight["stop_s"]
    for name in ("meta.json", "truth_NW.npz", "truth_W.npz", "figures/NW/path.png", "figures/W/attitude.png",
                 "figures/W/surfaces.png"):
        assert (flown / name).is_file(), name


def test_our_ekf_switches_modes_as_documented_on_the_default_flight(flown: Path) -> None:
    """docs/theory/nonlinear-flight.md (checks): 1 -> 2 after the init window, 2 -> 3 in the take-off roll, 3 -> 5 after
    the landing, no other switch."""
    summary = json.loads((flown / "flight.json").read_text())
    flight = summary["flights"]["NW"]
    switches = summary["cases"]["N/B/NW"]["mode_switches"]
    assert [(s["from"], s["to"]) for s in switches] == [(1, 2), (2, 3), (3, 5)]
    assert switches[1]["t_s"] < flight["liftoff_s"]
    assert flight["touchdown_s"] < switches[2]["t_s"] <= flight["stop_s"] + 1.0


def test_estimate_reads_a_fly_log_like_a_real_one(flown: Path, tmp_path: Path) -> None:
    path = flown / "log_N-B-NW.npz"
    assert detect_format(path) == "uavtrack-npz"
    log = read_log(path)
    assert log.truth is not None and log.reference is not None and log.reference.label == "truth"
    assert set(log.events) == {"liftoff", "touchdown", "stop"}
    result = runner.invoke(app, ["estimate", str(path), "--no-figures", "--out", str(tmp_path)])
    assert result.exit_code in (0, 1), result.output  # 1: a generic target fails, the log was read and scored
    assert "uavtrack-npz" in result.output
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["command"] == "estimate" and meta["config"]["format"] == "uavtrack-npz"
    direct = run_attitude_ekf(log, AttitudeEKFConfig())
    stored = np.genfromtxt(tmp_path / "attitude.csv", delimiter=",", names=True)
    np.testing.assert_allclose(stored["t_s"], direct.t, atol=6e-5)
    # the command ran the same filter on the same data: the same estimate (the CSV keeps 4 decimals in deg)
    for j, angle in enumerate(("phi", "theta")):
        np.testing.assert_allclose(stored[f"{angle}_deg"], np.degrees(direct.euler[:, j]), atol=6e-5, equal_nan=True)


def test_bias_is_recovered_and_the_attitude_is_accurate_in_flight(flown: Path) -> None:
    summary = json.loads((flown / "flight.json").read_text())
    rms = summary["cases"]["N/B/NW"]["airborne_rms_deg"]
    assert rms[0] < 1.5 and rms[1] < 1.5 and rms[2] < 3.0


@pytest.mark.parametrize(("arguments", "message"), [
    (["--case", "N/XB/W"], "bias part must be 'B' or 'NB'"),
    (["--turbulence", "violent"], "turbulence"),
    (["--plan", "missing-plan.toml"], "missing-plan.toml"),
    (["--controller", "nope"], "nope"),
    (["--drop-gps", "300-360"], "drop-gps"),
])
def test_bad_fly_options_exit_2_naming_the_option(tmp_path: Path, arguments: list[str], message: str) -> None:
    result = runner.invoke(app, ["fly", *arguments, "--quiet", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2, result.output
    assert message in result.output


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("campaign")
    result = runner.invoke(app, ["fly", "--campaign", "--seeds", "1", "--feedback", "estimate", "--no-figures",
                                 "--quiet", "--out", str(out)])
    assert result.exit_code in (0, 1), result.output  # 1: a claim does not hold (the tables say which)
    return out


def test_campaign_tables_have_every_case_estimator_and_window(campaign: Path) -> None:
    with (campaign / "campaign.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == CAMPAIGN_COLUMNS
    estimators = {r["estimator"] for r in rows}
    assert {"thesis-no-wind", "thesis", "ref42"} <= estimators
    cases = {r["case"] for r in rows}
    assert cases == {"NN/NB/NW", "NN/NB/W", "N/NB/NW", "N/NB/W", "N/B/NW", "N/B/W"}
    assert {r["window"] for r in rows} == {"whole", "airborne"}
    assert {r["seed"] for r in rows if r["case"].startswith("N/")} == {"0", "mean"}
    for row in rows:
        for angle in ("phi", "theta", "psi"):
            low, high, mean = (float(row[f"{angle}_{s}_deg"]) for s in ("min", "max", "mean_abs"))
            assert low <= high and 0.0 <= mean <= max(abs(low), abs(high)) + 1e-9
    text = (campaign / "campaign.md").read_text()
    for heading in ("## Pass criteria", "## thesis-no-wind, whole run", "## ref42, airborne part", "init-offset",
                    "B-late", "pitot 1.05"):
        assert heading in text


def test_wind_correction_lowers_the_windy_yaw_error(campaign: Path) -> None:
    """Claim C3's first half, measured: without the correction the course-based yaw is off by the crab angle."""
    with (campaign / "campaign.csv").open() as handle:
        rows = [r for r in csv.DictReader(handle) if r["window"] == "airborne" and r["seed"] in ("0",)]
    mean = {(r["estimator"], r["case"]): float(r["psi_mean_abs_deg"]) for r in rows}
    for case in ("NN/NB/W", "N/NB/W", "N/B/W"):
        assert mean["thesis", case] < mean["thesis-no-wind", case]
    claims = json.loads((campaign / "campaign.json").read_text())["claims"]
    assert {c["name"] for c in claims} == {"C2", "C3", "C4", "init-offset", "provisional goal", "lag T_e", "saw"}


def test_closed_loop_rows_set_the_estimate_beside_the_truth(campaign: Path) -> None:
    """--feedback estimate: each case flies its own trajectory on the filter; its doublets beside the truth's."""
    from uavtrack.experiments.fly.closed_loop import CLOSED_LOOP_COLUMNS

    with (campaign / "closed_loop.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == CLOSED_LOOP_COLUMNS
    cases = {"NN/NB/NW", "NN/NB/W", "N/NB/NW", "N/NB/W", "N/B/NW", "N/B/W"}
    assert {(r["case"], r["feedback"]) for r in rows} == {(c, f) for c in cases for f in ("truth", "estimate")}
    assert all(sum(1 for r in rows if (r["case"], r["feedback"]) == key) == 4 for key in {(c, "estimate")
                                                                                      for c in cases})
    assert all(r["Ts2_s"] != "" and float(r["steady_error_deg"]) < 2.0 for r in rows)
    closed = json.loads((campaign / "flight.json").read_text())["closed_loop"]
    assert closed["wall_s"] > 0 and set(closed["cases"]) == cases
    for case, entry in closed["cases"].items():
        assert entry["completed"], case
        assert entry["onboard_estimator"]["held_airborne_s"] == 0.0
        assert max(entry["onboard_estimator"]["rms_deg"][:2]) < 1.0, case
    assert "| N/B/W | yes |" in (campaign / "closed_loop.md").read_text()


def test_write_plan_gives_the_editable_default_and_an_edited_plan_is_used(tmp_path: Path) -> None:
    from uavtrack.experiments.fly.plan_file import load_plan
    from uavtrack.sim.fixed_wing.plan import default_plan

    plan_file = tmp_path / "plan.toml"
    result = runner.invoke(app, ["fly", "--write-plan", str(plan_file)])
    assert result.exit_code == 0, result.output
    assert load_plan(plan_file) == default_plan()
    edited = plan_file.read_text().replace('feedback = "truth"', 'feedback = "estimate"')
    assert edited != plan_file.read_text()
    plan_file.write_text(edited)
    assert fly_config(plan=str(plan_file)).setup().plan.feedback == "estimate"
    # --feedback overrides the plan's key
    assert fly_config(plan=str(plan_file), feedback="truth").setup().plan.feedback == "truth"
    refused = runner.invoke(app, ["fly", "--feedback", "kalman", "--quiet", "--out", str(tmp_path / "x")])
    assert refused.exit_code == 2
    assert "--feedback: expected" in refused.output and "'kalman'" in refused.output


def test_fly_on_the_estimate_writes_the_in_flight_errors_and_doublets(tmp_path: Path) -> None:
    out = tmp_path / "fly"
    result = runner.invoke(app, ["fly", "--feedback", "estimate", "--case", "N/B/NW", "--no-figures", "--quiet",
                                 "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "flight.json").read_text())
    assert summary["feedback"] == "estimate" and summary["completed"]
    flight = summary["flights"]["N-B-NW"]  # each case flies its own trajectory
    assert flight["feedback"] == "estimate" and flight["status"] == "completed"
    onboard = flight["onboard_estimator"]
    assert onboard["held_airborne_s"] == 0.0 and 9.9 < onboard["held_s"] < 10.1
    assert max(onboard["rms_deg"][:2]) < 1.0 and onboard["max_deg"][0] < 3.0
    assert len(flight["doublets"]) == 4 and all(d["Ts2_s"] is not None for d in flight["doublets"])
    assert (out / "truth_N-B-NW.npz").is_file() and (out / "log_N-B-NW.npz").is_file()
    assert summary["cases"]["N/B/NW"]["estimated"]
