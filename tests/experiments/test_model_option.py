"""``--model`` on design, tune, compare, export and the refusals of fly and robustness run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tests.faults.harness import assert_one_line_error, invoke

from uavtrack.experiments.config import CONFIGS, aircraft_model
from uavtrack.models.aircraft_file import packaged_model_text


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _ok(args: list[str]) -> None:
    outcome = invoke(args)
    assert outcome.exit_code == 0, outcome.stdout + outcome.stderr


def _scaled_lp(tmp_path: Path, factor: float = 1.2) -> Path:
    text = packaged_model_text("NOMINAL").replace('name = "NOMINAL"', 'name = "LP12"')
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("Lp = "):  # in [three_state] and [four_state]
            lines[i] = f"Lp = {float(line.split('=')[1].split('#')[0]) * factor!r}"
    text = "\n".join(lines) + "\n"
    path = tmp_path / "lp12.toml"
    path.write_text(text)
    return path


COMMANDS = {
    "design": ["design", "lq-tracker", "--out", "{out}"],
    "tune": ["tune", "pid", "--budget", "2", "--quiet", "--out", "{out}"],
    "compare": ["compare", "--plant", "design", "--quiet", "--out", "{out}"],
}


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_nominal_by_name_or_file_is_byte_identical(name: str, tmp_path: Path) -> None:
    copy = tmp_path / "copy.toml"
    copy.write_text(packaged_model_text("NOMINAL"))
    outputs = {}
    for label, extra in (("none", []), ("name", ["--model", "NOMINAL"]), ("file", ["--model", str(copy)])):
        out = tmp_path / label
        _ok([part.format(out=out) for part in COMMANDS[name]] + extra)
        outputs[label] = _files(out)
    assert outputs["name"] == outputs["none"]
    assert outputs["file"] == outputs["none"]


@pytest.mark.parametrize("name", ["design", "tune"])
def test_model_option_equals_config_parameters(name: str, tmp_path: Path) -> None:
    config = tmp_path / "mod1.toml"
    config.write_text('parameters = "MOD1"\n')
    _ok([part.format(out=tmp_path / "option") for part in COMMANDS[name]] + ["--model", "mod1"])
    _ok([part.format(out=tmp_path / "config") for part in COMMANDS[name]] + ["--config", str(config)])
    option, from_config = _files(tmp_path / "option"), _files(tmp_path / "config")
    assert option == from_config
    meta = json.loads(option["meta.json"])
    assert meta["config"]["model"]["name"] == "MOD1"
    nominal = tmp_path / "nominal"
    _ok([part.format(out=nominal) for part in COMMANDS[name]])
    assert "model" not in json.loads((nominal / "meta.json").read_text())["config"]


def test_compare_on_mod1_records_the_model(tmp_path: Path) -> None:
    _ok([part.format(out=tmp_path / "a") for part in COMMANDS["compare"]] + ["--model", "MOD1"])
    _ok([part.format(out=tmp_path / "b") for part in COMMANDS["compare"]])
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert json.loads(a["meta.json"])["config"]["model"]["source"] == "MOD1"
    assert a["comparison.csv"] != b["comparison.csv"]


def test_modified_derivatives_change_the_design_and_it_is_stable(tmp_path: Path) -> None:
    path = _scaled_lp(tmp_path)
    model = aircraft_model(str(path))
    assert model.parameters.Lp == pytest.approx(1.2 * aircraft_model("NOMINAL").parameters.Lp)
    _ok(["design", "lq-tracker", "--out", str(tmp_path / "lp"), "--model", str(path)])
    _ok(["design", "lq-tracker", "--out", str(tmp_path / "nominal")])
    lp = json.loads((tmp_path / "lp" / "lq-tracker.json").read_text())
    nominal = json.loads((tmp_path / "nominal" / "lq-tracker.json").read_text())
    assert lp != nominal
    meta = json.loads((tmp_path / "lp" / "meta.json").read_text())
    assert meta["config"]["model"]["name"] == "LP12" and len(meta["config"]["model"]["sha256"]) == 64
    config = CONFIGS["lq-tracker"]().with_model(str(path.resolve()))
    design, reference = config.design(), CONFIGS["lq-tracker"]().design()
    assert not np.allclose(design.K_x, reference.K_x)
    system = config.model()
    closed = system.A - system.B @ design.K_x
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0


def test_export_records_the_model_and_check_rebuilds_it(tmp_path: Path) -> None:
    from uavtrack.experiments.export import check_export, export_controller

    path = _scaled_lp(tmp_path)
    out = tmp_path / "export"
    export_controller("simple-lq", None, precision="double", prefix=None, out=out, model=str(path))
    meta = json.loads((out / "meta.json").read_text())
    assert meta["config"]["model"]["name"] == "LP12"
    assert "LP12" in (out / "README.md").read_text()
    if meta["config"]["comparison"] is not None:
        assert check_export(out)["ok"]
    path.write_text(path.read_text().replace("Ndr = ", "Ndr = 1.01 * 0 + ", 0) + "\n# edited\n")
    with pytest.raises(Exception, match="has changed since the export"):
        check_export(out)


def test_export_nominal_model_is_byte_identical(tmp_path: Path) -> None:
    from uavtrack.experiments.export import export_controller

    copy = tmp_path / "copy.toml"
    copy.write_text(packaged_model_text("NOMINAL"))
    outputs = []
    for label, model in (("none", None), ("name", "NOMINAL"), ("file", str(copy))):
        export_controller("simple-lq", None, precision="double", prefix=None, out=tmp_path / label, model=model)
        outputs.append(_files(tmp_path / label))
    assert outputs[0] == outputs[1] == outputs[2]


def _three_state_only(tmp_path: Path) -> Path:
    text = packaged_model_text("NOMINAL").replace('name = "NOMINAL"', 'name = "THREE"')
    text = text[: text.index("[four_state]")]
    text = "\n".join(line for line in text.splitlines() if not line.startswith("# x = [v, p, r, phi]")
                     and not line.startswith("# plant for every"))
    path = tmp_path / "three.toml"
    path.write_text(text + "\n")
    assert aircraft_model(str(path)).sideslip_A is None
    return path


@pytest.mark.parametrize(
    ("args", "mentions"),
    [
        (["design", "lq-tracker", "--model", "MOD9"], ("MOD9",)),
        (["compare", "--plant", "nonlinear", "--model", "{lp}"], ("nonlinear", "Ultrastick")),
        (["compare", "--plant", "sideslip", "--model", "{three}"], ("sideslip", "4-state")),
        (["fly", "--model", "{lp}"], ("fly", "Ultrastick")),
        (["robustness", "run", "--limit-corners", "16", "--levels", "0", "--workers", "1", "--model", "MOD1"],
         ("robustness run", "NOMINAL")),
        (["design", "lq-tracker", "--model", "{damaged}"], ("damaged.toml",)),
    ],
)
def test_model_errors_are_one_line(args: list[str], mentions: tuple[str, ...], tmp_path: Path,
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    damaged = tmp_path / "damaged.toml"
    damaged.write_text("format_version = 1\n[three_state\n")
    names = {"lp": str(_scaled_lp(tmp_path)), "three": str(_three_state_only(tmp_path)), "damaged": str(damaged)}
    monkeypatch.chdir(tmp_path)
    outcome = invoke([part.format(**names) for part in args] + ["--out", str(tmp_path / "out")])
    assert_one_line_error(outcome, mentions=mentions)
    assert not (tmp_path / "out").exists()


def test_compare_all_skips_sideslip_without_a_four_state_form(tmp_path: Path) -> None:
    outcome = invoke(["compare", "--plant", "all", "--model", str(_three_state_only(tmp_path)), "--quiet",
                      "--out", str(tmp_path / "out")])
    assert outcome.exit_code == 0, outcome.stdout + outcome.stderr
    assert "sideslip: skipped" in outcome.stdout
