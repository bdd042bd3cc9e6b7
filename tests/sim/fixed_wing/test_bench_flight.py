"""``benchmarks/bench_flight.py`` measures what the README claims (issue 13, "Claims that must hold").

No timings are asserted: the test checks that the benchmark flies the plan it is given in calm air
and in the W wind, replays the very same flight for "JSBSim alone" (same steps, same commands, same
end state) and reports every figure per case. Its default (and ``--quick``, what ``make bench``
runs) is the whole default plan; here a short plan keeps it fast.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import replace
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from uavtrack.models.flight.wind import steady_wind_ned
from uavtrack.sim.fixed_wing import default_plan

BENCHMARKS = Path(__file__).resolve().parents[3] / "benchmarks"


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    sys.path.insert(0, str(BENCHMARKS))
    try:
        spec = importlib.util.spec_from_file_location("bench_flight", BENCHMARKS / "bench_flight.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules["bench_flight"] = module  # its dataclass resolves its annotations through sys.modules
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCHMARKS))
    return module


def test_cases_are_calm_and_the_fly_wind(bench: ModuleType) -> None:
    assert set(bench.CASES) == {"calm", "wind"}
    assert np.array_equal(bench.CASES["calm"], np.zeros(3))
    assert np.array_equal(bench.CASES["wind"], steady_wind_ned(6.0, 277.0))
    assert bench.TARGET_COST_RATIO == 2.0


def test_case_replays_the_same_flight_and_reports_every_figure(bench: ModuleType) -> None:
    plan = replace(default_plan(), max_duration_s=25.0)
    out = bench.run_case("wind", bench.CASES["wind"], 2, plan=plan, backend="numpy")
    assert out["steps"] in (5000, 5001) and out["simulated_s"] == pytest.approx(25.0, abs=0.01)
    assert out["replay_matches_flight"] is True
    for variant in bench.VARIANTS:
        assert out[f"realtime_factor_{variant}"] > 0.0
        assert out["cpu_realtime_factor"][variant] > 0.0
        assert len(out["wall_s"][variant]) == len(out["cpu_s"][variant]) == 2
    paired = [closed / alone for closed, alone in zip(out["wall_s"]["closed_loop"], out["wall_s"]["jsbsim_alone"],
                                                      strict=True)]
    assert out["closed_loop_over_jsbsim_alone_each_repeat"] == pytest.approx(paired, abs=1e-3)
    assert out["closed_loop_over_jsbsim_alone"] == pytest.approx(sum(paired) / 2, abs=0.01)  # the median of two
    on_estimate = [closed / alone for closed, alone in zip(out["wall_s"]["estimate_loop"],
                                                           out["wall_s"]["estimate_jsbsim_alone"], strict=True)]
    assert out["estimate_loop_over_jsbsim_alone_each_repeat"] == pytest.approx(on_estimate, abs=1e-3)
    assert out["estimate_simulated_s"] == pytest.approx(25.0, abs=0.01)


def test_paired_run_replays_the_flight_it_times(bench: ModuleType) -> None:
    """The replay interleaved with the closed loop steps exactly the flight's steps and ends where it ends."""
    plan = replace(default_plan(), max_duration_s=12.0)
    controller = bench.CONFIGS["lq-tracker"]().controller()
    aircraft = bench.JSBSimAircraft(wind_ned=np.zeros(3))
    record = bench.fly(aircraft, plan, controller)
    paired = bench.time_paired(np.zeros(3), plan, controller, bench.replay_of(record, plan, aircraft.dt))
    assert paired.replay_matches_flight is True
    assert np.array_equal(paired.record.pos_ned, record.pos_ned)
    assert min(*paired.closed_loop, *paired.jsbsim_alone) > 0.0


def test_default_mode_flies_the_whole_default_plan(bench: ModuleType, monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """``--quick`` (make bench) keeps the whole default plan, only the repeats drop to one."""
    calls: list[tuple[str, int, object]] = []

    def fake_case(name: str, wind: np.ndarray, repeats: int, plan: object = None) -> dict[str, object]:
        calls.append((name, repeats, plan))
        return {"closed_loop_over_jsbsim_alone": 1.0, "closed_loop_over_jsbsim_alone_cpu": 1.0,
                "estimate_loop_over_jsbsim_alone": 2.0}

    monkeypatch.setattr(bench, "run_case", fake_case)
    for argv, repeats in ((["bench_flight.py", "--quick"], 1), (["bench_flight.py"], 3)):
        calls.clear()
        monkeypatch.setattr(sys, "argv", argv)
        bench.main()
        assert calls == [("calm", repeats, None), ("wind", repeats, None)]  # None: the default plan
    assert capsys.readouterr().out.count("\n") == 2  # one JSON line per run
