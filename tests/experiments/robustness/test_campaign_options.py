"""Per-corner noise, the buffer delay models and --force-new through the campaign.

See docs/theory/robustness-campaign.md (estimator effects, delay models, failure behaviour).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.analysis.robustness.effects import corner_noise
from uavtrack.analysis.robustness.evaluate import evaluate_corners
from uavtrack.cli import app
from uavtrack.experiments.robustness.campaign import RobustnessConfig, campaign_setup
from uavtrack.experiments.robustness.plan import canonical_json
from uavtrack.experiments.robustness.store import CampaignStore
from uavtrack.sim.robust import kernel as robust_kernel

runner = CliRunner()


def _setup(**settings):
    config = RobustnessConfig(**settings)
    return campaign_setup(canonical_json({k: v for k, v in config.hashed().items() if k != "engine_version"}))


def test_per_corner_noise_spreads_identical_corners_and_common_noise_does_not() -> None:
    """At level 0 every corner is the nominal plant: only per-corner noise makes their runs differ."""
    common = evaluate_corners(_setup(noise_mode="common"), 0.0, 0, 6)
    own = evaluate_corners(_setup(noise_mode="per_corner"), 0.0, 0, 6)
    assert np.unique(common["norms"][:, 0]).size == 1
    assert np.unique(own["norms"][:, 0]).size == 6
    assert own["stable"].all() and not own["saturated"].any()


def test_per_corner_noise_is_the_stream_of_each_corner_whatever_the_chunk() -> None:
    setup = _setup(noise_mode="per_corner")
    whole = evaluate_corners(setup, 35.0, 0, 9)
    parts = [evaluate_corners(setup, 35.0, start, min(start + 4, 9)) for start in range(0, 9, 4)]
    for key in ("rho", "settling", "norms", "saturated"):
        np.testing.assert_array_equal(np.concatenate([p[key] for p in parts]), whole[key], err_msg=key)
    np.testing.assert_array_equal(setup.noise_for(35.0, np.array([3, 8]))[1], corner_noise(0, 7, 8, 1250))


@pytest.mark.skipif(not robust_kernel.AVAILABLE, reason="the compiled kernel needs numba (the [fast] extra)")
def test_compiled_kernel_equals_numpy_with_per_corner_noise() -> None:
    compiled = evaluate_corners(_setup(noise_mode="per_corner", kernel="compiled"), 35.0, 0, 8)
    numpy = evaluate_corners(_setup(noise_mode="per_corner", kernel="numpy"), 35.0, 0, 8)
    for key in ("settling", "norms"):
        np.testing.assert_allclose(compiled[key], numpy[key], rtol=1e-12, atol=1e-12, err_msg=key)
    np.testing.assert_array_equal(compiled["saturated"], numpy["saturated"])


@pytest.mark.parametrize("delay", ["exact", "integer"])
def test_buffer_delay_models_keep_the_nominal_and_agree_with_pade_at_small_levels(delay: str) -> None:
    nominal = evaluate_corners(_setup(delay=delay), 0.0, 0, 4)
    assert nominal["stable"].all() and not nominal["saturated"].any()
    np.testing.assert_allclose(nominal["gain"][:, 0], 1.0, atol=1e-9)
    pade = evaluate_corners(_setup(), 0.0, 0, 1)
    # the Padé model is an approximation of the delay: the two runs settle within a few samples of each other
    assert np.all(np.abs(nominal["settling"][0] - pade["settling"][0]) <= 0.2)
    # T_d up to 0.2 (1 + 0.9) = 0.38 s = 9.5 samples: exact needs u_{k-9}, u_{k-10}; integer rounds to 10
    assert _setup(delay=delay).buffer_length == 10


def test_normal_monte_carlo_register_and_its_invalid_tail() -> None:
    config = RobustnessConfig(delay="exact", mode="mc", samples=8, distribution="normal", levels_pct=(0.0, 20.0))
    assert config.max_delay() == pytest.approx(0.2 * (1 + 0.2 * 6 / 2))
    assert RobustnessConfig().max_delay() is None


def test_delay_and_noise_options_run_from_the_cli(tmp_path: Path) -> None:
    out = tmp_path / "exact"
    result = runner.invoke(app, ["robustness", "run", "--levels", "0,20", "--limit-corners", "8", "--delay", "exact",
                                 "--noise-mode", "per_corner", "--quiet", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["PI"][0] == 0.0 and summary["P_sat"][0] == 0.0
    manifest = CampaignStore(out).load_manifest()
    assert manifest["config"]["delay"] == "exact" and manifest["config"]["noise_mode"] == "per_corner"


@pytest.mark.parametrize(("option", "value"), [("--delay", "pade3"), ("--noise-mode", "sometimes")])
def test_bad_delay_or_noise_mode_exits_2_naming_the_field(tmp_path: Path, option: str, value: str) -> None:
    result = runner.invoke(app, ["robustness", "run", "--levels", "0", option, value, "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert option in result.output and value in result.output


def test_force_new_moves_the_old_campaign_aside(tmp_path: Path) -> None:
    out = tmp_path / "c"
    base = ["robustness", "run", "--levels", "0", "--limit-corners", "4", "--quiet", "--out", str(out)]
    assert runner.invoke(app, base).exit_code == 0
    refused = runner.invoke(app, [*base, "--seed", "3"])
    assert refused.exit_code == 2 and "--force-new" in refused.output
    moved = runner.invoke(app, [*base, "--seed", "3", "--force-new"])
    assert moved.exit_code == 0, moved.output
    assert (tmp_path / "c.old-1").is_dir()
    assert CampaignStore(out).load_manifest()["config"]["seed"] == 3
