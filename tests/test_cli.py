"""The command line: compare and design, their files, and their errors."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.reporting.tables import CSV_COLUMNS

runner = CliRunner()


def test_compare_writes_the_table_and_figures(tmp_path):
    out = tmp_path / "cmp"
    result = runner.invoke(app, ["compare", "--plant", "design", "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    assert "lq-tracker" in result.output
    with (out / "comparison.csv").open() as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert (out / "comparison.csv").read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    controllers = [row[0] for row in rows[1:]]
    assert controllers[0] == "lq-tracker" and {"ff", "integral-ff", "simple-lq", "pid", "lq-servo"} <= set(controllers)
    assert all(row[1:3] == ["design", "false"] for row in rows[1:])
    for name in ("phi", "r_bar", "p", "delta_a", "delta_r", "overview", "design_group1", "design_group2"):
        assert (out / f"{name}.png").stat().st_size > 1000
    markdown = (out / "comparison.md").read_text()
    assert "## Thesis findings, side by side" in markdown and "## Controller state dimensions" in markdown
    meta = json.loads((out / "meta.json").read_text())
    assert meta["command"] == "compare" and meta["config"]["plants"] == ["design"]
    assert "## Designs" in (out / "comparison.md").read_text()


def test_compare_with_disturbances_adds_disturbed_rows(tmp_path):
    result = runner.invoke(app, ["compare", "--plant", "thesis", "--disturbances", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((tmp_path / "comparison.csv").open()))
    settings = {(row["controller"], row["disturbed"]) for row in rows}
    assert ("lq-tracker", "false") in settings and ("lq-tracker", "true") in settings
    assert len(rows) == 2 * len({row["controller"] for row in rows})
    assert (tmp_path / "phi_disturbed.png").exists()


def test_design_json_has_the_documented_keys(tmp_path):
    result = runner.invoke(app, ["design", "lq-tracker", "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output)
    assert set(payload) == {"dt", "A", "B", "C_r", "Q1", "Q2", "R", "K_x1", "K_x", "K_S2", "K_r",
                            "dare_residual", "closed_loop_eigenvalues"}
    A, B, K_x = (np.array(payload[k]) for k in ("A", "B", "K_x"))
    assert A.shape == (8, 8) and B.shape == (8, 2) and K_x.shape == (2, 8)
    eigenvalues = np.array([complex(re, im) for re, im in payload["closed_loop_eigenvalues"]])
    np.testing.assert_allclose(np.sort_complex(eigenvalues), np.sort_complex(np.linalg.eigvals(A - B @ K_x)),
                               atol=1e-9)
    assert payload["dare_residual"] < 1e-9


def test_design_with_a_config_file(tmp_path):
    config = tmp_path / "weights.toml"
    config.write_text('R_diag = [20000.0, 3000.0]\n[prestabilize]\nmethod = "lqr"\n')
    result = runner.invoke(app, ["design", "lq-tracker", "--config", str(config), "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["R"] == [[20000.0, 0.0], [0.0, 3000.0]]


def test_design_prints_a_summary(tmp_path):
    result = runner.invoke(app, ["design", "lq-tracker", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "closed-loop poles" in result.output and "K_x" in result.output


def test_bad_config_exits_2_with_the_reason(tmp_path):
    config = tmp_path / "bad.toml"
    config.write_text("Q2_diag = [1.0, 2.0, 3.0]\n")
    result = runner.invoke(app, ["design", "lq-tracker", "--config", str(config), "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "Q2" in result.output and "(r, r) = (2, 2)" in result.output


@pytest.mark.parametrize("controller", ["ff", "integral-ff", "simple-lq", "pid", "lq-servo", "mpc", "hinf"])
def test_design_json_for_every_controller(tmp_path, controller):
    result = runner.invoke(app, ["design", controller, "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output)
    assert {"dt", "A", "B", "C_r", "closed_loop_eigenvalues", "gains"} <= set(payload)
    assert payload["gains"] and all(np.all(np.isfinite(np.array(v))) for v in payload["gains"].values())
    if controller != "pid":  # the PID is output feedback: no design-model closed loop is formed
        radius = max(abs(complex(re, im)) for re, im in payload["closed_loop_eigenvalues"])
        assert radius < 1.0


def test_tune_prints_a_config_that_design_accepts(tmp_path):
    result = runner.invoke(app, ["tune", "simple-lq", "--budget", "8", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    toml_file = tmp_path / "simple-lq.toml"
    assert "w_phi" in toml_file.read_text()
    again = runner.invoke(app, ["design", "simple-lq", "--config", str(toml_file), "--json", "--out", str(tmp_path)])
    assert again.exit_code == 0, again.output


def test_missing_slycot_gives_a_row_note_not_a_crash(monkeypatch):
    import sys

    from uavtrack.experiments import run_comparison
    from uavtrack.experiments.config import HinfConfig, SimpleLQConfig

    monkeypatch.setitem(sys.modules, "slycot", None)
    comparison = run_comparison(["design"], configs={"simple-lq": SimpleLQConfig(), "hinf": HinfConfig()})
    assert [run.controller for run in comparison.runs] == ["simple-lq"]
    assert comparison.unavailable == (("hinf", "not available (install uavtrack[robust])"),)


def test_design_minimax_json_keys(tmp_path):
    result = runner.invoke(app, ["design", "minimax", "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output)
    assert {"dt", "A", "B", "C_r", "Q1", "Q2", "R", "K_x1", "K_x", "K_S2", "K_r", "dare_residual",
            "closed_loop_eigenvalues", "K_d", "gamma", "gamma_critical", "G", "R_d"} <= set(payload)
    assert payload["gamma"] > payload["gamma_critical"] > 0
    assert np.array(payload["G"]).shape == (8, 2) and np.array(payload["R_d"]).shape == (4, 4)
    assert np.array(payload["K_d"]).shape == (2, 2)


def test_design_json_is_the_design_model_then_the_results_to_json(tmp_path):
    from uavtrack.cli import design_json
    from uavtrack.experiments.config import CONFIGS

    config = CONFIGS["lq-tracker"]()
    design = config.design()
    result = runner.invoke(app, ["design", "lq-tracker", "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.output)
    assert payload == json.loads(json.dumps(design_json(config, design)))
    assert {k: payload[k] for k in design.to_json()} == design.to_json()
    assert json.loads((tmp_path / "lq-tracker.json").read_text()) == payload
