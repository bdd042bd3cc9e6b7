"""``uavtrack robustness run --model FILE --uncertainty model``: end to end on a model file written here.

The file is a copy of the packaged NOMINAL file with an ``[uncertainty]`` table. Checked: the per-group
results and files, the model record in ``meta.json``, resume of a complete campaign and the refusal of a
resume after the model file changed, and that a zero covariance flies every sample at the estimates, so that
its PI and per-run results are those of the nominal derivatives with the thesis' corners of the rest.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.analysis.robustness.corners import corner_values, valid_mask
from uavtrack.analysis.robustness.model_uncertainty import model_parameter_set, non_identified
from uavtrack.cli import app
from uavtrack.conventions import SCHUR_MARGIN
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.aircraft_file import load_aircraft_model, packaged_model_text
from uavtrack.models.ultrastick import NOMINAL
from uavtrack.sim.robust.corner_plants import corner_plants
from uavtrack.sim.robust.engine import closed_loop_matrices, spectral_radii

runner = CliRunner()
DERIVATIVES = ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr")


def model_file(folder: Path, fraction: float, name: str = "IDENT") -> Path:
    """The NOMINAL file renamed, with standard errors of ``fraction`` times each derivative's magnitude."""
    text = packaged_model_text("NOMINAL").replace('name = "NOMINAL"', f'name = "{name}"')
    errors = "".join(f"{d} = {abs(getattr(NOMINAL, d)) * fraction!r}\n" for d in DERIVATIVES)
    path = folder / f"{name.lower()}.toml"
    path.write_text(text + "\n[uncertainty.standard_errors]\n" + errors)
    return path


def _run(model: Path, out: Path, *extra: str) -> object:
    return runner.invoke(app, ["robustness", "run", "--model", str(model), "--uncertainty", "model",
                               "--samples", "16", "--workers", "1", "--out", str(out), *extra])


def _hashes(out: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((out / "chunks").glob("*.npz"))}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("model")
    model = model_file(folder, 0.08)
    out = folder / "run"
    result = _run(model, out, "--levels", "0,35")
    assert result.exit_code == 0, result.output
    return model, out


def test_writes_per_group_results(campaign: tuple[Path, Path]) -> None:
    model, out = campaign
    summary = json.loads((out / "summary.json").read_text())
    assert summary["uncertainty"] == "model"
    assert summary["group"] == ["mc", "k1", "k2", "k3"] * 2
    assert summary["levels_pct"] == [0.0] * 4 + [35.0] * 4
    assert summary["n_all"] == [16 * 16] * 8 and summary["runs_per_sample"] == 16
    assert summary["varied"] == list(DERIVATIVES) and summary["covariance_rank"] == 8
    for key in ("PI", "PI_upper", "P_sat", "Ts1_max_s", "Ts2_max_s"):
        assert len(summary[key]) == 8
    assert all(0.0 <= value <= 1.0 for value in summary["PI"])
    text = (out / "comparison.md").read_text()
    assert "follow the thesis' rules" in text and "3-sigma ellipsoid" in text
    with np.load(out / "envelopes.npz") as envelopes:
        assert {"t", "mc_L35_min", "k3_L35_max", "k1_L0_min"} <= set(envelopes.files)
        assert envelopes["k2_L35_min"].shape == (envelopes["t"].size, 5)
    assert {p.name for p in (out / "report").glob("*.png")} == {"probabilities.png", "envelopes_L0.png",
                                                                 "envelopes_L35.png"}
    meta = json.loads((out / "meta.json").read_text())
    record = meta["config"]["model"]
    assert meta["config"]["uncertainty"] == "model"
    assert record["name"] == "IDENT" and record["source"] == str(model.resolve())
    assert record["sha256"] == hashlib.sha256(model.read_bytes()).hexdigest()


def test_output_states_the_thesis_rules(tmp_path: Path) -> None:
    model = model_file(tmp_path, 0.05)
    result = _run(model, tmp_path / "run", "--levels", "0", "--limit-corners", "32")
    assert result.exit_code == 0, result.output
    assert "follow the thesis' rules" in result.output and "k3" in result.output


def test_resume_accepts_the_same_campaign_and_refuses_a_changed_model(campaign: tuple[Path, Path],
                                                                       tmp_path: Path) -> None:
    model, out = campaign
    before = _hashes(out)
    again = _run(model, out, "--levels", "0,35", "--resume", "--quiet")
    assert again.exit_code == 0, again.output
    assert _hashes(out) == before
    copy = tmp_path / "ident.toml"
    copy.write_bytes(model.read_bytes())
    moved = tmp_path / "moved"
    first = _run(copy, moved, "--levels", "0", "--limit-corners", "32", "--quiet")
    assert first.exit_code == 0, first.output
    copy.write_text(copy.read_text().replace("Lp = 1.", "Lp = 2."))
    changed = _run(copy, moved, "--levels", "0", "--limit-corners", "32", "--quiet", "--resume")
    assert changed.exit_code == 2 and "model_sha256" in changed.output


def test_zero_covariance_flies_the_nominal_derivatives(tmp_path: Path) -> None:
    model = model_file(tmp_path, 0.0, name="ZERO")
    out = tmp_path / "zero"
    result = _run(model, out, "--levels", "95", "--quiet")
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    chunks = sorted((out / "chunks").glob("*.npz"))
    # the reference: the nominal derivatives with every thesis corner of the non-identified parameters
    parameters = model_parameter_set(load_aircraft_model(str(model)), with_inertias=False)
    rest = non_identified(parameters)
    names = [p.name for p in parameters]
    values = np.repeat(np.array([[p.nominal for p in parameters]]), 16, axis=0)
    values[:, [names.index(p.name) for p in rest]] = corner_values(rest, 95.0, np.arange(16))
    plants = corner_plants({name: values[:, j] for j, name in enumerate(names)})
    rho, _ = spectral_radii(closed_loop_matrices(plants, CONFIGS["lq-tracker"]().controller())[0])
    valid = valid_mask(values, parameters)
    reference_pi = float(np.mean(~(rho < 1.0 - SCHUR_MARGIN)))
    assert valid.all() and 0.0 < reference_pi < 1.0  # some corners of the other parameters are unstable
    assert summary["PI"] == [pytest.approx(reference_pi, abs=0.0)] * 4
    for path in chunks:
        with np.load(path) as chunk:
            # every derivative sample is the estimate: sample s repeats the 16 corners of the reference
            np.testing.assert_allclose(chunk["rho"], np.tile(rho, 16), rtol=1e-9)
