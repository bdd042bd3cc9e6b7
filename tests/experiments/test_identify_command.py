"""``uavtrack identify`` end to end on a simulated log with known derivatives, the model file it writes used
by ``compare``, and every bad input of the issue: one line, exit 2, nothing written that looks complete."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from tests.estimation.identification.synthetic import TRUTH, as_log, simulate, with_nan
from tests.faults.harness import assert_no_partial_files, assert_one_line_error, invoke, invoke_with_file_size_limit

from uavtrack.estimation.logs import save_flight_log
from uavtrack.models.aircraft_file import load_aircraft_model


@pytest.fixture(scope="module")
def log_path(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("log")
    return save_flight_log(as_log(simulate(60.0, seed=21)), folder / "flight.npz")


@pytest.fixture(scope="module")
def identified(log_path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("identify") / "out"
    outcome = invoke(["identify", str(log_path), "--segment", "0:40", "--validate", "40:59.9", "--delay-s", "0.04",
                      "--servo-hz", "4", "--servo-damping", "0.7", "--name", "synthetic", "--out", str(out)])
    assert outcome.exit_code == 0, outcome.stdout + outcome.stderr
    return out


def test_identify_writes_a_model_file_that_loads_with_the_estimates(identified):
    written = {p.name for p in identified.iterdir() if not p.name.startswith(".")}
    assert written == {"synthetic.toml", "identify.json", "meta.json", "fit_identification.png", "fit_validation.png",
                       "residuals.png"}
    report = json.loads((identified / "identify.json").read_text())
    model = load_aircraft_model(identified / "synthetic.toml")
    assert model.name == "synthetic" and model.sideslip_A is not None
    for name in ("Lp", "Lda", "Nr", "Ndr", "Lv", "Nv"):
        assert report["estimates"][name] == pytest.approx(TRUTH[name], rel=0.05), name
    assert model.parameters.Lp == report["estimates"]["Lp"] and model.sideslip_A[2, 0] == report["estimates"]["Nv"]
    # the covariance of the model file is the coloured-residual one of identify.json
    names = list(model.covariance_names)
    assert model.covariance is not None
    for name in ("Lp", "Lda", "Nr", "Ndr"):
        assert np.sqrt(model.covariance[names.index(name), names.index(name)]) == pytest.approx(
            report["standard_errors"][name], rel=1e-12)
    assert report["delay"] == {"identified_s": pytest.approx(0.04), "estimated": False, "grid_cost": report["delay"]
                               ["grid_cost"], "model_file_s": pytest.approx(0.04)}
    fits = report["fit_percent"]
    assert set(fits["ours"]["validation"]) == {"p", "r", "phi", "v"}
    assert all(value > 90.0 for value in fits["ours"]["validation"].values())
    assert fits["subspace_baseline"]["order"] == 4
    meta = json.loads((identified / "meta.json").read_text())
    assert meta["command"] == "identify" and "synthetic.toml" in meta["files"]


def test_compare_runs_on_the_identified_model(identified, tmp_path):
    out = tmp_path / "compare"
    outcome = invoke(["compare", "--model", str(identified / "synthetic.toml"), "--plant", "design", "--quiet",
                      "--out", str(out)])
    assert outcome.exit_code == 0, outcome.stdout + outcome.stderr
    assert (out / "comparison.csv").is_file()


def _log(tmp_path: Path, channels, *, surfaces: bool = True) -> Path:
    return save_flight_log(as_log(channels, surfaces=surfaces), tmp_path / "bad.npz")


@pytest.mark.parametrize(("make", "args", "mentions"), [
    (lambda: (simulate(30.0, seed=1), False), ["--segment", "0:20"], ("no surface channels",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "20:45"], ("segment 20:45 lies outside the log",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "0:8"], ("segment 0:8 is 8 s long",)),
    (lambda: (simulate(30.0, seed=1, aileron=False, rudder=False), True), ["--segment", "0:20"],
     ("no excitation", "Lda", "Ndr", "cannot be identified")),
    (lambda: (with_nan(simulate(30.0, seed=1), 5.0, 6.0), True), ["--segment", "0:20"],
     ("channel p has", "non-finite")),
    (lambda: (replace(simulate(30.0, seed=1), beta=None), True), ["--segment", "0:20", "--sideslip"],
     ("--sideslip",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "0-20"], ("--segment: expected T0:T1",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "0:20", "--name", "a b"], ("--name",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "0:20", "--delay-s", "-1"], ("--delay-s",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "0:20", "--servo-hz", "0"], ("--servo-hz",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "0:20", "--window-s", "0"], ("--window-s",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "0:20", "--max-delay-s", "nan"], ("--max-delay-s",)),
    (lambda: (simulate(30.0, seed=1), True), ["--segment", "0:20", "--base", "NOPE"], ("model",)),
])
def test_bad_input_is_one_line_and_writes_nothing(make, args, mentions, tmp_path):
    channels, surfaces = make()
    log = _log(tmp_path, channels, surfaces=surfaces)
    out = tmp_path / "out"
    assert_one_line_error(invoke(["identify", str(log), *args, "--out", str(out)]), mentions=mentions)
    assert not out.exists() or not [p for p in out.iterdir() if not p.name.startswith(".")]


def test_a_model_file_that_is_not_stabilizable_is_refused(tmp_path):
    # all control derivatives zero: the roll-angle integrator cannot be reached (docs: the stabilizability check)
    from uavtrack.models.aircraft_file import packaged_model_text

    text = packaged_model_text("NOMINAL")
    for name in ("Lda = 157.0113", "Ldr = -5.0257", "Nda = -11.5441", "Ndr = -82.3249"):
        text = text.replace(name, name.split(" = ")[0] + " = 0.0")
    base = tmp_path / "base.toml"
    base.write_text(text.split("# x = [v, p, r, phi]")[0])
    log = _log(tmp_path, simulate(30.0, seed=1))
    assert_one_line_error(invoke(["identify", str(log), "--segment", "0:20", "--base", str(base), "--out",
                                  str(tmp_path / "out")]), mentions=("stabiliz",))


def test_full_disk_leaves_no_partial_file(log_path, tmp_path):
    out = tmp_path / "out"
    outcome = invoke_with_file_size_limit(["identify", str(log_path), "--segment", "0:40", "--delay-s", "0.04",
                                           "--out", str(out)], 4_000, tmp_path)
    assert_one_line_error(outcome, code=2, mentions=("File too large",))
    assert_no_partial_files(out)


def test_the_thin_subspace_fit_equals_nfoursid():
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    from uavtrack.experiments.identify.baseline import _n4sid

    rng = np.random.default_rng(0)
    u = rng.normal(size=(1500, 2))
    A = np.array([[0.9, 0.1], [0.0, 0.8]])
    x, y = np.zeros(2), np.zeros((1500, 3))
    for k in range(1500):
        y[k] = np.r_[x, x.sum()] + rng.normal(scale=0.01, size=3)
        x = A @ x + np.array([[1.0, 0.0], [0.5, 1.0]]) @ u[k]
    ours = _n4sid(u, y, 2)
    frame = pd.DataFrame(np.hstack([u, y]), columns=["u0", "u1", "y0", "y1", "y2"])
    method = NFourSID(frame, output_columns=["y0", "y1", "y2"], input_columns=["u0", "u1"], num_block_rows=20)
    method.subspace_identification()
    space, _ = method.system_identification(rank=2)
    assert np.allclose(ours.A, space.a, rtol=1e-9, atol=1e-12) and np.allclose(ours.B, space.b, rtol=1e-9, atol=1e-12)
    assert np.allclose(np.sort(np.linalg.eigvals(ours.A).real), [0.8, 0.9], atol=0.01)
