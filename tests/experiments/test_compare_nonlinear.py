"""`uavtrack compare --plant nonlinear`: the roll doublet on the JSBSim 6-DOF aircraft next to the linear plants
(plant `nonlinear`; docs/theory/nonlinear-flight.md)."""

from __future__ import annotations

import csv
import math

import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.errors import InvalidValueError
from uavtrack.experiments.compare import resolve_plants

pytest.importorskip("jsbsim", reason="the nonlinear plant needs jsbsim (the [sim] extra, installed by make test)")

runner = CliRunner()


def test_plant_lists_and_all() -> None:
    assert resolve_plants("all") == ("design", "thesis", "sideslip")
    assert resolve_plants("thesis,nonlinear") == ("thesis", "nonlinear")
    assert resolve_plants("all,nonlinear,thesis") == ("design", "thesis", "sideslip", "nonlinear")
    with pytest.raises(InvalidValueError, match=r"plant must be one of .*'nonlinear'.* got 'jsbsim'"):
        resolve_plants("thesis,jsbsim")


def test_compare_adds_nonlinear_rows_next_to_the_linear_plants(tmp_path) -> None:
    result = runner.invoke(app, ["compare", "--plant", "thesis,sideslip,nonlinear", "--disturbances", "--quiet",
                                 "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((tmp_path / "comparison.csv").open()))
    by_key = {(r["controller"], r["plant"], r["disturbed"]): r for r in rows}
    lq = by_key["lq-tracker", "nonlinear", "false"]
    assert lq["saturated"] == "false"
    assert float(lq["peak_da_deg"]) < 25.0 and float(lq["peak_dr_deg"]) < 10.0
    assert math.isfinite(float(lq["Ts2_s"]))
    # the 6-DOF plant has no torque-step input: no disturbed nonlinear rows, but the linear ones are there
    assert not any(r["plant"] == "nonlinear" and r["disturbed"] == "true" for r in rows)
    assert ("lq-tracker", "thesis", "true") in by_key
    controllers = {r["controller"] for r in rows if r["plant"] == "nonlinear"}
    assert {"lq-tracker", "pid", "minimax", "lq-servo"} <= controllers


def test_unknown_plant_exits_2(tmp_path) -> None:
    result = runner.invoke(app, ["compare", "--plant", "moon", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 2
    assert "plant must be one of" in result.output
