"""Batched closed-loop simulation against what a user would write instead, in one run.

Cases on N Ultrastick "thesis" plants with scaled derivatives, the nominal LQ tracker, the 50 s
roll doublet: (a) the batched engine over a leading axis, (b) a Python loop of single runs of
the same engine, (c) a loop of python-control ``forced_response`` on each corner's closed-loop
state-space model (no saturation: valid only while nothing saturates, as here). Prints one JSON
line with the times and the ratios, and checks that the three agree.

    python benchmarks/bench_batch_sim.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import time

import control
import numpy as np

from uavtrack.experiments.config import LQTrackerConfig
from uavtrack.models.ultrastick import INPUT_LIMITS, NOMINAL, truth_plant
from uavtrack.sim import PlantBatch, roll_doublet, simulate


def closed_loop_state_space(plant, tracker) -> tuple[control.StateSpace, np.ndarray]:
    """Plant + delay line + controller memory as one discrete system driven by [r_now, r_next]."""
    s, d = plant.system, plant.input_delay
    n, m = s.n, s.m
    controller = tracker.controller(measured=(0, 1, 2))
    recon = controller.reconstruction
    n_int = recon.internal_dim
    size = n + d * m + n_int
    A = np.zeros((size, size))
    B = np.zeros((size, 4))
    # u = -K_x x_hat + (K_S2) r_now + (K_r - K_S2) r_next, with x_hat = [C x ; memory]
    K_meas = tracker.K_x[:, recon.measured] @ s.C
    K_int = tracker.K_x[:, recon.internal]
    U_x, U_mem = -K_meas, -K_int
    U_r = np.hstack([tracker.K_S2, tracker.K_r - tracker.K_S2])
    mem = slice(n + d * m, size)
    # plant: x+ = A x + B u_delayed (oldest slot of the delay line)
    A[:n, :n] = s.A
    A[:n, n + (d - 1) * m:n + d * m] = s.B
    # delay line: slot 0 <- u, slot i <- slot i-1
    A[n:n + m, :n], A[n:n + m, mem], B[n:n + m] = U_x, U_mem, U_r
    for i in range(1, d):
        A[n + i * m:n + (i + 1) * m, n + (i - 1) * m:n + i * m] = np.eye(m)
    # memory: x_int+ = A_int x_hat + B_int u
    A_int, B_int = tracker.system.A[recon.internal], tracker.system.B[recon.internal]
    A[mem, :n] = A_int[:, recon.measured] @ s.C + B_int @ U_x
    A[mem, mem] = A_int[:, recon.internal] + B_int @ U_mem
    B[mem] = B_int @ U_r
    C = np.zeros((m, size))
    C[:, :n], C[:, mem] = U_x, U_mem
    return control.ss(A, B, np.vstack([np.eye(size)[:n], C]), np.zeros((n + m, 4)), plant.dt), U_r


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small batch")
    args = parser.parse_args()
    count = 16 if args.quick else 256
    rng = np.random.default_rng(5)
    factors = rng.uniform(0.8, 1.2, size=(count, 3))
    plants = [truth_plant("thesis", NOMINAL.scaled(Lp=a, Lda=b, Nr=c)) for a, b, c in factors]
    tracker = LQTrackerConfig().design()
    controller = tracker.controller(measured=(0, 1, 2), input_limits=INPUT_LIMITS)
    scenario = roll_doublet()
    batch = PlantBatch.stack(plants)

    start = time.perf_counter()
    batched = simulate(batch, controller, scenario)
    t_batch = time.perf_counter() - start

    start = time.perf_counter()
    looped = [simulate(plant, controller, scenario) for plant in plants]
    t_loop = time.perf_counter() - start

    ref = scenario.reference
    inputs = np.hstack([ref, np.vstack([ref[1:], ref[-1:]])]).T
    start = time.perf_counter()
    responses = []
    for plant in plants:
        system, _ = closed_loop_state_space(plant, tracker)
        responses.append(control.forced_response(system, T=scenario.t, U=inputs).outputs)
    t_control = time.perf_counter() - start

    n = plants[0].system.n
    loop_error = max(float(np.max(np.abs(batched.x[i] - looped[i].x))) for i in range(count))
    control_error = max(float(np.max(np.abs(batched.x[i] - responses[i][:n].T))) for i in range(count))
    print(json.dumps({
        "benchmark": "batch_sim", "corners": count, "steps": scenario.steps,
        "batched_s": round(t_batch, 4), "single_loop_s": round(t_loop, 4), "control_loop_s": round(t_control, 4),
        "speedup_vs_single_loop": round(t_loop / t_batch, 2), "speedup_vs_control": round(t_control / t_batch, 2),
        "max_abs_diff_vs_loop": loop_error, "max_abs_diff_vs_control": control_error,
        "saturated_any": bool(np.any(batched.saturated)),
    }))


if __name__ == "__main__":
    main()
