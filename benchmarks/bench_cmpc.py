"""Per-step time of the constrained MPC (``cmpc``, OSQP) against the LQ tracker's ``step``, on the roll doublet.

Each controller flies the roll doublet on the "thesis" truth plant (one system, the plant stepped by hand
with its 5-sample delay) and every ``controller.step`` call is timed alone (``perf_counter``); the QP of
``cmpc`` is warm-started as in a flight, so the reversals (active constraints) and the quiet stretches
both count. Reported per horizon ``N`` (10, 20, 30): median and p99 of the step time, the fallbacks, and
the Ts1 / Ts2 of the run; the LQ tracker's median and p99 beside them. One JSON line on stdout, logs on
stderr; no timing assertions (the aim is a median <= 1 ms for N = 20).

    python benchmarks/bench_cmpc.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from support import environment, log
from uavtrack.analysis.metrics import settling_time
from uavtrack.design.baselines.cmpc import design_cmpc
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.ultrastick import truth_plant
from uavtrack.sim import roll_doublet
from uavtrack.sim.linear.scenario import ROLL_DOUBLET_TIMES

HORIZONS = (10, 20, 30)


def _fly(controller: object, repeats: int) -> tuple[np.ndarray, dict[str, float]]:
    """Step times [s] of every sample of ``repeats`` doublets, and the last run's settling times."""
    plant = truth_plant("thesis")
    system, delay, limits = plant.system, plant.input_delay, plant.input_limits
    scenario = roll_doublet(plant.dt)
    ref = scenario.reference
    ahead = np.vstack([ref[1:], ref[-1:]])
    times = []
    phi = np.empty(scenario.steps)
    extra: dict[str, float] = {}
    for _ in range(repeats):
        x = np.zeros(system.n)
        pipeline = np.zeros((delay + 1, system.m))
        memory = controller.initial_memory()  # type: ignore[attr-defined]
        for k in range(scenario.steps):
            y = system.C @ x
            phi[k] = y[2]
            start = time.perf_counter()
            u, memory = controller.step(memory, y, ref[k], ahead[k])  # type: ignore[attr-defined]
            times.append(time.perf_counter() - start)
            u = np.clip(u, -limits, limits)
            pipeline[k % (delay + 1)] = u
            x = system.A @ x + system.B @ pipeline[(k + 1) % (delay + 1)]
        if hasattr(controller, "fallbacks"):
            extra["fallbacks"] = float(controller.fallbacks(memory))
    up, down = (int(round(t / scenario.dt)) for t in ROLL_DOUBLET_TIMES)
    extra["Ts1_s"] = settling_time(scenario.t, phi, float(ref[up, 0]), up, down)
    extra["Ts2_s"] = settling_time(scenario.t, phi, float(ref[down, 0]), down, scenario.steps)
    return np.array(times), extra


def _summary(times: np.ndarray) -> dict[str, float]:
    return {"median_us": round(1e6 * float(np.median(times)), 1),
            "p99_us": round(1e6 * float(np.percentile(times, 99)), 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one doublet per controller instead of three")
    args = parser.parse_args()
    repeats = 1 if args.quick else 3
    env = environment()
    lq_times, lq_extra = _fly(CONFIGS["lq-tracker"]().controller(), repeats)
    lq = {**_summary(lq_times), **{k: round(v, 3) for k, v in lq_extra.items()}}
    log(f"lq-tracker: median {lq['median_us']} us, p99 {lq['p99_us']} us")
    cases = []
    for N in HORIZONS:
        times, extra = _fly(design_cmpc(horizon=N).controller(), repeats)
        case = {"horizon": N, **_summary(times), **{k: round(v, 3) for k, v in extra.items()}}
        case["median_over_lq"] = round(case["median_us"] / lq["median_us"], 1)
        log(f"cmpc N={N}: median {case['median_us']} us, p99 {case['p99_us']} us, fallbacks {extra['fallbacks']:.0f}")
        cases.append(case)
    print(json.dumps({"benchmark": "cmpc", "quick": args.quick, "solver": "osqp", "repeats": repeats,
                      "lq_tracker": lq, "cases": cases, "target_median_us_N20": 1000.0, "environment": env}))


if __name__ == "__main__":
    main()
