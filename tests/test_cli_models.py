"""``uavtrack models list`` and ``uavtrack models show``: output and refused models."""

from __future__ import annotations

import json
import tomllib

import pytest
import tomli_w
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.models import ultrastick as us
from uavtrack.models.aircraft_file import packaged_model_text

runner = CliRunner()


def _run(*args: str):
    result = runner.invoke(app, list(args), env={"COLUMNS": "200"})
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result


def _error_line(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error:"), result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    return lines[0]


def test_models_list_shows_the_packaged_models():
    result = _run("models", "list")
    assert result.exit_code == 0, result.stderr
    for name in us.PARAMETER_SETS:
        assert name in result.stdout
    for heading in ("source", "states", "trim airspeed", "sample time", "standard errors"):
        assert heading in result.stdout
    assert "3+4" in result.stdout and "0.04" in result.stdout


@pytest.mark.parametrize("name", ["nominal", "MOD3"])
def test_models_show_prints_the_model(name):
    result = _run("models", "show", name)
    assert result.exit_code == 0, result.stderr
    text = result.stdout
    params = us.PARAMETER_SETS[name.upper()]
    assert f"{params.Lda:.10g}" in text and "actuator: 2nd order, 4 Hz, damping 0.7" in text
    assert "input delay 0.2 s (5 samples" in text and "washout s / (s + 15)" in text
    assert "citation:" in text and "[p, r, phi]" in text


def test_models_show_json_round_trips_the_constants():
    result = _run("models", "show", "MOD2", "--json")
    assert result.exit_code == 0, result.stderr
    payload = json.loads(result.stdout)
    assert payload["three_state"] == {k: getattr(us.MOD2, k) for k in payload["three_state"]}
    assert payload["four_state"]["A"] == us.SIDESLIP_A.tolist()
    assert payload["sample_time_s"] == us.SAMPLE_TIME and payload["provenance"]["date"] == "2011-03-30"


def test_models_show_a_user_file(tmp_path):
    data = tomllib.loads(packaged_model_text("NOMINAL"))
    data["name"] = "my-aircraft"
    data["uncertainty"] = {"standard_errors": {"Lp": 2.5}}
    target = tmp_path / "mine.toml"
    target.write_text(tomli_w.dumps(data))
    result = _run("models", "show", str(target))
    assert result.exit_code == 0, result.stderr
    assert "my-aircraft" in result.stdout and "standard errors: Lp 2.5" in result.stdout


def test_unknown_name():
    assert "expected one of NOMINAL, MOD1, MOD2, MOD3" in _error_line(_run("models", "show", "mod9"))


def test_damaged_toml(tmp_path):
    target = tmp_path / "cut.toml"
    target.write_text("format_version = 1\n[three_state\n")
    assert f"{target} is not valid TOML" in _error_line(_run("models", "show", str(target)))


def test_folder_instead_of_a_file(tmp_path):
    assert f"{tmp_path} is a folder" in _error_line(_run("models", "show", str(tmp_path)))


def test_missing_file(tmp_path):
    assert "does not exist" in _error_line(_run("models", "show", str(tmp_path / "absent.toml")))


def test_unknown_key(tmp_path):
    target = tmp_path / "extra.toml"
    target.write_text(packaged_model_text("NOMINAL") + "\n[wing]\nspan_m = 1.27\n")
    assert "wing: unknown key" in _error_line(_run("models", "show", str(target)))


def test_non_finite_derivative(tmp_path):
    target = tmp_path / "nan.toml"
    target.write_text(packaged_model_text("NOMINAL").replace("Nr = -2.775\n", "Nr = nan\n"))
    assert "three_state.Nr: expected a finite number, found nan" in _error_line(_run("models", "show", str(target)))


def test_not_stabilizable(tmp_path):
    text = packaged_model_text("NOMINAL")
    for line in ("Lda = 157.0113", "Ldr = -5.0257", "Nda = -11.5441", "Ndr = -82.3249"):
        text = text.replace(line + "\n", line.split("=")[0] + "= 0.0\n")
    target = tmp_path / "dead.toml"
    target.write_text(text)
    assert "must be stabilizable" in _error_line(_run("models", "show", str(target)))
