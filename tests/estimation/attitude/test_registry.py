"""The estimator registry: one protocol, the canonical names, and the commands that take them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from flights import QUIET_GPS, still_log, turn_log
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.attitude import (
    ESTIMATORS,
    AttitudeEKFConfig,
    AttitudeFilter,
    StepSample,
    estimator,
    run_attitude_ekf,
    run_estimators,
)
from uavtrack.estimation.attitude import registry as registry_module
from uavtrack.estimation.logs.npz import save_flight_log
from uavtrack.experiments.estimate import COMPARABLE
from uavtrack.sim.logs.kinematic_flight import generate_log, still


def test_registry_holds_the_canonical_names() -> None:
    assert list(ESTIMATORS) == ["thesis", "thesis-no-wind", "thesis-mekf", "ref42", "ahrs"]
    assert all(entry.name == name for name, entry in ESTIMATORS.items())
    assert COMPARABLE == ("thesis-no-wind", "thesis-mekf", "ref42", "ahrs")


@pytest.mark.parametrize(("name", "expected"), [
    ("thesis", {}), ("thesis-no-wind", {"wind_correction": False}), ("thesis-mekf", {"variant": "mekf"}),
    ("ref42", {"preset": "ref42"}),
])
def test_each_thesis_estimator_is_our_filter_with_its_configuration(name, expected) -> None:
    log = still_log()
    base = AttitudeEKFConfig(sigma_gyro=0.006)
    ours = ESTIMATORS[name].run(log, base, backend="numpy")
    direct = run_attitude_ekf(log, base.model_copy(update=expected), backend="numpy")
    np.testing.assert_array_equal(ours.q_wxyz, direct.q_wxyz)
    assert ours.config == direct.config
    stepper = ESTIMATORS[name].filter(base, backend="numpy")
    assert isinstance(stepper, AttitudeFilter) and stepper.config == base.model_copy(update=expected)
    assert ESTIMATORS[name].missing() is None


def test_ahrs_starts_from_a_run_of_ours_and_has_no_step_form() -> None:
    entry = ESTIMATORS["ahrs"]
    assert entry.needs_base and entry.filter(AttitudeEKFConfig()) is None
    with pytest.raises(InvalidValueError, match="base: the ahrs estimator starts from a run of ours"):
        entry.run(still_log(), AttitudeEKFConfig())


def test_run_estimators_makes_the_base_once_and_reuses_it(monkeypatch) -> None:
    calls = []
    original = registry_module.run_attitude_ekf

    def counted(log, cfg, **options):
        calls.append(cfg)
        return original(log, cfg, **options)

    monkeypatch.setattr(registry_module, "run_attitude_ekf", counted)
    results = run_estimators(turn_log(), ["ahrs", "thesis", "ref42"], backend="numpy")
    assert list(results) == ["ahrs", "thesis", "ref42"]
    assert len(calls) == 2  # thesis once (the base of ahrs, reused), ref42 once
    assert results["ahrs"].label == "ahrs" and results["ref42"].label == "ref42"


def test_unknown_estimator_name_is_refused_naming_the_option() -> None:
    with pytest.raises(InvalidValueError, match="--compare: expected names from thesis, thesis-no-wind, "
                                                "thesis-mekf, ref42, ahrs, found 'kalman9'"):
        estimator("kalman9", "--compare")
    with pytest.raises(InvalidValueError, match="estimator: expected names"):
        run_estimators(still_log(), ["nope"])


def test_step_form_of_the_registry_runs_sample_by_sample() -> None:
    stepper = ESTIMATORS["thesis-mekf"].filter(AttitudeEKFConfig(init_s=1.0), backend="numpy")
    for k in range(60):
        output = stepper.update(StepSample(0.02 * k, [0.0, 0.0, 0.0], [0.0, 0.0, -9.81], [0.2, 0.0, 0.4]))
    assert output.attitude_valid and stepper.state.covariance.shape == (6, 6)


def test_cli_estimate_compares_any_registry_name(tmp_path: Path) -> None:
    log = generate_log(still(15.0, np.radians([2.0, -3.0, 30.0])), noise=QUIET_GPS, rng=np.random.default_rng(4))
    path = save_flight_log(log, tmp_path / "still.npz")
    runner = CliRunner()
    result = runner.invoke(app, ["estimate", str(path), "--backend", "numpy", "--no-figures", "--quiet",
                                 "--compare", "thesis-mekf,thesis-no-wind", "--out", str(tmp_path / "out")])
    assert result.exit_code in (0, 1), result.output
    assert (tmp_path / "out" / "attitude_thesis-mekf.csv").is_file()
    assert (tmp_path / "out" / "attitude_thesis-no-wind.csv").is_file()
    refused = runner.invoke(app, ["estimate", str(path), "--compare", "thesis", "--out", str(tmp_path / "x")])
    assert refused.exit_code == 2
    assert "--compare: expected names from thesis-no-wind, thesis-mekf, ref42, ahrs, found thesis" in refused.output
