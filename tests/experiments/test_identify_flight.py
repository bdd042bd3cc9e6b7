"""``uavtrack identify`` on the identification flight of our JSBSim Ultrastick: the derivatives against
the aircraft's own linearization (``linearize_lateral``), the flight's known truth."""

from __future__ import annotations

import json

import pytest
from tests.faults.harness import invoke

from uavtrack.models.flight.linearize import linearize_lateral

pytest.importorskip("jsbsim")

STRUCTURE_BIAS = 0.15
"""Largest relative error allowed. The issue's target is 10 % and this flight (N/NB/NW, seed 0) meets it (largest
8.7 %, Lda); the bound leaves room for the model-structure bias between the nonlinear aircraft on its manoeuvre and
its linearization at the trim, which the noise-free flight shows to be up to 9.5 % (Nr), and the gyro-bias case
10.8 % (docs/theory/identification.md, results)."""


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("idflight") / "fly"
    outcome = invoke(["fly", "--plan", "identification", "--case", "N/NB/NW", "--no-figures", "--quiet",
                      "--out", str(out)])
    assert outcome.exit_code == 0, outcome.stdout + outcome.stderr
    events = json.loads((out / "log_N-NB-NW.json").read_text())["events"]
    return out / "log_N-NB-NW.npz", events


def test_identified_derivatives_are_near_the_linearization(flight, tmp_path):
    log, events = flight
    first = f"{events['identification_start_1']}:{events['identification_end_1']}"
    second = f"{events['identification_start_2']}:{events['identification_end_2']}"
    out = tmp_path / "identify"
    outcome = invoke(["identify", str(log), "--segment", first, "--validate", second, "--max-delay-s", "0.1",
                      "--no-figures", "--out", str(out)])
    assert outcome.exit_code == 0, outcome.stdout + outcome.stderr
    report = json.loads((out / "identify.json").read_text())
    lin = linearize_lateral()
    truth = {"Lp": lin.A4[1, 1], "Lda": lin.B4[1, 0], "Nr": lin.A4[2, 2], "Ndr": lin.B4[2, 1], "Nv": lin.A4[2, 0],
             "Lv": lin.A4[1, 0]}
    for name, value in truth.items():
        assert name not in report["held"], name
        assert abs(report["estimates"][name] / value - 1) < STRUCTURE_BIAS, (name, report["estimates"][name], value)
    # the commands logged by the flight are the actuator's inputs: no delay beyond the logged one
    assert report["delay"]["identified_s"] == pytest.approx(0.0, abs=0.021)
    fits = report["fit_percent"]
    assert fits["ours"]["validation"]["p"] > fits["subspace_baseline"]["validation"]["p"]
    assert fits["ours"]["validation"]["phi"] > fits["subspace_baseline"]["validation"]["phi"]
