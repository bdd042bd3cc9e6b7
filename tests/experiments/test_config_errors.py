"""Error paths of uavtrack.experiments.config: reading TOML files and designing from them."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.errors import DimensionError, InvalidValueError
from uavtrack.experiments.config import (
    LQTrackerConfig,
    PrestabilizationConfig,
    load_lq_tracker_config,
)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "design.toml"
    path.write_text(text)
    return path


def test_missing_file_raises(tmp_path: Path) -> None:
    path = tmp_path / "absent.toml"
    with pytest.raises(InvalidValueError, match=re.escape(f"config file {path} does not exist")):
        load_lq_tracker_config(path)


@pytest.mark.parametrize(
    "text", ["dt = [\n", "Q2_diag = [1.0, 2.0\n", "= 3\n", "dt = 0.04\ndt = 0.05\n"]
)
def test_invalid_toml_raises(tmp_path: Path, text: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(
        InvalidValueError, match=re.escape(f"config file {path} is not valid TOML: ")
    ):
        load_lq_tracker_config(path)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("gain = 3\n", "gain: Extra inputs are not permitted"),
        (
            "[prestabilize]\nmethod = 'lqr'\nweights = 1\n",
            "prestabilize.weights: Extra inputs are not permitted",
        ),
    ],
)
def test_unknown_field_raises_naming_file_and_field(
    tmp_path: Path, text: str, fragment: str
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(InvalidValueError, match=re.escape(f"config file {path}: {fragment}")):
        load_lq_tracker_config(path)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("dt = 'fast'\n", "dt: Input should be a valid number"),
        ("Q1_diag = 'ones'\n", "Q1_diag: Input should be a valid list"),
        ("R_diag = [1.0, 'x']\n", "R_diag.1: Input should be a valid number"),
        (
            "parameters = 'MOD9'\n",
            "parameters: expected one of NOMINAL, MOD1, MOD2, MOD3 or a model file (.toml), found 'MOD9'",
        ),
        (
            "[prestabilize]\nmethod = 'riccati'\n",
            "prestabilize.method: Input should be 'lqr', 'poles' or 'none'",
        ),
        ("prestabilize = 3\n", "prestabilize: Input should be a valid dictionary"),
    ],
)
def test_wrong_type_raises_naming_file_and_field(tmp_path: Path, text: str, fragment: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(InvalidValueError, match=re.escape(f"config file {path}: {fragment}")):
        load_lq_tracker_config(path)


def test_every_bad_field_is_listed(tmp_path: Path) -> None:
    path = _write(tmp_path, "dt = 'fast'\ngain = 3\n")
    with pytest.raises(
        InvalidValueError, match=r"dt: Input should be a valid number.*; gain: Extra inputs"
    ):
        load_lq_tracker_config(path)


def test_poles_method_without_poles_raises_at_design() -> None:
    config = LQTrackerConfig(prestabilize={"method": "poles"})
    with pytest.raises(
        InvalidValueError,
        match=re.escape("prestabilize.poles is required when prestabilize.method = 'poles'"),
    ):
        config.design()


def test_poles_method_without_poles_raises_when_read_from_a_file(tmp_path: Path) -> None:
    config = load_lq_tracker_config(_write(tmp_path, "[prestabilize]\nmethod = 'poles'\n"))
    with pytest.raises(InvalidValueError, match=r"^prestabilize.poles is required"):
        config.prestabilize.to_spec()


@pytest.mark.parametrize(
    ("config", "error", "message"),
    [
        (
            LQTrackerConfig(Q2_diag=[1.0]),
            DimensionError,
            "Q2 must be (r, r) = (2, 2) for 2 tracked outputs; got (1, 1)",
        ),
        (LQTrackerConfig(R_diag=[1.0, 0.0]), InvalidValueError, "R must be positive definite"),
        (
            LQTrackerConfig(Q1_diag=[1.0] * 7),
            DimensionError,
            "Q1 must be (n, n) = (8, 8) for 8 states; got (7, 7)",
        ),
        (
            LQTrackerConfig(dt=-0.04),
            InvalidValueError,
            "dt must be a finite positive number; got -0.04",
        ),
        (
            LQTrackerConfig(prestabilize=PrestabilizationConfig(method="poles", poles=[0.5, 0.4])),
            InvalidValueError,
            "prestabilize.poles must hold n = 8 poles; got 2",
        ),
        (
            LQTrackerConfig(prestabilize=PrestabilizationConfig(method="none")),
            InvalidValueError,
            "prestabilize: A is not Schur stable",
        ),
        (
            LQTrackerConfig(prestabilize=PrestabilizationConfig(method="lqr", Q_diag=[1.0] * 3)),
            DimensionError,
            "prestabilize.Q must be (n, n) = (8, 8); got (3, 3)",
        ),
    ],
)
def test_bad_values_are_rejected_by_design(
    config: LQTrackerConfig, error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=re.escape(message)):
        config.design()


# --- issue 13, fault 3: a tiny input weight through the command line -------------------------------


@pytest.mark.parametrize("controller", ["lq-tracker", "minimax", "simple-lq", "lq-servo"])
def test_design_command_with_a_tiny_input_weight_exits_2_naming_r(tmp_path: Path, controller: str) -> None:
    config = _write(tmp_path, "R_diag = [1e-20, 1e-20]\n")
    result = CliRunner().invoke(app, ["design", controller, "--config", str(config), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output and "Singular matrix" not in result.output
    assert lines[0].startswith("error: the ")
    assert "the input weight R is lost to rounding next to B^T P B in R[" in lines[0]
    assert "(eigenvalue of R 1e-20, against " in lines[0]
    assert "condition number of R + B^T P B" in lines[0]
    assert not (tmp_path / "out" / f"{controller}.json").exists()
